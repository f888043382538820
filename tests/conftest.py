"""Settings of the whole suite."""

import os

# The ahead-of-time compiled kernels check their arguments against their signatures in the tests
# (a wrong dtype or layout would crash or read wrong values unchecked; walksim._aot).
os.environ.setdefault("WALKSIM_AOT_CHECK", "1")
