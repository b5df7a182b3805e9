"""The package's modules import each other without a circle.

Every module under src/cclearn is parsed with ``ast`` (nothing is imported), and the
imports between cclearn modules become the edges of a directed graph: ``from .x import
y`` is an edge to ``cclearn.x``, or to ``cclearn.x.y`` when that is a module itself.
Implicit imports of parent packages are not edges (every module would then depend on
``cclearn/__init__``). Two graphs are checked: the imports run when a module is first
imported (module level, outside ``if TYPE_CHECKING:``), and every import, including the
deferred ones inside functions, so that a circle cannot hide behind a lazy import either.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "cclearn"


def _module_names() -> dict[str, Path]:
    names = {}
    for path in sorted((SOURCE / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(SOURCE).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _is_type_checking(node: ast.AST) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.Module, *, deferred: bool) -> list[ast.Import | ast.ImportFrom]:
    """Import statements of a module: module level only, or (``deferred``) everywhere."""
    if deferred:
        return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    found, pending = [], list(tree.body)
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        elif isinstance(node, ast.If) and not _is_type_checking(node):
            pending.extend(node.body + node.orelse)
        elif isinstance(node, ast.Try):
            pending.extend(node.body + node.orelse + node.finalbody)
            for handler in node.handlers:
                pending.extend(handler.body)
        elif isinstance(node, (ast.With,)):
            pending.extend(node.body)
    return found


def _targets(node, module: str, is_package: bool, modules) -> set[str]:
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names if alias.name in modules}
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        parent = ".".join(base + ([node.module] if node.module else []))
    else:
        parent = node.module or ""
    out = set()
    for alias in node.names:
        child = f"{parent}.{alias.name}"
        if child in modules:
            out.add(child)
        elif parent in modules:
            out.add(parent)
    return out


def import_graph(*, deferred: bool) -> dict[str, set[str]]:
    """Module → the cclearn modules it imports (see the module docstring)."""
    modules = _module_names()
    graph = {}
    for module, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        edges = set()
        for node in _imports(tree, deferred=deferred):
            edges |= _targets(node, module, is_package, modules)
        graph[module] = edges - {module}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in sorted(graph.get(node, ())):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)


def test_graph_sees_the_package():
    graph = import_graph(deferred=False)
    assert "cclearn._projection" in graph
    assert {"cclearn._null_space", "cclearn._base"} <= graph["cclearn._projection"]
    assert "cclearn.systems" in graph["cclearn.experiments.toy"]


def test_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("deferred", [False, True], ids=["module_level", "with_deferred"])
def test_no_import_cycle(deferred):
    found = cycles(import_graph(deferred=deferred))
    assert found == [], f"import cycles between cclearn modules: {found}"


def test_persistence_imports_no_estimator():
    graph = import_graph(deferred=True)
    allowed = {"cclearn._atomic"}
    assert graph["cclearn._persistence"] <= allowed
