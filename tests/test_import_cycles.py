"""No import cycle among odofuse's modules: module-level imports and those under ``if
TYPE_CHECKING:`` (a cycle there is one for the type checker and for any reader), and none
that an import inside a function body closes.
"""

from __future__ import annotations

import ast
from pathlib import Path

from odofuse.pipeline.codehash import _imports_of, _load

PKG = Path(__file__).resolve().parents[1] / "odofuse"

def _modules() -> list[str]:
    """Every module of the package (a package by its ``__init__``'s name)."""
    names = []
    for p in PKG.rglob("*.py"):
        parts = ("odofuse", *p.relative_to(PKG).with_suffix("").parts)
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return sorted(names)


def _type_checking(node: ast.stmt) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _graph(local: bool) -> dict[str, set[str]]:
    """``{module: project modules it imports}``; ``local``: imports at any depth too."""
    graph = {}
    for name in _modules():
        mod = _load(name)
        assert mod is not None, name
        nodes: list[ast.AST] = [n for n in mod.tree.body if local or _type_checking(n)
                                or isinstance(n, (ast.Import, ast.ImportFrom))]
        graph[name] = {t for t in _imports_of(name, nodes).values()
                       if t != name and _load(t) is not None}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The cycles a depth-first search closes (at least one when the graph has any)."""
    found: list[list[str]] = []
    state: dict[str, int] = {}  # 1: on the search path, 2: done
    path: list[str] = []

    def visit(u: str) -> None:
        state[u] = 1
        path.append(u)
        for v in sorted(graph.get(u, ())):
            if state.get(v) == 1:
                found.append([*path[path.index(v):], v])
            elif v not in state:
                visit(v)
        path.pop()
        state[u] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name)
    return found


def test_the_search_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert _cycles({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []


def test_the_graph_sees_type_checking_imports() -> None:
    tree = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import x\n")
    assert [_type_checking(n) for n in tree.body] == [False, True]


def test_no_import_cycle() -> None:
    graph = _graph(local=False)
    assert "odofuse.fusion.joint" in graph["odofuse.fusion"]  # the graph resolves submodules
    assert [" -> ".join(c) for c in _cycles(graph)] == []


def test_no_import_cycle_through_imports_inside_functions() -> None:
    graph = _graph(local=True)
    assert "odofuse.core.strapdown" in graph["odofuse.core.mounting"]
    assert [" -> ".join(c) for c in _cycles(graph)] == []
