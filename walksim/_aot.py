"""The kernels that Python calls, compiled ahead of time into the extension ``walksim._kernels``.

Building the wheel (``setup.py``, or ``pip install`` of the source) compiles the entry points
below with numba's ahead-of-time compiler into one extension module, with their signatures, so
that an installed walksim runs its first simulation without compiling anything. ``compiled``
gives Python call sites the extension's function, or the numba dispatcher when the extension is
missing (numba without ``numba.pycc``, a build that skipped it), was built from other kernel
sources than the ones loaded (an edited checkout: its digest is that of the kernel sources,
``_kernel_cache.kernel_digest``, so a stale extension is never used), or ``WALKSIM_AOT=0`` is set.
The dispatcher then compiles on the first call into the kernel cache, as without the extension.
That fallback is silent (no warning in a run); ``status()`` says which it was and why
(``walksim --version`` and ``scripts/bench_loop.py`` print it).

Kernels call one another as numba dispatchers; only the calls from Python go through here.
"""

from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

EXTENSION = "_kernels"
_DIGEST_BITS = 60  # of the kernel sources' sha1, exported as an int64

# "module:function" -> argument types. Arrays are C-contiguous (``::1``) where every caller passes
# one; MuJoCo's contact fields are strided views, hence ``sense``'s any-layout arrays.
ENTRY_POINTS = {
    "walksim.app.record_kernels:buffer_tick":
        "(int64, float64, float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], int64,"
        " float64[:], float64[:], float64, float64[:], float64, float64[::1], float64[:, :, ::1], float64[:, :, ::1],"
        " float64[:, ::1])",
    "walksim.control.ik_kernels:task_errors":
        "(float64[::1], float64[::1], float64[::1], float64[:, ::1], float64[:, :, ::1], float64[:, :, ::1])",
    "walksim.control.ik_kernels:ik_step":
        "(float64[:, ::1], float64[::1], float64[::1], float64, float64, float64[::1], float64[::1], float64[::1],"
        " float64[::1], float64[:, ::1], float64[::1], float64[::1], float64[::1], float64[::1])",
    "walksim.control.ik_kernels:ik_solve":
        "(float64[::1], int64[:, ::1], float64[:, :, ::1], float64[:, ::1], int64[::1], float64[:, :, ::1], float64[::1],"
        " float64[:, :, ::1], float64[:, ::1], float64[::1], float64, float64, float64, float64[::1], float64[::1],"
        " float64[::1], float64, int64, int64, float64[::1], float64[::1])",
    "walksim.control.ik_kernels:ik_solve_poses":
        "(float64[::1], int64[:, ::1], float64[:, :, ::1], float64[:, ::1], int64[::1], float64[:, :, ::1], float64[::1],"
        " float64[:, ::1], float64, float64[::1], float64, float64, float64, float64[::1], float64[::1], float64[::1],"
        " float64, int64, int64, float64[::1], float64[::1])",
    "walksim.control.tick_kernels:contact_torques":
        "(float64[::1], int64[:, ::1], float64[:, :, ::1], float64[:, ::1], int64[::1], float64[:, :, ::1], float64[::1],"
        " int64[::1], int64[::1], float64[::1], float64[::1], float64[::1], float64, float64, float64[:, :, ::1],"
        " float64[:, :, ::1], float64[:, ::1], float64[:, ::1], float64[::1])",
    "walksim.control.tick_kernels:joint_command":
        "(float64[::1], int64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64[:, ::1], float64,"
        " float64, int64, float64, int64, float64[::1], float64, int64[::1], float64[::1], float64[::1], float64[::1],"
        " float64[::1], float64[::1], float64[::1], float64[::1])",
    "walksim.control.tick_kernels:tick_command":
        "(float64[:, ::1], float64[:, ::1], float64, float64, float64, float64[::1], float64, float64, float64[::1],"
        " float64, float64[::1], float64[::1], int64, float64[::1], int64[::1], float64[::1], float64[::1],"
        " float64[::1], float64, int64, float64, int64, float64[::1], float64, boolean, float64[::1], float64[::1],"
        " float64[::1], float64[::1], float64[::1], float64[::1])",
    "walksim.control.tick_kernels:replan_states":
        "(float64[::1], float64[::1], float64[::1], float64[:, ::1], float64[:, ::1], float64, float64, float64,"
        " float64, float64, float64[::1], float64[::1], float64, float64[:, ::1], float64[:, ::1], float64[:, ::1])",
    "walksim.control.tick_kernels:measured_state":
        "(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64[::1], int64[::1], float64[::1],"
        " float64[::1], float64[::1], float64[::1], float64[::1])",
    "walksim.planning.lipm:propagate": "(float64[:, ::1], float64[:, ::1], float64, float64, float64)",
    "walksim.planning.mpc.fused:solve_fixed":
        "(int64[:, ::1], float64[::1], int64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], int64[::1],"
        " float64[:, ::1], float64[:, ::1], float64[::1], int64, int64)",
    "walksim.planning.mpc.fused_variable:solve_variable":
        "(int64[:, ::1], float64[::1], int64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1],"
        " float64[:, :, ::1], float64[:, ::1], float64[::1], int64[::1], float64[:, ::1], float64[:, ::1], int64,"
        " float64, float64)",
    "walksim.planning.mpc.fused_variable:displaced":
        "(float64[:, ::1], float64[:, ::1], int64[::1], float64[:, ::1])",
    "walksim.planning.mpc.fused_variable:referenced": "(float64[:, ::1], float64[:, ::1], int64[::1])",
    "walksim.planning.mpc.screen:reference_feasible": "(int64, float64[:, ::1], float64[:, ::1])",
    "walksim.planning.mpc.screen:screen":
        "(float64[:, ::1], float64[::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], boolean[::1], int64,"
        " float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1])",
    "walksim.planning.mpc.objective:gradient_z":
        "(float64[:, ::1], float64[::1], float64[::1], float64, float64[:, ::1], float64[:, :])",
    "walksim.planning.mpc.objective:jerks_from_zmp":
        "(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1])",
    "walksim.planning.mpc.qp:general_qp":
        "(float64[:, ::1], float64[::1], float64[:, ::1], float64[:, ::1], float64[::1], float64[:, ::1],"
        " float64[:, ::1], boolean[::1], int64, float64[:, ::1], float64[:, ::1], float64[:, ::1], float64, float64,"
        " float64, boolean, int64, boolean)",
    "walksim.planning.mpc.window:bound_swing_zone":
        "(float64[:, ::1], int64, int64, float64[:, ::1], boolean[::1], float64, float64)",
    "walksim.planning.mpc.window:window_arrays":
        "(int64, int64, int64[::1], int64[::1], float64[::1], int64[::1], int64[::1], float64[:, ::1], float64[::1],"
        " boolean[::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64, float64, boolean, float64,"
        " float64, boolean, float64[::1])",
    "walksim.plants.contact_kernels:sense":
        "(int32[:, :], float64[:, :], int32[:], int32[:], float64[:, :], float64[:, :], float64[:], boolean,"
        " int64[:], float64[:, :], float64[:, :], float64[:, :])",
    "walksim.plants.contact_kernels:floor_touch": "(int32[:, :], int64, boolean[::1])",
    "walksim.plants.contact_kernels:plant_state":
        "(int32[:, :], float64[:, :], int32[:], int32[:], float64[:, :], float64[:, :], float64[:], boolean,"
        " int64[:], float64[:, :], float64[:, :], float64[:, :], float64[::1], float64[::1], int64[::1], int64[::1],"
        " int64, boolean[::1], float64[:, ::1], float64[:, ::1], int64)",
    "walksim.plants.servo_kernels:actuator_commands":
        "(float64[:, ::1], float64[:], float64[:], float64[:], float64[::1], float64[::1], float64, boolean)",
    "walksim.qp.activeset:inverse_factor": "(float64[:, ::1],)",
    "walksim.qp.activeset:dual_solve":
        "(float64[:, ::1], float64[::1], float64[:, ::1], float64[::1], float64[::1], float64[::1], float64[::1],"
        " float64, int64)",
}


