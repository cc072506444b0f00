"""The house rules the code is held to: imports form no cycle, geometry takes plain values."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

PACKAGE = Path(__file__).resolve().parents[1] / "netswarm"


def _module_of(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve(name: str) -> str | None:
    """The netswarm module a dotted import name lands in (``netswarm.config.Scenario`` -> netswarm.config)."""
    parts = name.split(".")
    while parts:
        base = PACKAGE.parent.joinpath(*parts)
        # A compiled module (netswarm._kernels) is known by its type stub.
        if base.with_suffix(".py").is_file() or base.with_suffix(".pyi").is_file() or \
                (base / "__init__.py").is_file():
            return ".".join(parts)
        parts.pop()
    return None


def import_graph() -> nx.DiGraph:
    """Module -> module for every import anywhere in a module: at the top, inside functions (a lazy import
    is still a dependency) and under ``if TYPE_CHECKING:`` (so is an annotation)."""
    graph = nx.DiGraph()
    for path in PACKAGE.rglob("*.py"):
        mod = _module_of(path)
        graph.add_node(mod)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [f"{node.module}.{a.name}" for a in node.names]
            for name in names:
                target = _resolve(name) if name.startswith("netswarm") else None
                if target is not None and target != mod:
                    graph.add_edge(mod, target)
    return graph


def test_imports_form_no_cycle() -> None:
    graph = import_graph()
    assert graph.number_of_nodes() > 50  # the walk found the package
    assert list(nx.simple_cycles(graph)) == []


def test_geometry_never_imports_the_scenario_schema() -> None:
    graph = import_graph()
    for mod in [m for m in graph if m.startswith("netswarm.geometry")]:
        reach = nx.descendants(graph, mod)
        assert not {"netswarm.config", "netswarm.config.obstacles", "netswarm.config.faults"} & reach, mod


def test_a_cycle_would_be_found() -> None:
    graph = nx.DiGraph([("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")])
    assert [sorted(c) for c in nx.simple_cycles(graph)] == [["a", "b", "c"]]
