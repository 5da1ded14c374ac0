"""The packages stand in the order the data moves: no module imports one from a layer above its own."""

from __future__ import annotations

import ast

import pytest

from conftest import ROOT

# Bottom to top. A run's storage (its folder, checkpoints) is below training; what is made from a
# finished run (inference, export, codegen, video) above it; the sweep and the report above that.
LAYERS = [
    ("errors", "version", "extras", "machine"),
    ("spec",),
    ("robots",),
    ("tasks",),
    ("graph",),
    ("policy",),
    ("storage",),
    ("training",),
    ("runs",),
    ("study",),
    ("quickstart", "__init__"),
]
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}
PACKAGE = ROOT / "bsn"


def layer_of(module: str) -> int | None:
    """The layer of a bsn module ('bsn.training.update'), None for other packages."""
    parts = module.split(".")
    if parts[0] != "bsn":
        return None
    return RANK["__init__"] if len(parts) == 1 else RANK[parts[1]]


def imports_of(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, module) of every import, inside functions too; `from bsn import machine` is bsn.machine."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "bsn":
                found += [(node.lineno, f"bsn.{alias.name}") for alias in node.names if alias.name in RANK]
                found += [(node.lineno, "bsn") for alias in node.names if alias.name not in RANK]
            else:
                found.append((node.lineno, node.module))
    return found


def test_every_package_has_a_layer():
    packages = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir() if p.suffix == ".py" or p.is_dir()}
    assert packages - {"__pycache__"} == set(RANK)


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_imports_from_a_layer_above_its_own(path):
    module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
    own = layer_of(module)
    upward = [
        f"{path.relative_to(ROOT)}:{line} imports {name}"
        for line, name in imports_of(ast.parse(path.read_text()))
        if (layer := layer_of(name)) is not None and layer > own
    ]
    assert not upward


def test_the_check_sees_an_upward_import_inside_a_function():
    tree = ast.parse("def f():\n    from bsn.study.compare import compare\n    from bsn import machine\n")
    assert [layer_of(name) for _, name in imports_of(tree)] == [RANK["study"], RANK["machine"]]
