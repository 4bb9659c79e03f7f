"""The house plan, checked: layers import one way, no cycles, no private names across.

Every ``import`` in ``service/`` counts, at module level or inside a function; only
those under ``if TYPE_CHECKING:`` do not (they are never executed).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "service"

#: What each layer may import of ``service`` (besides itself).
MAY_IMPORT = {
    "service.errors": set(),
    "service.engine": {"service.errors"},
    "service.raster": {"service.errors", "service.engine", "service.build"},
    "service.ops": {"service.errors", "service.engine", "service.raster"},
    "service.render": {"service.errors", "service.engine", "service.raster", "service.ops"},
    "service.build": {"service.errors", "service"},
    # ``service`` itself: the version and the process-wide cache folder.
    "service.config": {
        "service",
        "service.errors",
        "service.engine",
        "service.raster",
        "service.ops",
    },
    "service.api": {
        "service",
        "service.errors",
        "service.engine",
        "service.raster",
        "service.ops",
        "service.render",
        "service.config",
    },
    "service.cli": {
        "service",
        "service.errors",
        "service.config",
        "service.api",
        "service.raster",
        "service.build",
    },
}
#: Below the HTTP layer nothing knows the web framework or its schemas.
WEB = ("fastapi", "starlette", "pydantic", "pydantic_settings", "uvicorn", "httpx")
NO_WEB = (
    "service.errors",
    "service.engine",
    "service.raster",
    "service.ops",
    "service.render",
    "service.build",
)


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _executed(tree: ast.AST):
    """Every node that runs: skips the bodies of ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def imports_of(name: str) -> list[tuple[str, str | None, int]]:
    """``(module, imported name or None, line)`` of each import in module ``name``."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = []
    for node in _executed(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, None, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{parent}.{base}" if base else parent
            found += [(base, alias.name, node.lineno) for alias in node.names]
    return found


def service_edges(name: str) -> set[str]:
    """The ``service`` modules ``name`` imports (a ``from pkg import module`` counts as
    importing that module)."""
    edges = set()
    for module, item, _ in imports_of(name):
        if module.split(".")[0] != "service":
            continue
        target = f"{module}.{item}" if item and f"{module}.{item}" in MODULES else module
        if target in MODULES and target != name:
            edges.add(target)
    return edges


def layer_of(name: str) -> str:
    best = ""
    for layer in MAY_IMPORT:
        if (name == layer or name.startswith(layer + ".")) and len(layer) > len(best):
            best = layer
    return best


def test_every_module_belongs_to_a_layer():
    loose = [m for m in MODULES if m != "service" and not layer_of(m)]
    assert not loose, f"modules outside every layer (add them to MAY_IMPORT): {loose}"


def test_no_import_cycles():
    graph = {m: service_edges(m) for m in MODULES}
    index, low, on_stack, stack, cycles = {}, {}, set(), [], []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for module in graph:
        if module not in index:
            visit(module)
    assert not cycles, f"import cycles: {cycles}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_layers_import_one_way(name):
    layer = layer_of(name)
    if not layer:
        return
    allowed = MAY_IMPORT[layer] | {layer}
    wrong = sorted(
        t for t in service_edges(name) if layer_of(t) not in allowed and t not in allowed
    )
    assert not wrong, f"{name} ({layer}) may not import {wrong}"
    if layer in NO_WEB:
        web = sorted({m for m, _, _ in imports_of(name) if m.split(".")[0] in WEB})
        assert not web, f"{name} is below the HTTP layer but imports {web}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_private_name_crosses_a_module(name):
    crossing = [
        f"line {line}: {item} from {module}"
        for module, item, line in imports_of(name)
        if module.startswith("service")
        and item
        and item.startswith("_")
        and not item.startswith("__")
        and module != name
    ]
    tree = ast.parse(MODULES[name].read_text())
    aliases = {
        alias.asname or alias.name.split(".")[-1]
        for node in _executed(tree)
        if isinstance(node, ast.Import | ast.ImportFrom)
        for alias in node.names
        if isinstance(node, ast.Import)
        and alias.name.startswith("service")
        or isinstance(node, ast.ImportFrom)
        and (node.module or "").startswith("service")
        and f"{node.module}.{alias.name}" in MODULES
    }
    for node in _executed(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
        ):
            crossing.append(f"line {node.lineno}: {node.value.id}.{node.attr}")
    assert not crossing, f"{name} uses private names of other modules: {crossing}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_files_stay_small(name):
    lines = MODULES[name].read_text().count("\n")
    assert lines <= 400, f"{name} has {lines} lines; split it by concept"