def exported_name(entry: str) -> str:
    """The extension's name of an entry point ``module:function``."""
    module, function = entry.split(":")
    return module.removeprefix("walksim.").replace(".", "_") + "__" + function


def digest_value(digest: str) -> int:
    """The kernel sources' hex digest as the int64 the extension exports."""
    return int(digest, 16) >> (4 * len(digest) - _DIGEST_BITS)


_loaded: object | None | bool = False  # False: not looked for yet
_status = ""  # why _loaded is what it is (``status``), set with it


def _extension():
    """The extension module if it was built from the kernel sources loaded now and
    ``WALKSIM_AOT`` is not ``0``, else None."""
    global _loaded, _status
    if _loaded is False:
        from ._kernel_cache import package_digest

        module = None
        if os.environ.get("WALKSIM_AOT", "1") == "0":
            _status = "disabled (WALKSIM_AOT=0)"
        else:
            try:
                module = importlib.import_module(f"walksim.{EXTENSION}")
            except ModuleNotFoundError as exc:
                _status = "not built" if exc.name == f"walksim.{EXTENSION}" else f"not loadable: {exc}"
            except ImportError as exc:  # (a file for another Python, an undefined symbol)
                _status = f"not loadable: {exc}"
        if module is not None:
            if module.digest() == digest_value(package_digest()):
                _status = "compiled"
            else:
                _status = f"stale: {_stale(module)}"
                module = None
        _loaded = module
    return _loaded


