"""The compiled-kernel cache: one directory per version of the sources, stale ones pruned."""

import os
import time
from pathlib import Path

import walksim
from walksim._kernel_cache import UNUSED_FOR, cache_directory, kernel_digest, kernel_sources, prune


def test_the_directory_follows_the_kernel_sources_and_nothing_else(tmp_path):
    """numba alone would reuse a caller's cache after a change in a kernel it calls from another
    file; the directory follows the kernel modules and what they import (transitively), so it
    does not, while an edit to a module outside that set keeps the compiled kernels."""
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "caller.py").write_text("import numba\nfrom .sub.callee import f\n\n@numba.njit(cache=True)\ndef g():\n    return f()\n")
    (package / "sub" / "callee.py").write_text("from ..constants import K\n\ndef f():\n    return K\n")
    (package / "constants.py").write_text("K = 1\n")
    (package / "cli.py").write_text("from .caller import g\n")
    assert [p.relative_to(package).as_posix() for p in kernel_sources(package)] == ["caller.py", "constants.py", "sub/callee.py"]
    first = cache_directory(kernel_digest(package), tmp_path / "cache")
    (package / "cli.py").write_text("from .caller import g  # an edit\n")
    assert cache_directory(kernel_digest(package), tmp_path / "cache") == first
    for name, text in (("sub/callee.py", "from ..constants import K\n\ndef f():\n    return -K\n"), ("constants.py", "K = 2\n")):
        old = (package / name).read_text()
        (package / name).write_text(text)
        assert cache_directory(kernel_digest(package), tmp_path / "cache") != first
        (package / name).write_text(old)
    assert cache_directory(kernel_digest(package), tmp_path / "cache") == first
    assert first.parent == tmp_path / "cache" and first.name.startswith("numba-")


def test_no_kernel_depends_on_the_command_line_the_scenario_loader_or_the_recorder():
    """An edit to the command line, the scenario loader or the recorder recompiles no kernel;
    fused.py's callees count."""
    package = Path(walksim.__file__).resolve().parent
    names = {p.relative_to(package).as_posix() for p in kernel_sources(package)}
    assert not names & {"app/cli.py", "scenario.py", "app/recording.py", "app/check.py", "app/sweep.py", "simulate.py",
                        "resources.py", "control/controller.py", "plants/mujoco_plant.py"}
    assert {"planning/mpc/fused.py", "qp/fixedqp.py", "planning/mpc/qp.py", "planning/mpc/window.py",
            "qp/boxqp.py"} <= names


def test_prune_removes_only_directories_unused_for_a_week(tmp_path):
    now = time.time()
    current, recent, stale = (tmp_path / f"numba-{name}" for name in ("current", "recent", "stale"))
    for d in (current, recent, stale):
        d.mkdir()
    os.utime(stale, (now - UNUSED_FOR - 60, now - UNUSED_FOR - 60))
    os.utime(current, (now - 2 * UNUSED_FOR, now - 2 * UNUSED_FOR))  # the current one stays anyway
    prune(tmp_path, current, now)
    assert current.exists() and recent.exists() and not stale.exists()


def test_a_compile_says_so_once_on_stderr(capsys):
    """The first kernel of walksim that numba compiles (a cache miss) prints one line; later ones
    and other packages' kernels print nothing."""
    import numba

    from walksim import _kernel_cache

    def twice(x):
        return 2 * x

    def thrice(x):
        return 3 * x

    def other(x):
        return x

    twice.__module__ = thrice.__module__ = "walksim.test_notice"
    said = _kernel_cache._CompileNotice.said
    _kernel_cache._CompileNotice.said = False
    try:
        numba.njit(other)(1)
        assert capsys.readouterr().err == ""
        numba.njit(twice)(1)
        numba.njit(thrice)(1)
        err = capsys.readouterr().err
    finally:
        _kernel_cache._CompileNotice.said = said
    assert err.splitlines() == [f"walksim: compiling kernels, once (about {_kernel_cache.COMPILE_SECONDS} s)"]
