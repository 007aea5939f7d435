"""docs/formats.md stays in sync with the loaders; public functions have numpydoc docstrings."""

import importlib
import inspect
import re
import tomllib
from pathlib import Path

import pytest

from auvrac.core.vehicle import parse_vehicle, shipped_vehicles, vehicle_path
from auvrac.runtime.scenario import load_scenario, parse_scenario, shipped_scenarios

ROOT = Path(__file__).parents[1]
DOC = (ROOT / "docs" / "formats.md").read_text()


def examples(kind):
    return [tomllib.loads(block) for block in re.findall(r"```toml\n(# example: " + kind + r"\n.*?)```", DOC, re.S)]


def test_documented_examples_load():
    vehicles, scenarios = examples("vehicle"), examples("scenario")
    assert vehicles and scenarios
    for doc in vehicles:
        parse_vehicle(doc, "docs/formats.md")
    for doc in scenarios:
        parse_scenario(doc, "docs/formats.md")


def _keys(table, prefix=""):
    for key, value in table.items():
        if isinstance(value, dict):
            yield from _keys(value, f"{prefix}{key}.")
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for item in value:
                yield from _keys(item, f"{prefix}{key}.")
        else:
            yield prefix, key


CODED = ("added_mass.", "damping.", "scale.")  # tables keyed by coefficient names (documented as a pattern)


@pytest.mark.parametrize("path", [vehicle_path(n) for n in shipped_vehicles()]
                         + [load_scenario(n).path for n in shipped_scenarios()])
def test_every_key_of_the_shipped_files_is_documented(path):
    for prefix, key in _keys(tomllib.loads(Path(path).read_text())):
        if prefix.endswith(CODED):
            continue
        table = prefix.rstrip(".").split(".")[-1] if prefix else ""
        assert f"`{key}`" in DOC or f" {key}`" in DOC or f" {key}," in DOC, (path, prefix, key)
        if table:
            assert table in DOC, (path, table)


def _modules() -> list[str]:
    """Every module of the four floors: the docstring rules hold over the whole package.

    Found on disk (the packages' folders), so that collecting the tests imports none of them.
    """
    import importlib.util

    out = []
    for package in ("auvrac.core", "auvrac.app", "auvrac.derive", "auvrac.runtime"):
        folder = Path(importlib.util.find_spec(package).submodule_search_locations[0])
        out.append(package)
        for path in sorted(folder.rglob("*.py")):
            if path.name == "__init__.py" and path.parent == folder:
                continue
            parts = path.relative_to(folder).with_suffix("").parts
            out.append(".".join([package, *(p for p in parts if p != "__init__")]))
    return out


PUBLIC_MODULES = _modules()
_SECTIONS = r"\n(Returns|Yields|Raises|Warns|Examples|Notes|Attributes|See Also)\n"


def _documented(doc: str, name: str) -> bool:
    """Whether ``name`` has an entry ("name : type" or "a, name : type") in the Parameters section."""
    parts = doc.split("Parameters\n", 1)
    if len(parts) < 2:
        return False
    body = re.split(_SECTIONS, parts[1])[0]
    for line in body.splitlines():
        if line and not line.startswith(" "):
            if name in [n.strip().lstrip("*") for n in line.split(":")[0].split(",")]:
                return True
    return False


@pytest.mark.parametrize("name", PUBLIC_MODULES)
def test_public_functions_have_numpydoc_docstrings(name):
    # Every public function (in __all__, defined here): a docstring, every argument in its
    # Parameters section, every argument and the return typed.
    module = importlib.import_module(name)
    assert module.__doc__, name
    problems = []
    for attr in getattr(module, "__all__", []):
        obj = getattr(module, attr, None)
        if getattr(obj, "__module__", None) != name or not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        doc = inspect.getdoc(obj)
        if not doc:
            problems.append(f"{attr}: no docstring")
            continue
        if inspect.isclass(obj):
            continue
        sig = inspect.signature(obj)
        params = [p for p in sig.parameters.values() if p.name not in ("self", "cls")
                  and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
        if "Parameters are those of" not in doc:
            problems += [f"{attr}: {p.name} is not in its Parameters section" for p in params
                         if not _documented(doc, p.name)]
        problems += [f"{attr}: {p.name} has no type" for p in params if p.annotation is inspect.Parameter.empty]
        if sig.return_annotation is inspect.Signature.empty:
            problems.append(f"{attr}: no return annotation")
    assert not problems, problems


def test_the_docstring_rules_can_fail():
    def undocumented(a: int, b: int) -> int:
        """A sum.

        Parameters
        ----------
        a : int
        """
        return a + b

    assert _documented(inspect.getdoc(undocumented), "a") and not _documented(inspect.getdoc(undocumented), "b")
    assert len(PUBLIC_MODULES) > 80
