"""Build the ahead-of-time compiled kernels (walksim._kernels) in this checkout, and time it.

    python scripts/build_kernels.py

What ``pip install`` does in ``setup.py``, without reinstalling: after an edit to a kernel the
extension is stale (walksim then falls back to numba's JIT); this rebuilds it in place, next to
the sources, and prints the build's wall and CPU time.
"""

from __future__ import annotations

import os
import sys
import sysconfig
import tempfile
import time
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="walksim-build-")
    os.environ["WALKSIM_AOT"] = "0"  # compile from the sources; never load the extension being replaced
    package = types.ModuleType("walksim")  # as setup.py: the kernel modules without walksim/__init__
    package.__path__ = [str(ROOT / "walksim")]
    sys.modules["walksim"] = package
    from walksim import _aot, _kernel_cache

    output = ROOT / "walksim" / (_aot.EXTENSION + sysconfig.get_config_var("EXT_SUFFIX"))
    wall, cpu = time.perf_counter(), time.process_time()
    _aot.build(output, _kernel_cache.kernel_digest(ROOT / "walksim"))
    print(f"built {output.relative_to(ROOT)} in {time.perf_counter() - wall:.1f} s wall, "
          f"{time.process_time() - cpu:.1f} s CPU")


if __name__ == "__main__":
    main()
