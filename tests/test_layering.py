"""The package boundaries of DESIGN.md, checked on the import graph of the source.

Every ``import`` and ``from ... import`` in every module (those inside functions too) is an edge.
The rules: ``sdanc`` imports neither ``plant`` nor ``telemetry``; ``ground`` and ``telemetry``
never import ``plant``; ``telemetry`` never imports ``sdanc``; no module is in an import circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "sdanc_ground"
PACKAGE = "sdanc_ground"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, name: str, modules: set[str]) -> set[str]:
    """The project modules ``path`` (module ``name``) imports.

    ``from pkg import x`` is an edge to the module ``pkg.x`` where there is one, else to
    ``pkg``. Edges to the importer's own parent packages are left out: Python runs those
    ``__init__`` files first anyway, and a package that re-exports its modules is no circle.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith(PACKAGE))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith(PACKAGE):
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.add(sub if sub in modules else target)
    parents = {".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 1)}
    return out - parents


def import_graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        graph[name] = {m for m in _imports(path, name, set(modules))
                       if m in modules and m != name}
    return graph


GRAPH = import_graph()


def _area(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


@pytest.mark.parametrize("area, forbidden", [
    ("sdanc", {"plant", "telemetry", "ground", "simulate", "cli", "campaign"}),
    ("ground", {"plant", "simulate", "campaign"}),
    ("telemetry", {"plant", "sdanc", "ground", "simulate", "campaign"}),
    ("plant", {"sdanc", "telemetry", "ground", "campaign"}),
])
def test_package_boundaries(area, forbidden):
    bad = sorted((m, d) for m, deps in GRAPH.items() if _area(m) == area
                 for d in deps if _area(d) in forbidden)
    assert not bad, f"{area} must not import {sorted(forbidden)}: {bad}"


def test_the_graph_sees_the_known_edges():
    # a sanity check of the parser itself: these edges exist, so a broken parser fails here
    assert "sdanc_ground.sdanc.controller" in GRAPH["sdanc_ground.ground.rerun"]
    assert "sdanc_ground.params" in GRAPH["sdanc_ground.scenario"]


def test_no_import_circles():
    """Tarjan's strongly connected components: every one must be a single module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(GRAPH[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"
