"""The ahead-of-time compiled kernels (walksim._kernels): used only when built from the loaded
sources, and the same runs as the numba dispatchers they replace."""

import json
import os
import subprocess
import sys
import types

import numba
import numpy as np
import pytest
from numba.core import sigutils

from walksim import _aot, _kernel_cache
from walksim.plants.contact_kernels import floor_touch

BUILT = _aot._extension() is not None


def test_every_entry_point_is_a_kernel_with_a_parseable_signature():
    import importlib

    for entry, signature in _aot.ENTRY_POINTS.items():
        module, function = entry.split(":")
        dispatcher = getattr(importlib.import_module(module), function)
        assert isinstance(dispatcher, numba.core.registry.CPUDispatcher), entry
        args, _ = sigutils.normalize_signature(signature)
        assert len(args) == dispatcher.py_func.__code__.co_argcount, entry


def test_an_extension_is_used_only_if_built_from_the_loaded_sources(monkeypatch):
    """A checkout edited after its build (another digest) or WALKSIM_AOT=0 falls back to the dispatchers."""
    current = _aot.digest_value(_kernel_cache.package_digest())
    monkeypatch.setattr(_aot, "_status", _aot._status)  # (restored with _loaded)
    for digest, env, used in ((current, "1", True), (current ^ 1, "1", False), (current, "0", False)):
        fake = types.ModuleType("walksim._kernels")
        fake.digest = lambda d=digest: d
        monkeypatch.setitem(sys.modules, "walksim._kernels", fake)
        monkeypatch.setenv("WALKSIM_AOT", env)
        monkeypatch.setattr(_aot, "_loaded", False)
        assert (_aot._extension() is fake) == used, (digest == current, env)


def test_the_status_says_why_the_extension_is_not_used(monkeypatch, tmp_path, capsys):
    """``status`` names the fallback (nothing rebuilt: the digest of the sources is changed), and
    ``walksim --version`` prints it on stdout, nothing on stderr."""
    from walksim.app.cli import main

    monkeypatch.setattr(_aot, "_status", _aot._status)  # (restored with _loaded)
    fake = types.ModuleType("walksim._kernels")
    built_from = _aot.digest_value(_kernel_cache.package_digest())  # these sources
    fake.digest = lambda: built_from
    monkeypatch.setitem(sys.modules, "walksim._kernels", fake)
    for env, status in (("1", "compiled"), ("0", "disabled (WALKSIM_AOT=0)")):
        monkeypatch.setenv("WALKSIM_AOT", env)
        monkeypatch.setattr(_aot, "_loaded", False)
        assert _aot.status() == status
    monkeypatch.setenv("WALKSIM_AOT", "1")
    monkeypatch.setattr(_aot, "_loaded", False)
    monkeypatch.setattr(_kernel_cache, "package_digest", lambda: "f" * 40)  # an edited kernel source
    assert _aot.status().startswith("stale: ") and _aot._extension() is None
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    out = capsys.readouterr()
    assert exit_.value.code == 0 and out.err == ""
    assert out.out.splitlines()[1] == f"kernels: {_aot.status()}"

    # A stale extension file: its name and the digest's files newer than it (in a package made
    # here: its _aot.py and one kernel module), or its path if it is not the package's.
    package = tmp_path / "walksim"
    package.mkdir()
    (package / "_aot.py").write_text("")
    (package / "kernels.py").write_text("import numba\n\n@numba.njit\ndef f():\n    return 1\n")
    (package / "other.py").write_text("")
    built = package / "_kernels.so"
    built.write_bytes(b"")
    for old in (built, package / "other.py"):
        os.utime(old, (0, 0))
    fake.__file__ = str(built)
    monkeypatch.setattr(_aot, "__file__", str(package / "_aot.py"))
    monkeypatch.setattr(_aot, "_loaded", False)
    assert _aot.status() == "stale: _kernels.so built from other kernel sources (newer than it: _aot.py, kernels.py)"
    fake.__file__ = str(tmp_path / "_kernels.so")
    monkeypatch.setattr(_aot, "_loaded", False)
    assert _aot.status() == f"stale: {tmp_path / '_kernels.so'} built from other kernel sources (another checkout's)"

    monkeypatch.setitem(sys.modules, "walksim._kernels", None)  # (import raises ModuleNotFoundError)
    monkeypatch.setattr(_aot, "_loaded", False)
    assert _aot.status() == "not built"
    monkeypatch.delitem(sys.modules, "walksim._kernels")
    monkeypatch.setattr(sys.modules["walksim"], "__path__", [str(package)])  # finds the empty _kernels.so first
    monkeypatch.setattr(_aot, "_loaded", False)
    assert _aot.status().startswith(f"not loadable: {built}")


