"""The package's layers: imports run one way, from the application down to the solvers."""

import ast
from pathlib import Path

import walksim

PACKAGE = Path(walksim.__file__).resolve().parent
# Lower rank: lower layer. A module may import its own layer or lower ones, never a higher one.
RANK = {"errors": 0, "result": 0, "outputs": 0, "resources": 0, "_kernel_cache": 0, "_aot": 0, "_version": 0, "qp": 1, "planning": 2, "plants": 3, "scenario": 4,
        "control": 5, "simulate": 6, "app": 7, "__init__": 8, "__main__": 8}


def _layer(parts: list[str]) -> str:
    return parts[0].removesuffix(".py")


def _imports(path: Path):
    """(imported module's parts under walksim, imported names) of every import of walksim code in a
    file, at any depth (imports inside functions count too)."""
    here = list(path.relative_to(PACKAGE).parts[:-1])
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1] if node.level > 1 else here
                parts = base + (node.module.split(".") if node.module else [])
            elif node.module and node.module.split(".")[0] == "walksim":
                parts = node.module.split(".")[1:]
            else:
                continue
            if not parts:  # from . import x: the package's own module x, or a name of its __init__
                name = node.names[0].name
                parts = [name] if name in RANK else ["__init__"]
            yield parts, [a.name for a in node.names]


def test_imports_run_one_way_and_no_private_name_is_imported():
    """Every import of walksim code goes to the same layer or a lower one (so there is no import
    circle between layers), and no module imports another's private name."""
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE).parts)
        mine = RANK[_layer(parts)]
        for target, names in _imports(path):
            if RANK[_layer(target)] > mine:
                bad.append(f"{'/'.join(parts)} imports {'.'.join(target)} (a higher layer)")
            private = [n for n in names if n.startswith("_") and not n.startswith("__") and n != "_kernel_cache"]
            if private:
                bad.append(f"{'/'.join(parts)} imports private {private} from {'.'.join(target)}")
    assert not bad, "\n".join(bad)


def test_every_package_says_what_it_owns():
    """Each subpackage opens with a docstring."""
    for init in PACKAGE.rglob("__init__.py"):
        assert ast.get_docstring(ast.parse(init.read_text())), init
