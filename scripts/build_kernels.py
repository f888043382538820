"""Build the ahead-of-time compiled kernels (walksim._kernels) in this checkout, and time it.

    python scripts/build_kernels.py

What ``pip install`` does in ``setup.py``, without reinstalling: after an edit to a kernel the
extension is stale (walksim then falls back to numba's JIT); this runs ``setup.py build_ext
--inplace``, which rebuilds it next to the sources, and prints the build's wall and CPU time.
Needs setuptools, numba, numpy and scipy in the running Python.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=ROOT)
    wall = time.perf_counter() - start
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        sys.exit(proc.returncode)
    print(f"built walksim/_kernels in {wall:.1f} s wall, {usage.ru_utime + usage.ru_stime:.1f} s CPU")


if __name__ == "__main__":
    main()