def test_without_the_extension_a_call_compiles_the_entry_points_signature_only():
    """MuJoCo's contact pairs are strided views: one any-layout signature serves both layouts."""
    strided = np.array([[0, 9, 3, 9], [2, 9, 0, 9], [0, 9, 1, 9]], dtype=np.int32)[:, ::2]
    assert not strided.flags.c_contiguous
    call = _aot._FirstCall(floor_touch, _aot.ENTRY_POINTS["walksim.plants.contact_kernels:floor_touch"])
    soles = np.array([False, True, False, False])
    assert call(strided, 0, soles) == 3
    assert call(np.ascontiguousarray(strided[1:]), 0, soles) == 2
    assert len(floor_touch.signatures) == 1


def test_the_built_extension_exports_every_entry_point():
    if not BUILT:
        pytest.skip("walksim._kernels not built from these sources (WALKSIM_NO_AOT, or an edit since the build)")
    for entry in _aot.ENTRY_POINTS:
        assert callable(getattr(_aot._extension(), _aot.exported_name(entry))), entry


_RUN = """
import json, walksim, walksim.resources
result = walksim.simulate(walksim.load_scenario(walksim.resources.scenario_path("push_lateral")), "l1").to_dict()
print(json.dumps({k: result[k] for k in ("fell", "fall_time", "sim_time", "zmp_margin_min", "footsteps")}))
"""


@pytest.mark.slow
def test_a_run_is_the_same_with_the_extension_and_with_the_dispatchers():
    """push_lateral with l1 (a push, a displaced step, MuJoCo's contacts through ``sense``): the
    same outcome and footsteps to 1e-9 m, the refactoring rule; both are numba's code of the
    same kernels."""
    if not BUILT:
        pytest.skip("walksim._kernels not built from these sources")
    runs = []
    for flag in ("1", "0"):
        out = subprocess.run([sys.executable, "-c", _RUN], capture_output=True, text=True, check=True,
                             env={**os.environ, "WALKSIM_AOT": flag})
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    aot, jit = runs
    assert (aot["fell"], aot["fall_time"], aot["sim_time"]) == (jit["fell"], jit["fall_time"], jit["sim_time"])
    assert abs(aot["zmp_margin_min"] - jit["zmp_margin_min"]) <= 1e-9
    assert len(aot["footsteps"]) == len(jit["footsteps"]) > 10
    for a, j in zip(aot["footsteps"], jit["footsteps"]):
        for key in ("reference", "planned", "actual"):
            assert np.max(np.abs(np.subtract(a[key], j[key]))) <= 1e-9, (a["index"], key)
        assert abs(a["touchdown_time"] - j["touchdown_time"]) <= 1e-9


def test_the_tests_check_the_extensions_arguments():
    """float32 where float64 is declared, a strided array where ``::1`` is, a missing argument."""
    entry = "walksim.qp.activeset:inverse_factor"
    call = _aot._checked(lambda H: H, entry, _aot.ENTRY_POINTS[entry])
    H = np.eye(4)
    assert call(H) is H
    for bad in (H.astype(np.float32), np.eye(8)[::2, ::2], H[0]):
        with pytest.raises(TypeError, match="inverse_factor: argument 0"):
            call(bad)
    with pytest.raises(ValueError):
        call()
