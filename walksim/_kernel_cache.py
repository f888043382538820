"""Where numba keeps walksim's compiled kernels: one directory per version of the package's sources.

numba invalidates a cached kernel only when its own source file changes, not when a kernel it
calls from another file does (``mpc/fused.py`` compiles in ``mpc/fixedqp.py``, ``mpc/qp.py`` and
``mpc/window.py``): after an edit or a ``git pull`` that touches only the callee, the caller would
load stale machine code. The cache directory is therefore keyed on a hash of every source file of
the package (about 1 ms to compute), under ``$XDG_CACHE_HOME/walksim`` (default
``~/.cache/walksim``, about 5 MB a version); a version's directory that no process has used for
a week is removed (two checkouts side by side keep theirs). ``NUMBA_CACHE_DIR``, if set, is left
as the user set it.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path

import numba

UNUSED_FOR = 7 * 24 * 3600.0  # [s]


def cache_directory(package: Path, root: Path) -> Path:
    """``root / numba-<hash>``, the hash of the relative path and contents of every ``*.py`` under
    ``package``."""
    digest = hashlib.sha1()
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return root / f"numba-{digest.hexdigest()[:16]}"


def prune(root: Path, current: Path, now: float) -> None:
    """Remove the ``numba-*`` directories under ``root`` other than ``current`` that were last used
    (modified) more than ``UNUSED_FOR`` before ``now`` [s since the epoch]."""
    for old in root.glob("numba-*"):
        try:
            if old != current and old.stat().st_mtime < now - UNUSED_FOR:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass


def configure() -> None:
    """Point numba's cache at this version's directory (call before any kernel is defined)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "walksim"
    current = cache_directory(Path(__file__).resolve().parent, root)
    try:
        current.mkdir(parents=True, exist_ok=True)
        os.utime(current)  # last used now
    except OSError:
        return  # not writable: numba falls back to its own locations
    prune(root, current, time.time())
    numba.config.CACHE_DIR = str(current)
