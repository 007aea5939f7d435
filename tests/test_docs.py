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


PUBLIC_MODULES = [
    "auvrac.core.vehicle", "auvrac.core.sname", "auvrac.core.bundle_names", "auvrac.app.pipeline", "auvrac.app.study",
    "auvrac.derive.kinematics", "auvrac.derive.rigid_body", "auvrac.derive.restoring",
    "auvrac.derive.hydrodynamics", "auvrac.derive.parameters", "auvrac.derive.model", "auvrac.derive.regressor",
    "auvrac.derive.checks", "auvrac.derive.to_casadi", "auvrac.derive.functions", "auvrac.derive.model_functions",
    "auvrac.derive.generate", "auvrac.derive.controllers", "auvrac.derive.closed_loop", "auvrac.derive.lemmas",
    "auvrac.derive.verifier", "auvrac.runtime.build", "auvrac.runtime.cache", "auvrac.runtime.loader",
    "auvrac.runtime.scenario", "auvrac.runtime.inputs", "auvrac.runtime.closed_loop", "auvrac.runtime.simulate",
    "auvrac.runtime.result", "auvrac.runtime.plots", "auvrac.runtime.lyapunov",
    "auvrac.derive.actuators", "auvrac.derive.exported_law", "auvrac.runtime.allocation", "auvrac.runtime.integration",
    "auvrac.runtime.controller", "auvrac.runtime.campaign", "auvrac.runtime.campaign_file",
    "auvrac.runtime.campaign_metrics", "auvrac.runtime.campaign_summary", "auvrac.app.campaign", "auvrac.app.export",
    "auvrac.app.export.package",
]


@pytest.mark.parametrize("name", PUBLIC_MODULES)
def test_public_functions_have_numpydoc_docstrings(name):
    module = importlib.import_module(name)
    assert module.__doc__, name
    for attr in getattr(module, "__all__", []):
        obj = getattr(module, attr)
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        doc = inspect.getdoc(obj)
        assert doc, f"{name}.{attr} has no docstring"
        if inspect.isfunction(obj):
            params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
            if len(params) > 1 and "Parameters\n" not in doc and "Parameters are those of" not in doc:
                pytest.fail(f"{name}.{attr}: no numpydoc Parameters section for {params}")
