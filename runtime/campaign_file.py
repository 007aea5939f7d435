"""Campaign files (TOML): a base scenario and the factors to vary, each with its design.

::

    name = "case2-montecarlo"
    description = "..."
    base = "case2"              # shipped scenario or path (relative to this file)
    runs = 200                  # samples of the random factors
    seed = 1                    # the samples' seed

    [[factors]]
    key = "uncertainty.scale.X_udot"     # any numeric key of the scenario ...
    design = "uniform"                   # grid | list | uniform | normal | loguniform | lhs | sobol
    low = 0.7
    high = 1.3

    [[factors]]
    key = "vehicle.rigid_body.mass"      # ... or of its vehicle file, with the prefix "vehicle."
    design = "list"
    values = [5400.0, 5500.0]

Designs: ``grid`` (``low``, ``high``, ``points``, optional ``log = true``) and
``list`` (``values``) factors form a Cartesian product; the random factors
(``uniform`` and ``loguniform`` in [low, high], ``normal`` with ``mean``,
``std``; ``lhs`` and ``sobol`` in [low, high] from :mod:`scipy.stats.qmc`,
jointly over every factor with that design) are drawn ``runs`` times, and
every draw is combined with every grid point. Run i of a campaign is the
same on every machine: the values come from the file and i alone.
Element ``k`` of a list-valued key is ``key[k]`` (``disturbance.sinusoid.amplitude[2]``);
an absent per-axis key is created as six zeros, its default.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from auvrac.core.errors import ScenarioError
from auvrac.core.names import resolve_file
from auvrac.core.strict_toml import TableReader, load_toml
from auvrac.core.vehicle import parse_vehicle, vehicle_document, vehicle_path

from .scenario import Scenario, load_scenario, parse_scenario

__all__ = ["Factor", "Campaign", "load_campaign", "parse_campaign", "apply_overrides", "check_unchanged", "DESIGNS",
           "shipped_campaigns", "campaign_path"]

#: Keys whose values are integers (rounded); every other key takes the value as drawn.
INTEGER_KEYS = ("max_num_steps", "chunks")
DESIGNS = ("grid", "list", "uniform", "normal", "loguniform", "lhs", "sobol")
_KEY = re.compile(r"^(vehicle\.)?[A-Za-z_][\w|]*(\.[A-Za-z_][\w|]*)*(\[\d+\])?$")


@dataclass(frozen=True)
class Factor:
    """One varied key: its name and its values over the runs (after the design is expanded)."""

    key: str
    design: str
    spec: dict


@dataclass
class Campaign:
    """A validated campaign.

    Attributes
    ----------
    name, description, path : str
    base : Scenario
    factors : tuple of Factor
    runs : int
        Samples of the random factors.
    seed : int
    values : dict of str to ndarray
        Every factor's value in every run (the design expanded), by key.
    document : dict
    """

    name: str
    description: str
    path: str
    base: Scenario
    factors: tuple[Factor, ...]
    runs: int
    seed: int
    values: dict[str, np.ndarray] = field(default_factory=dict)
    document: dict = field(default_factory=dict, repr=False)

    @property
    def size(self) -> int:
        """Number of runs."""
        return len(next(iter(self.values.values()))) if self.values else 1

    def overrides(self, index: int) -> dict[str, float]:
        """The factor values of run ``index``."""
        return {k: float(v[index]) for k, v in self.values.items()}


def _campaign_dir() -> Path:
    return Path(__file__).parent / "campaigns"


def shipped_campaigns() -> list[str]:
    """Names of the shipped campaigns."""
    return sorted(p.stem for p in _campaign_dir().glob("*.toml"))


def campaign_path(name_or_path: str | os.PathLike) -> Path:
    """The file of a shipped campaign name, or the path given.

    Parameters
    ----------
    name_or_path : str | os.PathLike
    """
    return resolve_file(name_or_path, _campaign_dir(), shipped_campaigns(), "campaign", ScenarioError)


def load_campaign(name_or_path: str | os.PathLike) -> Campaign:
    """Load and validate a campaign: a shipped name or a ``.toml`` path.

    Every factor's smallest and largest value is applied to the base scenario and
    validated there (and in the vehicle file for ``vehicle.`` keys) before any run.

    Raises
    ------
    ScenarioError
        Naming the campaign file, the key and the fix.

    Parameters
    ----------
    name_or_path : str | os.PathLike
    """
    path = campaign_path(name_or_path)
    return parse_campaign(load_toml(path, ScenarioError), str(path))


def _bounds(f: TableReader) -> tuple[float, float]:
    """``low`` < ``high`` of a random factor."""
    low, high = f.number("low", "lowest value"), f.number("high", "highest value")
    if not high > low:
        raise f.fail("high", f"must exceed low ({low:g})", "give low < high")
    return low, high


def _design_values(f: TableReader, design: str, n_random: int, rng_seed: int) -> np.ndarray:
    """Values of a grid or list factor, or independent random draws (not lhs/sobol: drawn jointly)."""
    if design == "list":
        f.read_elsewhere("values")
        values = f.table.get("values")
        if not isinstance(values, list) or not values or not all(isinstance(v, int | float) for v in values):
            raise f.fail("values", "must be a non-empty list of numbers", "give e.g. values = [0.5, 1.0]")
        return np.array(values, float)
    if design == "grid":
        low, high = f.number("low", "lowest value"), f.number("high", "highest value")
        points = f.number("points", "number of grid points", positive=True)
        if points != int(points) or points > MAX_RUNS:
            raise f.fail("points", f"must be a whole number from 1 to {MAX_RUNS:,}, got {points:g}",
                         f"a campaign has at most {MAX_RUNS:,} runs")
        points = int(points)
        log = bool(f.boolean("log", "log-spaced", required=False))
        if log and (low <= 0 or high <= 0):
            raise f.fail("low", "a log-spaced grid needs positive low and high", "give positive bounds")
        return np.geomspace(low, high, points) if log else np.linspace(low, high, points)
    rng = np.random.default_rng(rng_seed)
    if design == "normal":
        mean, std = f.number("mean", "mean"), f.number("std", "standard deviation", positive=True)
        return rng.normal(mean, std, n_random)
    low, high = _bounds(f)
    if design == "uniform":
        return rng.uniform(low, high, n_random)
    if low <= 0:                                    # loguniform
        raise f.fail("low", "must be > 0 for a log-uniform design", "give positive bounds")
    return np.exp(rng.uniform(np.log(low), np.log(high), n_random))


#: Most runs a campaign may ask for (grid points times random draws); more is refused before any work.
MAX_RUNS = 100_000
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


def _read_factors(raw: list, path: str, runs: int, seed: int) -> tuple[list, dict, dict, dict]:
    """(factors, grid values, random values, joint designs) of the ``[[factors]]`` tables."""
    factors, grid_values, random_values, joint = [], {}, {}, {}
    for k, table in enumerate(raw):
        f = TableReader(table, path, f"factors[{k}]", ScenarioError)
        key = f.string("key", "the scenario (or vehicle.) key to vary")
        if not _KEY.match(key):
            raise f.fail("key", f"{key!r} is not a dotted key", "write e.g. controller.rho or "
                         "disturbance.sinusoid.amplitude[2]")
        if key in grid_values or key in random_values or key in joint:
            raise f.fail("key", f"{key!r} is varied twice", "give each key once")
        design = f.string("design", "one of " + ", ".join(DESIGNS))
        if design not in DESIGNS:
            raise f.fail("design", f"unknown design {design!r}", "use one of " + ", ".join(DESIGNS))
        if design in ("lhs", "sobol"):
            joint[key] = (design, *_bounds(f))
        elif design in ("grid", "list"):
            grid_values[key] = _design_values(f, design, runs, seed * 1000 + k)
        else:
            random_values[key] = _design_values(f, design, runs, seed * 1000 + k)
        f.finish()
        factors.append(Factor(key, design, dict(table)))
    return factors, grid_values, random_values, joint


def _joint_designs(joint: dict, runs: int, seed: int, random_values: dict) -> None:
    """Latin hypercube and Sobol factors, drawn together per design, into ``random_values``."""
    for design in ("lhs", "sobol"):
        keys = [key for key, (d, _, _) in joint.items() if d == design]
        if keys:
            from scipy.stats import qmc

            engine = (qmc.LatinHypercube(d=len(keys), seed=seed) if design == "lhs"
                      else qmc.Sobol(d=len(keys), scramble=True, seed=seed))
            unit = engine.random(runs)
            for j, key in enumerate(keys):
                _, low, high = joint[key]
                random_values[key] = low + (high - low) * unit[:, j]


def _run_table(grid_values: dict, random_values: dict, runs: int, path: str) -> dict[str, np.ndarray]:
    """Every run's factor values: the grid's product, each point with every random draw."""
    grid_keys = list(grid_values)
    size = int(np.prod([len(v) for v in grid_values.values()], dtype=float)) * (runs if random_values else 1)
    if size > MAX_RUNS:
        raise ScenarioError(path, "factors", f"asks for {size:,} runs, more than the {MAX_RUNS:,} a campaign may "
                            "have", "split it into several campaigns, or use fewer grid points or runs")
    grid = list(itertools.product(*(grid_values[k] for k in grid_keys))) or [()]
    n_rand = runs if random_values else 1
    values = {k: np.empty(len(grid) * n_rand) for k in [*grid_keys, *random_values]}
    for i, (g, r) in enumerate(itertools.product(range(len(grid)), range(n_rand))):
        for j, key in enumerate(grid_keys):
            values[key][i] = grid[g][j]
        for key, draws in random_values.items():
            values[key][i] = draws[r]
    return values


def _check_extremes(base, factors: list, values: dict, path: str) -> None:
    """The declared bounds and the extremes drawn must be valid values in the base scenario."""
    bounds = {f.key: [f.spec[b] for b in ("low", "high") if isinstance(f.spec.get(b), int | float)]
              for f in factors}
    for key, v in values.items():
        for extreme in sorted({float(v.min()), float(v.max()), *map(float, bounds.get(key, []))}):
            try:
                apply_overrides(base, {key: float(extreme)})
            except ScenarioError as exc:
                raise ScenarioError(path, f"factors ({key})", f"value {extreme:g} is not valid in the base "
                                    f"scenario: {exc.problem}", exc.fix) from None


def parse_campaign(doc: dict, path: str = "<string>") -> Campaign:
    """Validate a parsed campaign document (see :func:`load_campaign`).

    Every name, count and value is checked before any run: the campaign's name is a file name
    (its folder and result file), at most :data:`MAX_RUNS` runs.

    Parameters
    ----------
    doc : dict
        Parsed TOML.
    path : str
        File name for messages (and the folder relative paths start from).
    """
    top = TableReader(doc, path, "", ScenarioError)
    name = top.string("name", "campaign name (also the stem of its result file)")
    if not _NAME.match(name):
        raise top.fail("name", f"{name[:60]!r}{'...' if len(name) > 60 else ''} cannot name the campaign's folder "
                       "and file", "use at most 100 letters, digits, '.', '-' or '_', starting with a letter or digit")
    description = top.string("description", "what the campaign asks")
    base_name = top.string("base", "base scenario: shipped name or path")
    if base_name.endswith(".toml") and not Path(base_name).is_absolute() and path != "<string>":
        base_name = str(Path(path).parent / base_name)
    base = load_scenario(base_name)
    runs_raw = top.number("runs", "samples of the random factors", required=False, positive=True) or 1
    if runs_raw != int(runs_raw) or runs_raw > MAX_RUNS:
        raise top.fail("runs", f"must be a whole number from 1 to {MAX_RUNS:,}, got {runs_raw:g}",
                       f"give at most {MAX_RUNS:,} runs")
    runs = int(runs_raw)
    seed = int(top.number("seed", "seed of the samples", required=False) or 0)
    raw = doc.get("factors")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(path, "factors", "is missing or empty: a campaign varies at least one key",
                            "add [[factors]] tables with key and design")
    factors, grid_values, random_values, joint = _read_factors(raw, path, runs, seed)
    top.read_elsewhere("factors")                   # read above, table by table
    top.finish()
    _joint_designs(joint, runs, seed, random_values)
    values = _run_table(grid_values, random_values, runs, path)
    campaign = Campaign(name, description, path, base, tuple(factors), runs, seed, values, doc)
    _check_extremes(base, factors, values, path)
    return campaign


def _split(key: str) -> tuple[list[str], int | None]:
    m = re.match(r"^(.*?)(?:\[(\d+)\])?$", key)
    return m.group(1).split("."), (int(m.group(2)) if m.group(2) is not None else None)


def _set(doc: dict, key: str, value: float, where: str) -> None:
    parts, index = _split(key)
    table = doc
    for part in parts[:-1]:
        if not isinstance(table.get(part), dict):
            raise ScenarioError(where, key, f"has no table {part!r} to hold it", "vary a key the base file has "
                                "(or whose table it has)")
        table = table[part]
    leaf = parts[-1]
    old = table.get(leaf)
    if index is not None:
        if old is None and index < 6:               # an absent per-axis key: six zeros (its default)
            old = [0.0] * 6
        if not isinstance(old, list) or index >= len(old):
            raise ScenarioError(where, key, f"{leaf!r} is not a list with an element {index}",
                                "check the key and the index")
        table[leaf] = list(old)
        table[leaf][index] = value
        return
    if isinstance(old, list | dict | str | bool):
        raise ScenarioError(where, key, f"is not a number in the base file ({type(old).__name__})",
                            "vary a numeric key, or one element as key[k]")
    table[leaf] = int(round(value)) if leaf in INTEGER_KEYS or leaf.endswith("seed") else value


def _same(a, b) -> bool:
    """Value equality through dataclasses, arrays, sequences and dicts."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a) if f.name != "document")
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    if isinstance(a, tuple | list):
        return isinstance(b, tuple | list) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


