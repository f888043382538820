"""The compiled-kernel cache: one directory per version of the sources, stale ones pruned."""

import os
import time

from walksim._kernel_cache import UNUSED_FOR, cache_directory, prune


def test_a_change_in_any_source_file_gives_another_cache_directory(tmp_path):
    """numba alone would reuse a caller's cache after a change in a kernel it calls from another
    file; the directory follows the contents of every source file, so it does not."""
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "caller.py").write_text("x = 1\n")
    (package / "sub" / "callee.py").write_text("y = 2\n")
    first = cache_directory(package, tmp_path / "cache")
    (package / "sub" / "callee.py").write_text("y = 3\n")
    second = cache_directory(package, tmp_path / "cache")
    (package / "sub" / "callee.py").write_text("y = 2\n")
    assert first != second and cache_directory(package, tmp_path / "cache") == first
    assert first.parent == tmp_path / "cache" and first.name.startswith("numba-")


def test_prune_removes_only_directories_unused_for_a_week(tmp_path):
    now = time.time()
    current, recent, stale = (tmp_path / f"numba-{name}" for name in ("current", "recent", "stale"))
    for d in (current, recent, stale):
        d.mkdir()
    os.utime(stale, (now - UNUSED_FOR - 60, now - UNUSED_FOR - 60))
    os.utime(current, (now - 2 * UNUSED_FOR, now - 2 * UNUSED_FOR))  # the current one stays anyway
    prune(tmp_path, current, now)
    assert current.exists() and recent.exists() and not stale.exists()
