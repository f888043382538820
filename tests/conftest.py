"""Settings of the whole suite."""

import os

# The ahead-of-time compiled kernels check their arguments against their signatures in the tests
# (a wrong dtype or layout would crash or read wrong values unchecked; walksim._aot).
os.environ.setdefault("WALKSIM_AOT_CHECK", "1")


def load_script(name: str):
    """The repository's ``scripts/<name>.py`` as a module, or the test skipped where the tests
    run against an installed package (without the repository's scripts/)."""
    import importlib.util
    from pathlib import Path

    import pytest

    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    if not path.is_file():
        pytest.skip("the repository's scripts/ are not here (the tests run against an installed package)")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
