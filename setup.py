"""What pyproject.toml cannot say: the top-level models/ and scenarios/ go into the wheel as the
package data walksim/models and walksim/scenarios (found with importlib.resources), one copy in
the repository, every model folder included without listing it."""

from pathlib import Path

from setuptools import find_namespace_packages, setup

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

setup(packages=packages, package_dir=package_dir, package_data=package_data)
