"""sdanc imports neither plant nor telemetry; the validate package has no import circle."""

import ast
from pathlib import Path

import sdanc_ground

PACKAGE = Path(sdanc_ground.__file__).parent


def _imports(path: Path, package: str) -> set[str]:
    """Absolute names of the sdanc_ground modules a file imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    parts = package.split(".")
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = parts[: len(parts) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            if node.level or mod.startswith("sdanc_ground"):
                out.add(mod)
                out.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("sdanc_ground"))
    return out


def _modules(sub: str) -> dict[str, set[str]]:
    pkg = f"sdanc_ground.{sub}"
    return {f"{pkg}.{p.stem}": _imports(p, pkg) for p in sorted((PACKAGE / sub).glob("*.py"))}


def test_sdanc_imports_neither_plant_nor_telemetry_nor_ground():
    allowed = ("sdanc_ground.sdanc", "sdanc_ground.params", "sdanc_ground.settings",
               "sdanc_ground.errors")
    for mod, names in _modules("sdanc").items():
        bad = {n for n in names if not n.startswith(allowed)}
        assert not bad, (mod, bad)
        assert not any(n.startswith(("sdanc_ground.plant", "sdanc_ground.telemetry"))
                       for n in names)


def test_the_import_checker_sees_relative_imports():
    names = _imports(PACKAGE / "sdanc" / "controller.py", "sdanc_ground.sdanc")
    assert "sdanc_ground.params" in names and "sdanc_ground.sdanc.event_chain" in names


def test_validate_modules_import_one_way():
    graph = _modules("validate")
    inside = {m: {n for n in names if n in graph and n != m} for m, names in graph.items()}
    order = []
    while inside:
        leaves = [m for m, deps in inside.items() if not deps - set(order)]
        assert leaves, f"import circle among {sorted(inside)}"
        order.extend(sorted(leaves))
        for m in leaves:
            del inside[m]
    assert order.index("sdanc_ground.validate.rows") < order.index(
        "sdanc_ground.validate.validation")