def _stale(module) -> str:
    """What a stale extension ``module`` is: its file and, if it is this package's, the files of
    the digest modified after it (a hint: the extension records the digest of them all, not of
    each). An editable install can find another checkout's (setuptools' finder, when this one has
    none); its files' times say nothing of this checkout's."""
    from ._kernel_cache import digested_files

    path = getattr(module, "__file__", None)
    if path is None:
        return f"walksim.{EXTENSION} built from other kernel sources"
    path, package = Path(path).resolve(), Path(__file__).resolve().parent
    if path.parent != package:
        return f"{path} built from other kernel sources (another checkout's)"
    built = path.stat().st_mtime
    newer = [p.relative_to(package).as_posix() for p in digested_files(package) if p.stat().st_mtime > built]
    if len(newer) > 3:
        newer[3:] = [f"{len(newer) - 3} more"]
    return f"{path.name} built from other kernel sources" + (f" (newer than it: {', '.join(newer)})" if newer else "")


def status() -> str:
    """Which kernels Python calls: ``compiled`` (the extension's), or why the numba dispatchers
    instead: ``stale: ...`` (built from other kernel sources than these; ``scripts/build_kernels.py``
    rebuilds it), ``disabled (WALKSIM_AOT=0)``, ``not built``, or ``not loadable: <error>``."""
    _extension()
    return _status


class _FirstCall:
    """A dispatcher that compiles (or loads from the cache) its entry point's signature on the
    first call, not at import, and then no other (as numba's ``njit(signature)`` does): a strided
    and a contiguous array would otherwise compile ``sense`` twice."""

    def __init__(self, dispatcher, signature: str):
        self._call, self._dispatcher, self._signature = self._first, dispatcher, signature

    def _first(self, *args):
        from numba.core import sigutils

        if tuple(sigutils.normalize_signature(self._signature)[0]) not in self._dispatcher.signatures:
            self._dispatcher.compile(self._signature)
            self._dispatcher.disable_compile()
        self._call = self._dispatcher
        return self._dispatcher(*args)

    def __call__(self, *args):
        return self._call(*args)


_FIRST_CALLS: dict[str, _FirstCall] = {}


