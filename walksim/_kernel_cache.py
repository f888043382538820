"""Where numba keeps walksim's compiled kernels, and the one line a user sees while they compile.

numba invalidates a cached kernel only when its own source file changes, not when a kernel it
calls from another file does (``mpc/fused.py`` compiles in ``mpc/fixedqp.py``, ``mpc/qp.py`` and
``mpc/window.py``): after an edit or a ``git pull`` that touches only the callee, the caller would
load stale machine code. The cache directory is therefore keyed on a hash of the kernel sources:
every module that defines a kernel and every walksim module such a module imports, transitively
(a kernel can call a kernel, or freeze a constant, only from a module its file imports). An edit
to any other file (``cli.py``, ``scenario.py``, ``log.py``, ...) keeps the compiled kernels. The
directory is under ``$XDG_CACHE_HOME/walksim`` (default ``~/.cache/walksim``, about 5 MB a
version); a version's directory that no process has used for a week is removed (two checkouts
side by side keep theirs). ``NUMBA_CACHE_DIR``, if set, is left as the user set it. An installed
walksim calls the ahead-of-time compiled kernels of ``walksim._kernels`` (``_aot``) and compiles
nothing here; the cache serves a checkout without that extension, or edited since its build.
"""

from __future__ import annotations

import ast
import hashlib
import os
import re
import shutil
import sys
import time
from pathlib import Path

import numba

UNUSED_FOR = 7 * 24 * 3600.0  # [s]
# push_lateral l1 from an empty cache on an idle 2-core machine (2026-12-17, af7a98a): 48.6 s wall,
# of which the run itself takes 3.9 s warm (scripts/bench_cold_start.py); said to the user only.
COMPILE_SECONDS = 45
_DEFINES_KERNEL = re.compile(rb"^\s*@(numba\.)?(njit|jit)\b", re.MULTILINE)


def _imported(module: tuple[str, ...], tree: ast.AST, modules: dict[tuple[str, ...], Path]) -> set[tuple[str, ...]]:
    """The modules of the package (keys of ``modules``, path parts without ``.py``) that the
    module ``module`` imports; ``package`` itself is the top-level name ``walksim``."""
    found: set[tuple[str, ...]] = set()

    def add(parts: tuple[str, ...], names: list[str]) -> None:
        for candidate in (parts, parts + ("__init__",), *(parts + (n,) for n in names)):
            if candidate in modules:
                found.add(candidate)

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            names = [a.name for a in node.names]
            if node.level:
                base = module[: len(module) - node.level]
            elif node.module and node.module.split(".")[0] == "walksim":
                base, node_module = (), ".".join(node.module.split(".")[1:])
                add(tuple(node_module.split(".")) if node_module else (), names)
                continue
            else:
                continue
            add(base + tuple(node.module.split(".")) if node.module else base, names)
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "walksim":
                    add(tuple(parts[1:]), [])
    return found


def kernel_sources(package: Path) -> list[Path]:
    """The ``*.py`` files under ``package`` that compiled kernels can depend on: the modules that
    define a kernel (``@numba.njit``) and, transitively, the package's modules they import. Sorted."""
    modules = {p.relative_to(package).with_suffix("").parts: p for p in package.rglob("*.py")}
    todo = [m for m, p in modules.items() if _DEFINES_KERNEL.search(p.read_bytes())]
    seen = set(todo)
    while todo:
        module = todo.pop()
        try:
            tree = ast.parse(modules[module].read_bytes())
        except SyntaxError:
            continue  # its import fails anyway
        for dep in _imported(module, tree, modules) - seen:
            seen.add(dep)
            todo.append(dep)
    return sorted(modules[m] for m in seen)


def digested_files(package: Path) -> list[Path]:
    """The files ``kernel_digest`` hashes: the kernel sources (``kernel_sources``) under
    ``package`` and its ``_aot.py`` (the entry points' signatures), if any. Sorted."""
    aot = [package / "_aot.py"] if (package / "_aot.py").exists() else []
    return sorted({*kernel_sources(package), *aot})


def kernel_digest(package: Path) -> str:
    """The sha1 (hex) of the relative path and contents of the files under ``package`` that the
    compiled kernels depend on (``digested_files``)."""
    digest = hashlib.sha1()
    for path in digested_files(package):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


_PACKAGE_DIGEST: list[str] = []


def package_digest() -> str:
    """``kernel_digest`` of this walksim, computed once per process (about 0.1 s)."""
    if not _PACKAGE_DIGEST:
        _PACKAGE_DIGEST.append(kernel_digest(Path(__file__).resolve().parent))
    return _PACKAGE_DIGEST[0]


def cache_directory(digest: str, root: Path) -> Path:
    """``root / numba-<start of digest>``: the kernel cache of the kernel sources with that
    ``kernel_digest``."""
    return root / f"numba-{digest[:16]}"


def prune(root: Path, current: Path, now: float) -> None:
    """Remove the ``numba-*`` directories under ``root`` other than ``current`` that were last used
    (modified) more than ``UNUSED_FOR`` before ``now`` [s since the epoch]."""
    for old in root.glob("numba-*"):
        try:
            if old != current and old.stat().st_mtime < now - UNUSED_FOR:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass


class _CompileNotice(numba.core.event.Listener):
    """Says once per process, on stderr, that walksim's kernels are being compiled (numba fires
    ``numba:compile`` only on a cache miss, never when it loads a kernel)."""

    said = False
    compiles = 0  # kernels compiled in this process (walksim's and the numba functions they call)

    def on_start(self, event) -> None:
        _CompileNotice.compiles += 1
        if not _CompileNotice.said and getattr(event.data["dispatcher"].py_func, "__module__", "").startswith("walksim"):
            _CompileNotice.said = True
            print(f"walksim: compiling kernels, once (about {COMPILE_SECONDS} s)", file=sys.stderr, flush=True)

    def on_end(self, event) -> None:
        pass


def _quiet_slice_errors() -> None:
    """Give numba's array-slice assignment its plain error message instead of one that formats
    the two shapes: that formatting compiles numba's string machinery into the first kernel with a
    slice assignment (about 10 % of the cold compile time). A shape mismatch there is a walksim
    bug either way; the message still says what happened, only without the shapes."""
    try:
        from numba.core.extending import overload
        from numba.np import arrayobj
    except ImportError:
        return
    if not hasattr(arrayobj, "raise_with_shape_context") or getattr(arrayobj, "_walksim_plain", False):
        return

    def raise_slice_mismatch(src_shapes, index_shape):
        raise NotImplementedError

    @overload(raise_slice_mismatch)
    def _impl(src_shapes, index_shape):
        def impl(src_shapes, index_shape):
            raise ValueError("cannot assign slice from input of different size")
        return impl

    arrayobj.raise_with_shape_context = raise_slice_mismatch
    arrayobj._walksim_plain = True


def configure() -> None:
    """Point numba's cache at this version's directory and install the compile notice (call
    before any kernel is defined)."""
    numba.core.event.register("numba:compile", _CompileNotice())
    _quiet_slice_errors()
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "walksim"
    current = cache_directory(package_digest(), root)
    try:
        current.mkdir(parents=True, exist_ok=True)
        os.utime(current)  # last used now
    except OSError:
        return  # not writable: numba falls back to its own locations
    prune(root, current, time.time())
    numba.config.CACHE_DIR = str(current)


def compiles_so_far() -> int:
    """How many kernels this process has compiled (a cache miss each)."""
    return _CompileNotice.compiles
