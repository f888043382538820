"""What pyproject.toml cannot say.

- The top-level models/ and scenarios/ go into the wheel as the package data walksim/models and
  walksim/scenarios (found with importlib.resources), one copy in the repository, every model
  folder included without listing it.
- The extension walksim._kernels: the kernels Python calls, compiled ahead of time by numba
  (``walksim/_aot.py``), so that an installed walksim compiles nothing at its first run. About 1.5
  minutes of the build. ``WALKSIM_NO_AOT=1`` skips it (the kernels then compile at the first run,
  into numba's cache), as does a numba without ``numba.pycc``.
"""

import os
import sys
import tempfile
import types
from pathlib import Path

from setuptools import Extension, find_namespace_packages, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
DATA = {"models": ["*"], "scenarios": ["*.md", "*.toml"]}

packages = [p for p in find_namespace_packages(include=["walksim", "walksim.*"]) if not p.endswith("__pycache__")]
package_dir = {}
package_data = {"walksim": ["py.typed"]}
for folder, patterns in DATA.items():
    for sub in sorted(d for d in [ROOT / folder, *(ROOT / folder).rglob("*")] if d.is_dir() and d.name != "__pycache__"):
        name = ".".join(["walksim", *sub.relative_to(ROOT).parts])
        packages.append(name)
        package_dir[name] = sub.relative_to(ROOT).as_posix()
        package_data[name] = patterns


class BuildKernels(build_ext):
    """Builds walksim._kernels with numba's ahead-of-time compiler instead of a C compiler's sources."""

    def build_extension(self, ext: Extension) -> None:
        if os.environ.get("WALKSIM_NO_AOT"):
            print("walksim: WALKSIM_NO_AOT set, kernels not compiled ahead of time", file=sys.stderr)
            return
        try:
            import numba.pycc  # noqa: F401
        except ImportError:
            print("walksim: this numba has no numba.pycc; the kernels will compile at the first run", file=sys.stderr)
            return
        # The kernel modules import only numpy and numba; walksim/__init__ (which imports the
        # rest of walksim) is bypassed with a bare package module, and numba's cache of the
        # callees it compiles on the way goes to a temporary folder, not into the source tree.
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="walksim-build-")
        os.environ["WALKSIM_AOT"] = "0"  # compile from the sources; never load an extension built before
        package = types.ModuleType("walksim")
        package.__path__ = [str(ROOT / "walksim")]
        sys.modules.setdefault("walksim", package)
        from walksim import _aot, _kernel_cache

        output = Path(self.get_ext_fullpath(ext.name))
        output.parent.mkdir(parents=True, exist_ok=True)
        print(f"walksim: compiling the kernels ahead of time into {output.name} (about 1.5 min)", file=sys.stderr)
        _aot.build(output, _kernel_cache.kernel_digest(ROOT / "walksim"))


setup(packages=packages, package_dir=package_dir, package_data=package_data,
      ext_modules=[Extension("walksim._kernels", sources=[])], cmdclass={"build_ext": BuildKernels})
