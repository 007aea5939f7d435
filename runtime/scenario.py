"""Scenario files (TOML): plant, controller and gains, uncertainty, disturbance, reference, run.

Angles are given in degrees in keys ending in ``_deg``; everything else is
SI. Unknown keys and out-of-range values are errors naming the key
(:class:`~auvrac.core.errors.ScenarioError`). The format reference is
``docs/formats.md``; the laws and their gains come from :mod:`auvrac.core.laws`.
"""

from __future__ import annotations

import importlib.resources
import re
from pathlib import Path

import numpy as np

from auvrac.core.errors import ScenarioError
from auvrac.core.names import resolve_file
from auvrac.core.strict_toml import TableReader, load_toml

from .scenario_readers import (
    read_controller,
    read_disturbance,
    read_initial,
    read_reference,
    read_run,
    read_uncertainty,
)
from .scenario_sea import read_guidance, read_sea
from .scenario_types import (
    ALLOCATIONS,
    AXES,
    MAX_OUTPUT_POINTS,
    MIN_RTOL,
    ControllerSettings,
    Disturbance,
    Reference,
    RunSettings,
    Scenario,
    Sine,
    Uncertainty,
    check_run,
)
from .sensors import read_sensors

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")

__all__ = ["ScenarioError", "Scenario", "ControllerSettings", "Uncertainty", "Disturbance", "Reference",
           "Sine", "RunSettings", "load_scenario", "parse_scenario", "scenario_path", "shipped_scenarios", "AXES",
           "MAX_OUTPUT_POINTS", "MIN_RTOL"]

def _scenario_dir() -> Path:
    return Path(str(importlib.resources.files("auvrac.runtime").joinpath("scenarios")))


def shipped_scenarios() -> list[str]:
    """Names of the shipped scenario files."""
    return sorted(p.stem for p in _scenario_dir().glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a scenario: a shipped name (``"case2"``) or a path.

    Raises
    ------
    ScenarioError
        For an unknown name or a missing file.

    Parameters
    ----------
    name_or_path : str | Path
    """
    return resolve_file(name_or_path, _scenario_dir(), shipped_scenarios(), "scenario", ScenarioError)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario: a shipped name or a path.

    Parameters
    ----------
    name_or_path : str or Path
        ``"case2"`` (shipped) or a path to a ``.toml`` file.

    Raises
    ------
    ScenarioError
    """
    path = scenario_path(name_or_path)
    return parse_scenario(load_toml(path, ScenarioError), str(path))


def parse_scenario(doc: dict, path: str = "<string>") -> Scenario:
    """Validate a parsed scenario document (see :func:`load_scenario`).

    Parameters
    ----------
    doc : dict
        parsed TOML
    path : str
        file name for messages
    """
    top = TableReader(doc, path, "", ScenarioError)
    name = top.string("name", "scenario name (also the stem of its result files)")
    if not _NAME.match(name):
        raise top.fail("name", f"{name[:60]!r}{'...' if len(name) > 60 else ''} is not usable as a file name",
                       "use at most 100 letters, digits, '.', '-' or '_', starting with a letter or digit")
    description = top.string("description", "what the scenario shows and why its numbers")
    top.string("rationale", "why the chosen numbers", required=False)
    plant = top.table_of("plant", "plant vehicle")
    vehicle = plant.string("vehicle", "shipped vehicle name or path to a vehicle file")
    actuated = bool(plant.boolean("actuators", "the vehicle's [actuators] between the law and the plant",
                                  required=False))
    allocation = plant.string("allocation", "where the thrust allocation runs", required=False,
                              choices=ALLOCATIONS) or "in-loop"
    if allocation != "in-loop" and not actuated:
        raise plant.fail("allocation", "is set but the plant has no actuators", "add `actuators = true` or remove it")
    plant.finish()
    if vehicle.endswith(".toml") and not Path(vehicle).is_absolute() and path != "<string>":
        vehicle = str(Path(path).parent / vehicle)
    settings = read_controller(top.table_of("controller", "control law and gains"))
    uncertainty = read_uncertainty(top.table_of("uncertainty", "plant vs nominal model", required=False))
    disturbance = read_disturbance(top.table_of("disturbance", "earth-frame disturbance", required=False))
    reference = read_reference(top.table_of("reference", "reference filter and set-points"), path)
    eta0, nu0 = read_initial(top.table_of("initial", "initial state", required=False))
    run = read_run(top.table_of("simulation", "integration settings"))
    sensors = read_sensors(top.table_of("sensors", "measurement noise and delay of a sampled law", required=False))
    sea = read_sea(top.table_of("sea", "irregular waves from a spectrum", required=False))
    guidance = read_guidance(top.table_of("guidance", "line-of-sight guidance along waypoints", required=False))
    top.finish()
    if abs(eta0[4]) >= run.pitch_limit:
        raise ScenarioError(path, "initial.attitude_deg", f"initial pitch {np.rad2deg(eta0[4]):.1f} deg is at or "
                            f"beyond the pitch limit {np.rad2deg(run.pitch_limit):.1f} deg (the Euler-angle "
                            "kinematics T_zyx is singular at +-90 deg)", "start with |pitch| below the limit")
    check_run(run, path, disturbance, reference)
    return Scenario(name, description, path, vehicle, settings, uncertainty, disturbance, reference,
                    eta0, nu0, run, doc, actuated, allocation, sensors, sea, guidance)
