"""The layout says the architecture: which floor imports which, and no module imports itself in a circle.

Floors (bottom to top): ``auvrac.core`` (the contract), the stages
``auvrac.derive`` and ``auvrac.runtime`` side by side, ``auvrac.app`` (the one
floor that calls both). Every import counts, also one inside a function: a
lazy import is still a dependency. Imports under ``if TYPE_CHECKING:`` do not:
they name types for annotations and run never.
"""

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"auvrac.core": ROOT / "auvrac" / "core", "auvrac.app": ROOT / "auvrac" / "app",
            "auvrac.derive": ROOT / "derive", "auvrac.runtime": ROOT / "runtime"}
#: What each floor may import from auvrac (besides itself).
ALLOWED = {
    "auvrac.core": {"auvrac"},                                      # auvrac.__version__
    "auvrac.derive": {"auvrac", "auvrac.core", "auvrac.generated"},
    "auvrac.runtime": {"auvrac", "auvrac.core", "auvrac.generated"},
    "auvrac.app": {"auvrac", "auvrac.core", "auvrac.derive", "auvrac.runtime", "auvrac.generated"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for package, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([package, *parts])] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The auvrac modules ``name`` imports, anywhere in its file, resolved to module names."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                   and getattr(block.test, "id", getattr(block.test, "attr", "")) == "TYPE_CHECKING"
                   for n in ast.walk(block)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        out |= {t for t in targets if t.startswith("auvrac")}
    resolved = set()
    for t in out:
        while t and t not in MODULES and t != "auvrac" and t != "auvrac.generated":
            t = t.rpartition(".")[0]
        if t:
            resolved.add(t)
    return resolved - {name}


@functools.cache
def graph() -> dict[str, set[str]]:
    """Module -> the auvrac modules it imports (parsed when a test first asks, not at collection)."""
    return {name: _imports(name, path) for name, path in MODULES.items()}


def _floor(module: str) -> str:
    for package in sorted(PACKAGES, key=len, reverse=True):
        if module == package or module.startswith(package + "."):
            return package
    return module


@pytest.mark.parametrize("floor", list(PACKAGES))
def test_each_floor_imports_only_the_floors_below(floor):
    bad = sorted(f"{m} imports {t}" for m, targets in graph().items() if _floor(m) == floor
                 for t in targets if _floor(t) != floor and _floor(t) not in ALLOWED[floor])
    assert not bad, bad


def test_the_runtime_imports_no_sympy():
    bad = []
    for name, path in MODULES.items():
        if _floor(name) != "auvrac.runtime":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{name} imports {n}" for n in names if n.split(".")[0] == "sympy"]
    assert not bad, bad


def test_no_import_circle():
    # Tarjan's strongly connected components: a component of more than one module is a circle.
    index, low, stack, on, circles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph().get(v, ()):
            if w not in graph():
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in graph():
        if v not in index:
            visit(v)
    assert not circles, circles


def test_the_graph_is_not_empty():
    # The test above passes vacuously on an empty graph: the parser must see real imports.
    assert len(MODULES) > 60
    assert "auvrac.core.errors" in graph()["auvrac.runtime.scenario"]
    assert "auvrac.derive.verifier" in graph()["auvrac.app.verification"]