def check_unchanged(base: Scenario) -> None:
    """Refuse a scenario changed in code after it was read: overrides rebuild it from its document.

    Parameters
    ----------
    base : Scenario

    Raises
    ------
    ScenarioError
        Naming the first field that differs from the scenario its document gives.
    """
    again = parse_scenario(copy.deepcopy(base.document), base.path)
    for f in dataclasses.fields(base):
        if f.name != "document" and not _same(getattr(base, f.name), getattr(again, f.name)):
            raise ScenarioError(base.path, f.name, "was changed after the scenario was read, and overrides "
                                "rebuild a scenario from its file's document: the change would be lost",
                                "write the change into the scenario file, or give it as an override")


def apply_overrides(base: Scenario, overrides: dict[str, float], workdir: str | os.PathLike | None = None,
                    check: bool = True) -> Scenario:
    """The base scenario with some numeric keys replaced, validated.

    Parameters
    ----------
    base : Scenario
    overrides : dict
        Key (``controller.rho``, ``vehicle.rigid_body.mass``, ``...amplitude[2]``) to value.
    workdir : path, optional
        Where a varied vehicle file is written (needed for ``vehicle.`` keys that are run;
        without it the vehicle is only validated).
    check : bool
        Refuse a ``base`` changed in code (:func:`check_unchanged`); False where the caller
        has checked it once already (a campaign's runs share one base).

    Raises
    ------
    ScenarioError, VehicleFileError
        For a key that does not exist or a value out of its domain.
    """
    if check:
        check_unchanged(base)
    doc = copy.deepcopy(base.document)
    vehicle_keys = {k.removeprefix("vehicle."): v for k, v in overrides.items() if k.startswith("vehicle.")}
    for key, value in overrides.items():
        if not key.startswith("vehicle."):
            _set(doc, key, value, base.path)
    if vehicle_keys:
        source = vehicle_path(base.vehicle)
        vdoc = vehicle_document(source)                 # an `extends` merged: the file written is whole
        for key, value in vehicle_keys.items():
            _set(vdoc, key, value, str(source))
        parse_vehicle(copy.deepcopy(vdoc), str(source))            # validates
        if workdir is not None:
            import tomli_w

            target = Path(workdir) / f"{Path(source).stem}.toml"
            target.write_text(tomli_w.dumps(vdoc), encoding="utf-8")
            doc.setdefault("plant", {})["vehicle"] = str(target)
    return parse_scenario(doc, base.path)
