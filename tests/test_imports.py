"""The package's import graph: no circles, dependencies point down the loop, no world named.

Read from the source (nothing is imported), late imports inside functions included; imports
under ``if TYPE_CHECKING:`` do not count. A package's ``__init__`` is the package.

Layers (DESIGN.md, "Conventions"): a module may import its own layer and those below it.
World packages sit beside evaluation: they import the framework, and the framework reaches them
only through the registry's loader (`vlmpc.worlds.registry.load_worlds`, by name at run time).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vlmpc"

# A module's layer is that of its top-level part (``vlmpc.<part>``).
LAYERS: dict[str, int] = {
    "types": 0,
    "atomic": 0,
    "interrupts": 0,
    "devices": 0,
    "versions": 0,
    "plugins": 0,
    "values": 0,  # the one validator of option values
    "appearance": 1,
    "config": 1,
    "language": 0,
    "worlds": 1,  # the registry, the World base class and the Env protocol
    "vlm": 2,
    "sampling": 2,
    "prediction": 2,
    "tracking": 2,
    "cost": 2,
    "fusion": 2,  # φ_C's boxes across steps: uses the tracker, beside it
    "data": 2,
    "planner_parts": 3,
    "planner": 3,
    "training": 3,
    "robots": 4,
    "control": 4,
    "evaluation": 5,
    "commands": 6,
    "view": 6,  # the live viewer: on top of the loop and the episode recording, beside commands
    "cli": 7,
    "__main__": 8,
}
WORLD_LAYER = 5


def _module(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _world_packages() -> set[str]:
    return {p.parent.name for p in (SRC / "worlds").glob("*/__init__.py")}


WORLDS = _world_packages()


class _NoTypeChecking(ast.NodeTransformer):
    def visit_If(self, node: ast.If) -> ast.AST | None:
        if "TYPE_CHECKING" in ast.unparse(node.test):
            return None
        return self.generic_visit(node)


def _graph() -> dict[str, set[str]]:
    modules = {_module(p): p for p in SRC.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        tree = _NoTypeChecking().visit(ast.parse(path.read_text(encoding="utf-8")))
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{name}: relative import"
                base = node.module or ""
                targets = [base, *(f"{base}.{a.name}" for a in node.names)]
            for target in targets:
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph


GRAPH = _graph()


def _part(module: str) -> str:
    """``worlds.<world>`` for a module of a world package, else ``vlmpc.<part>``'s part."""
    parts = module.split(".")
    if len(parts) > 2 and parts[1] == "worlds" and parts[2] in WORLDS:
        return f"worlds.{parts[2]}"
    return parts[1] if len(parts) > 1 else ""


def _layer(module: str) -> int:
    part = _part(module)
    return WORLD_LAYER if part.startswith("worlds.") else LAYERS[part]


def test_every_module_has_a_layer() -> None:
    unplaced = sorted(
        m
        for m in GRAPH
        if m != "vlmpc" and not _part(m).startswith("worlds.") and _part(m) not in LAYERS
    )
    assert unplaced == [], "give these a layer in LAYERS"


def test_there_are_no_import_circles() -> None:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert cycles == []


def test_imports_point_down_the_layers() -> None:
    climbs = [
        f"{m} -> {t}"
        for m, targets in GRAPH.items()
        if m != "vlmpc"
        for t in targets
        if t != "vlmpc" and _part(m) != _part(t) and _layer(m) < _layer(t)
    ]
    assert climbs == []


def test_the_framework_never_imports_a_world() -> None:
    reach = [
        f"{m} -> {t}"
        for m, targets in GRAPH.items()
        if not _part(m).startswith("worlds.")
        for t in targets
        if _part(t).startswith("worlds.")
    ]
    assert reach == []


def test_no_private_name_is_imported_across_modules() -> None:
    crossings = []
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("vlmpc"):
                crossings += [
                    f"{_module(path)}: {node.module}.{a.name}"
                    for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")
                ]
    assert crossings == []


def _code_strings(path: Path) -> list[str]:
    """The string constants of a module, docstrings left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    return [
        n.value
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs
    ]


# Names of installed packages, not of worlds (the versions recorded with every result).
NOT_WORLDS = {SRC / "versions.py"}


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_no_framework_source_names_a_world(world: str) -> None:
    """No string of the framework's code is a world's name: every command asks the registry."""
    framework = [
        p
        for p in SRC.rglob("*.py")
        if not _part(_module(p)).startswith("worlds.")
        and not p.is_relative_to(SRC / "robots" / "ur")  # a robot names its simulated twin
        and p not in NOT_WORLDS
    ]
    naming = [str(p.relative_to(SRC)) for p in framework if world in _code_strings(p)]
    assert naming == []