def _checked(function: Callable, entry: str, signature: str) -> Callable:
    """``function`` (an extension's) behind a check of every argument against ``signature``.

    The extension's wrappers trust their callers as C code does: a float32 array where float64
    is declared crashes the process, a strided one where ``::1`` is declared reads wrong values.
    The check costs microseconds a call, so it runs where ``WALKSIM_AOT_CHECK=1`` (the tests)."""
    from numba.core import sigutils, types
    from numba.np.numpy_support import as_dtype

    declared, _ = sigutils.normalize_signature(signature)
    scalars = {"int64": (int, np.integer), "float64": (float, int, np.floating, np.integer), "bool": (bool, np.bool_)}

    def check(*args):
        for i, (arg, t) in enumerate(zip(args, declared, strict=True)):
            if isinstance(t, types.Array):
                ok = (isinstance(arg, np.ndarray) and arg.dtype == as_dtype(t.dtype) and arg.ndim == t.ndim
                      and (t.layout != "C" or arg.flags.c_contiguous))
                what = f"{getattr(arg, 'dtype', type(arg).__name__)} {getattr(arg, 'ndim', '')}-d"
            else:
                ok, what = isinstance(arg, scalars[str(t)]), type(arg).__name__
            if not ok:
                raise TypeError(f"{entry}: argument {i} is {what}, the signature declares {t}")
        return function(*args)

    return check


def compiled(dispatcher) -> Callable:
    """The function Python should call for the numba kernel ``dispatcher`` (an entry point): the
    extension's, or the dispatcher compiling its entry point's signature."""
    entry = f"{dispatcher.py_func.__module__}:{dispatcher.py_func.__name__}"
    signature = ENTRY_POINTS[entry]
    module = _extension()
    if module is None:  # one per entry point: two modules call inverse_factor
        return _FIRST_CALLS.setdefault(entry, _FirstCall(dispatcher, signature))
    function = getattr(module, exported_name(entry))
    return _checked(function, entry, signature) if os.environ.get("WALKSIM_AOT_CHECK") == "1" else function


@contextlib.contextmanager
def _array_type_from_environment():
    """While compiling: box returned arrays with ``ndarray`` read from the function's environment.

    numba's boxing of an array embeds its Python type pickled and unpickles it at every call;
    under pycc that is a ``pickle.loads`` per returned array (about 2 us; numba's JIT memoises
    it), which doubled the cost of the kernels that return several arrays. The dtype is already
    read from the environment's constants; the type is read the same way here. Without numba's
    expected internals nothing is changed (the extension is then only slower)."""
    try:
        from llvmlite import ir
        from numba.core import boxing, cgutils, pythonapi, types
        from numba.np import numpy_support

        boxers = pythonapi._boxers.functions
        original = boxers[types.Array]
        assert original is boxing.box_array
    except (ImportError, AttributeError, KeyError, AssertionError):
        yield
        return

    def box_array(typ, val, c):
        if not c.context.enable_nrt or c.env_manager is None:
            return original(typ, val, c)
        dtype = c.env_manager.read_const(c.env_manager.add_const(numpy_support.as_dtype(typ.dtype)))
        pytype = c.env_manager.read_const(c.env_manager.add_const(typ.box_type))
        api = c.pyapi
        fnty = ir.FunctionType(api.pyobj, [api.voidptr, api.pyobj, ir.IntType(32), ir.IntType(32), api.pyobj])
        adapt = api._get_function(fnty, name="NRT_adapt_ndarray_to_python_acqref")
        ndim = c.context.get_constant(types.int32, typ.ndim)
        writable = c.context.get_constant(types.int32, int(typ.mutable))
        pointer = cgutils.alloca_once_value(c.builder, val)
        boxed = c.builder.call(adapt, [c.builder.bitcast(pointer, api.voidptr), pytype, ndim, writable, dtype])
        c.context.nrt.decref(c.builder, typ, val)  # the new array holds the reference now
        return boxed

    boxers[types.Array] = box_array
    try:
        yield
    finally:
        boxers[types.Array] = original


def build(output: Path, digest: str) -> None:
    """Compile every entry point into the extension file ``output``, with ``digest`` (the kernel
    sources', hex) as its ``digest()``. Needs only numba and numpy."""
    import numba
    from numba.pycc import CC

    cc = CC(EXTENSION)
    cc.output_dir = str(output.parent)
    cc.output_file = output.name
    for entry, signature in ENTRY_POINTS.items():
        module, function = entry.split(":")
        dispatcher = getattr(importlib.import_module(module), function)
        cc.export(exported_name(entry), signature)(dispatcher.py_func)
    value = numba.int64(digest_value(digest))
    cc.export("digest", "int64()")(lambda: value)
    with _array_type_from_environment():
        cc.compile()
