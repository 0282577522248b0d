"""The package's layers, from the bottom: model (physics); params and the ROS-free core; the
estimator; vehicle, the input routes and the friction-level identification; the codec (bag + CDR);
ros/ and api/ (which never import each other's modules); the verbs and the CLI (the benchmarks are
outside the package). Every import of every module (function-level ones too) goes down or stays in
its layer, and no modules import each other in a cycle."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "lugre_tire_ros"
LAYERS = [
    ("errors",),
    ("model",),
    ("params", "core", "scenarios"),
    ("estimator",),
    ("vehicle", "inputs", "identification"),
    ("bag",),
    ("ros", "api"),
    ("verbs", "cli"),
]
APART = {frozenset(("ros", "api"))}  # one layer, but neither imports the other
LAYER = {part: level for level, parts in enumerate(LAYERS) for part in parts}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_module(name: str) -> bool:
    path = PACKAGE.parent.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imports_of(path: Path) -> set[str]:
    """The package modules a module imports, anywhere in it."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {
                alias.name for alias in node.names if alias.name.split(".")[0] == PACKAGE.name
            }
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{base}.{node.module}" if node.module else base
            elif (node.module or "").split(".")[0] == PACKAGE.name:
                base = node.module
            else:
                continue
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if is_module(f"{base}.{alias.name}") else base)
    return {module for module in found if module != PACKAGE.name}


def part_of(module: str) -> str:
    return module.split(".")[1]


GRAPH = {module_name(path): imports_of(path) for path in PACKAGE.rglob("*.py")}


def test_every_part_has_a_layer():
    assert {part_of(module) for module in GRAPH if module != PACKAGE.name} <= set(LAYER)


def test_no_import_goes_up_or_across_ros_and_api():
    wrong = sorted(
        f"{module} imports {imported}"
        for module, imported_modules in GRAPH.items()
        if module != PACKAGE.name
        for imported in imported_modules
        if LAYER[part_of(imported)] > LAYER[part_of(module)]
        or frozenset((part_of(module), part_of(imported))) in APART
    )
    assert wrong == []


def test_no_import_cycle():
    state: dict[str, str] = {}
    cycles = []

    def visit(module: str, path: list[str]) -> None:
        state[module] = "open"
        for imported in sorted(GRAPH.get(module, ())):
            if state.get(imported) == "open":
                cycles.append(" -> ".join(path[path.index(imported) :] + [imported]))
            elif imported not in state:
                visit(imported, path + [imported])
        state[module] = "done"

    for module in sorted(GRAPH):
        if module not in state:
            visit(module, [module])
    assert not cycles, cycles


def test_the_walk_sees_the_imports_it_judges():
    """The walk itself: relative, absolute and function-level imports all resolve to modules."""
    assert "lugre_tire_ros.bag.cdr" in GRAPH["lugre_tire_ros.api.replay"]
    assert "lugre_tire_ros.core" in GRAPH["lugre_tire_ros.inputs"]
    # imported inside a function
    assert "lugre_tire_ros.model.loads" in GRAPH["lugre_tire_ros.params"]
    assert "lugre_tire_ros.ros.node" in GRAPH["lugre_tire_ros.cli"]
    assert all(is_module(imported) for imports in GRAPH.values() for imported in imports)
