"""The package's shape (docs/architecture.md): stage packages in layers, arrows pointing one way,
small modules and functions."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "mvbench"

#: Each package (or top-level module) may import only from its own layer's foundation and below.
LAYERS = [
    {"errors", "_version"},
    {"bounds", "extras", "fileio", "grid"},
    {"geometry"},
    {"calibration"},
    {"datasets"},
    {"views"},
    {"calib", "masks"},
    {"evaluation"},
    {"synth", "outside", "baseline", "tracking"},
    {"demo", "leaderboard"},
    {"commands"},
    {"cli"},
    {"__main__"},
]
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}
TOP_LEVEL_ALLOWED = 8          # modules directly in mvbench/ besides __init__, __main__, _version


def _modules():
    for f in sorted(PKG.rglob("*.py")):
        rel = f.relative_to(PKG).with_suffix("")
        yield f, rel.parts


def _unit(parts) -> str:
    """The package (or top-level module) a module belongs to."""
    return parts[0]


def _imports(tree) -> set[str]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "mvbench":
            parts = node.module.split(".")[1:]
            if parts:
                out.add(parts[0])
            else:                                   # from mvbench import x
                out.update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "mvbench" and len(parts) > 1:
                    out.add(parts[1])
    return out


def test_every_package_sits_in_a_layer():
    units = {_unit(parts) for _, parts in _modules() if parts != ("__init__",)}
    assert units <= set(LAYER), f"packages not placed in a layer: {sorted(units - set(LAYER))}"


MODULES = list(_modules())
IDS = ["/".join(parts) for _, parts in MODULES]


@pytest.mark.parametrize("f,parts", MODULES, ids=IDS)
def test_imports_point_down_the_layers(f, parts):
    if parts == ("__init__",):       # the package root re-exports lazily
        return
    me = _unit(parts)
    for dep in _imports(ast.parse(f.read_text())):
        if dep == me or dep not in LAYER:
            continue
        assert LAYER[dep] < LAYER[me], f"mvbench/{'/'.join(parts)}.py ({me}) imports {dep}, which is not below it"


def test_at_most_eight_modules_at_the_top():
    top = [p.stem for p in PKG.glob("*.py") if p.stem not in ("__init__", "__main__", "_version")]
    assert len(top) <= TOP_LEVEL_ALLOWED, f"{len(top)} top-level modules: {sorted(top)}"


def _long_functions(tree, limit):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if n > limit:
                yield node.name, node.lineno, n


@pytest.mark.parametrize("f,parts", MODULES, ids=IDS)
def test_modules_and_functions_are_one_idea_long(f, parts):
    text = f.read_text()
    n = text.count("\n")
    assert n <= 500, f"mvbench/{'/'.join(parts)}.py has {n} lines (at most 500)"
    long = list(_long_functions(ast.parse(text), 80))
    assert not long, f"mvbench/{'/'.join(parts)}.py: functions over 80 lines: " + \
        ", ".join(f"{name} (line {line}, {k} lines)" for name, line, k in long)
