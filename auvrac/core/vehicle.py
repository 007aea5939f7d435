"""Vehicle parameter files (TOML): loading and validation.

A vehicle file holds the rigid body, the added-mass and velocity derivatives
(SNAME names, see :mod:`auvrac.core.sname`), an optional cross-flow drag
block, the controller's nominal model and adapted set, and optionally the
thruster layout. The format reference is ``docs/formats.md``.

Values are converted to SI once, here; everything downstream sees
dimensional values only. Nothing missing is filled with a default.
"""

from __future__ import annotations

import copy
import importlib.resources
import re
from pathlib import Path

import numpy as np

from auvrac.core.file_identity import KeptWhileUnchanged
from auvrac.core.strict_toml import TableReader, load_toml

from .actuator_blocks import read_actuators, read_thrusters
from .errors import VehicleFileError
from .names import resolve_file
from .sname import AddedMassName, DampingName, parse_added_mass, parse_damping
from .vehicle_types import (
    Actuators,
    ControllerModel,
    CrossFlow,
    Thrusters,
    Vehicle,
    check_magnitude,
    with_ideal_actuators,
)

__all__ = [
    "with_ideal_actuators",
    "Actuators",
    "CrossFlow",
    "ControllerModel",
    "Thrusters",
    "Vehicle",
    "load_vehicle",
    "shipped_vehicles",
    "vehicle_path",
]

#: Relative |W - B| / W above which the file must say ``allow_unbalanced = true``.
BALANCE_TOLERANCE = 0.01
#: Relative |m g - W| / W above which the file is rejected.
WEIGHT_TOLERANCE = 0.01
#: Files an ``extends`` chain may hold below the first.
MAX_EXTENDS = 16
#: What a vehicle name may be: it names C functions ({name}_model_...) that CasADi accepts
#: only as identifiers starting with a letter, without double underscores.
NAME_PATTERN = re.compile(r"[A-Za-z](?:[A-Za-z0-9]|[-_](?=[A-Za-z0-9]))*")


def shipped_vehicles() -> list[str]:
    """Names of the vehicle files shipped with auvrac."""
    folder = importlib.resources.files("auvrac").joinpath("vehicles")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def vehicle_path(name_or_path: str | Path) -> Path:
    """Resolve a shipped vehicle name or a file path.

    Parameters
    ----------
    name_or_path : str or Path
        ``"nps-auv2"`` (shipped) or a path to a ``.toml`` file; a shipped name wins over a
        file or folder of that name in the current folder (:mod:`auvrac.core.names`).

    Returns
    -------
    Path

    Raises
    ------
    VehicleFileError
        If it is neither a shipped name nor an existing file.
    """
    folder = Path(str(importlib.resources.files("auvrac").joinpath("vehicles")))
    return resolve_file(name_or_path, folder, shipped_vehicles(), "vehicle", VehicleFileError)


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Read and validate a vehicle file.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped vehicle name (``auvrac.derive.shipped_vehicles()``) or a path.

    Returns
    -------
    Vehicle
        Validated, dimensional.

    Raises
    ------
    VehicleFileError
        Naming the file, the key and the fix, for: unknown or misspelt keys
        and coefficient names, missing fields, wrong types, a non-positive
        definite inertia or total mass matrix, a wrong-signed added-mass
        derivative, W and B far apart without ``allow_unbalanced = true``.

    Notes
    -----
    A file read before in this process, and unchanged since (it and every file it
    extends keep their identities, :mod:`auvrac.core.file_identity`), is not parsed
    again; each call still returns its own copy.
    """
    path = vehicle_path(name_or_path)
    vehicle = _VEHICLES.get(str(path))
    if vehicle is None:
        read: list[Path] = []
        vehicle = parse_vehicle(_document(path, read), str(path))
        _VEHICLES.put(str(path), read, vehicle)
    return copy.deepcopy(vehicle)


#: Vehicles read before, by path, kept while the file and the files it extends are unchanged: a
#: campaign builds every run's closed loop, and parsing costs 1.7-1.9 ms against 0.1 ms for the
#: copy each caller gets (so that no caller's change reaches another).
_VEHICLES = KeptWhileUnchanged(64)


def vehicle_document(name_or_path: str | Path) -> dict:
    """A vehicle file's TOML document, with any ``extends`` resolved (merged into one document).

    Parameters
    ----------
    name_or_path : str or Path
        A shipped vehicle name or a path.
    """
    return _document(vehicle_path(name_or_path), [])


def _document(path: Path, read: list[Path]) -> dict:
    """The document at ``path`` with ``extends`` resolved; every file read is appended to ``read``."""
    return _extended(_read(path, read), path, (), read)


def _read(path: Path, read: list[Path]) -> dict:
    read.append(path)
    return load_toml(path, VehicleFileError)


def _extended(document: dict, path: Path, seen: tuple[Path, ...], read: list[Path]) -> dict:
    """A document with ``extends = "BASE"``: BASE's document with this one's tables merged into it.

    Tables merge key by key, recursively; any other value replaces BASE's. The file must name
    itself (``name``, ``description``) differently from BASE: generated code is named by it.
    """
    if "extends" not in document:
        return document
    base_ref = document["extends"]
    if not isinstance(base_ref, str):
        raise VehicleFileError(str(path), "extends", f"must be a string, not {type(base_ref).__name__}",
                               "give a shipped vehicle name or a path to a vehicle file")
    if base_ref.endswith(".toml") and not Path(base_ref).is_absolute():
        base_ref = str(path.parent / base_ref)
    if len(seen) >= MAX_EXTENDS:
        raise VehicleFileError(str(path), "extends", f"is the {len(seen) + 1}th file of an extends chain",
                               f"extend at most {MAX_EXTENDS} files deep: let a file nearer the root hold the data")
    base_path = vehicle_path(base_ref)
    if base_path.resolve() in (p.resolve() for p in (*seen, path)):
        raise VehicleFileError(str(path), "extends", f"{base_ref!r} extends this file again (a cycle)",
                               "let one file hold the data and the others extend it")
    base = _extended(_read(base_path, read), base_path, (*seen, path), read)
    for key in ("name", "description"):
        if key not in document or document[key] == base.get(key):
            raise VehicleFileError(str(path), key, f"is {'missing' if key not in document else 'the same as'} "
                                   f"in {base_path.name}, which this file extends",
                                   f"give the variant its own {key} (generated code is named by the name)")

    def merge(into: dict, over: dict) -> dict:
        out = dict(into)
        for k, v in over.items():
            out[k] = merge(into[k], v) if isinstance(v, dict) and isinstance(into.get(k), dict) else v
        return out

    return merge(base, {k: v for k, v in document.items() if k != "extends"})


def parse_vehicle(document: dict, path: str = "<string>") -> Vehicle:
    """Validate a parsed vehicle document (see :func:`load_vehicle`)."""
    top = TableReader(document, path, "", VehicleFileError)
    name = top.string("name", "vehicle name")
    if not NAME_PATTERN.fullmatch(name):
        raise top.fail("name", f"{name!r} cannot name generated code (its C functions are "
                       "<name>_model_..., and CasADi takes only identifiers)",
                       "use ASCII letters and digits with single - or _ between them, starting with a "
                       "letter, e.g. 'my-rov2'")
    description = top.string("description", "one-line description")
    source = top.string("source", "citation of the data's source")
    unchecked_table = top.table_of("unchecked", "values not checked against the source", required=False)
    unchecked: tuple[str, ...] = ()
    if unchecked_table is not None:
        unchecked = unchecked_table.strings("keys", "coefficient names or dotted keys")
        unchecked_table.string("note", "why they could not be checked", required=False)
        unchecked_table.finish()

    env = top.table_of("environment", "water density and gravity")
    rho = env.number("rho", "water density, kg/m^3", positive=True)
    gravity = env.number("g", "acceleration of gravity, m/s^2", positive=True)
    env.finish()
    body = _read_rigid_body(top.table_of("rigid_body", "mass, weight, buoyancy, centres, inertia"), path, gravity)
    added_mass, damping, cross_flow = _read_hydrodynamics(top.table_of("hydrodynamics", "added mass, damping, "
                                                                       "units"), rho)
    controller = _read_controller(top.table_of("controller", "nominal model and adapted set"),
                                  added_mass, damping, cross_flow)
    thr_table = top.table_of("thrusters", "thruster positions and directions", required=False)
    thrusters = None if thr_table is None else read_thrusters(thr_table)
    act_table = top.table_of("actuators", "actuator limits and dynamics", required=False)
    actuators = None if act_table is None else read_actuators(act_table, thrusters)
    top.finish()
    if unchecked_table is not None:
        _check_unchecked(unchecked_table, unchecked, set(added_mass) | set(damping))

    vehicle = Vehicle(name=name, description=description, source=source, path=path, rho=rho,
                      gravity=gravity, **body, added_mass=added_mass, damping=damping, cross_flow=cross_flow,
                      controller=controller, thrusters=thrusters, unchecked=unchecked, actuators=actuators)
    _check_magnitudes(vehicle, path)
    _check_definite(vehicle, path)
    return vehicle


def _read_rigid_body(body: TableReader, path: str, gravity: float) -> dict:
    """[rigid_body]: mass, weight, buoyancy (checked for balance and W = m g), centres, inertia (SI)."""
    mass = body.number("mass", "rigid-body mass, kg", positive=True)
    weight = body.number("weight", "weight W, N", positive=True)
    buoyancy = body.number("buoyancy", "buoyancy B, N", positive=True)
    for key, value in (("mass", mass), ("weight", weight), ("buoyancy", buoyancy)):
        check_magnitude(path, f"rigid_body.{key}", value)
    r_g = body.vector("r_g", 3, "centre of gravity in body axes, m")
    r_b = body.vector("r_b", 3, "centre of buoyancy in body axes, m")
    allow_unbalanced = body.boolean("allow_unbalanced", "accept |W - B| > 1 % of W", required=False)
    inertia_table = body.table_of("inertia", "inertia tensor about the body origin, kg m^2")
    inertia = {
        "I_x": inertia_table.number("Ix", "moment of inertia about x, kg m^2", positive=True),
        "I_y": inertia_table.number("Iy", "moment of inertia about y, kg m^2", positive=True),
        "I_z": inertia_table.number("Iz", "moment of inertia about z, kg m^2", positive=True),
        "I_xy": inertia_table.number("Ixy", "product of inertia, kg m^2 (Fossen's sign)"),
        "I_xz": inertia_table.number("Ixz", "product of inertia, kg m^2 (Fossen's sign)"),
        "I_yz": inertia_table.number("Iyz", "product of inertia, kg m^2 (Fossen's sign)"),
    }
    inertia_table.finish()
    body.finish()
    if abs(weight - buoyancy) > BALANCE_TOLERANCE * weight and not allow_unbalanced:
        raise body.fail("buoyancy", f"differs from the weight by {abs(weight - buoyancy) / weight:.1%} "
                        f"(W = {weight} N, B = {buoyancy} N)",
                        "check both values; if the vehicle really is that far from neutral, "
                        "add `allow_unbalanced = true` to [rigid_body]")
    if abs(mass * gravity - weight) > WEIGHT_TOLERANCE * weight:
        raise body.fail("weight", f"is {weight} N but mass * g = {mass * gravity:.6g} N",
                        "make weight = mass * environment.g (within 1 %)")
    return {"mass": mass, "weight": weight, "buoyancy": buoyancy, "r_g": r_g, "r_b": r_b, "inertia": inertia}


def _read_hydrodynamics(hydro: TableReader, rho: float) -> tuple[dict, dict, CrossFlow | None]:
    """[hydrodynamics]: added mass and damping made dimensional (primed: Fossen 2021, sec. 8.1), cross-flow."""
    units = hydro.string("units", "how the derivatives are given", choices=("dimensional", "primed"))
    length = hydro.number("length", "reference length L of the primed system, m",
                          required=units == "primed", positive=True)
    speed = hydro.number("speed", "reference speed U for primed terms of degree != 2, m/s",
                         required=False, positive=True)
    added_mass = _read_added_mass(hydro.table_of("added_mass", "added-mass derivatives"),
                                  units, rho, length)
    damping = _read_damping(hydro.table_of("damping", "velocity derivatives"), units, rho, length, speed)
    cf_table = hydro.table_of("cross_flow", "strip-theory cross-flow drag", required=False)
    cross_flow = None if cf_table is None else _read_cross_flow(cf_table)
    hydro.finish()
    return added_mass, damping, cross_flow


def _check_unchecked(table: TableReader, keys: tuple[str, ...], coefficients: set[str]) -> None:
    """Every key [unchecked] lists exists in the file."""
    known = coefficients | {"thrusters", "cross_flow", "rigid_body", "environment", "actuators"}
    known |= {f"actuators.{k}" for k in ("forward", "reverse", "axis_limits", "time_constant", "deadband")}
    known |= {f"rigid_body.{k}" for k in ("mass", "weight", "buoyancy", "r_g", "r_b")}
    known |= {f"rigid_body.inertia.{k}" for k in ("Ix", "Iy", "Iz", "Ixy", "Ixz", "Iyz")}
    known |= {f"cross_flow.{k}" for k in ("Cd_y", "Cd_z", "x_tail", "x_nose", "height", "width", "points")}
    for key in keys:
        if key not in known:
            raise table.fail("keys", f"names {key!r}, which this file does not define",
                             "list coefficient names or dotted keys that exist in the file")


def _check_magnitudes(vehicle: Vehicle, path: str) -> None:
    """Reject any value beyond :data:`MAX_MAGNITUDE` in SI, naming its key."""
    values: list[tuple[str, float]] = [("rigid_body.mass", vehicle.mass), ("rigid_body.weight", vehicle.weight),
                                       ("rigid_body.buoyancy", vehicle.buoyancy)]
    values += [(f"rigid_body.r_g[{i}]", v) for i, v in enumerate(vehicle.r_g)]
    values += [(f"rigid_body.r_b[{i}]", v) for i, v in enumerate(vehicle.r_b)]
    values += [(f"rigid_body.inertia.{k.replace('_', '')}", v) for k, v in vehicle.inertia.items()]
    values += [(f"hydrodynamics.added_mass.{k}", v) for k, v in vehicle.added_mass.items()]
    values += [(f"hydrodynamics.damping.{k}", v) for k, v in vehicle.damping.items()]
    for key, value in values:
        check_magnitude(path, key, value)


def _read_added_mass(table: TableReader, units: str, rho: float, length: float | None) -> dict[str, float]:
    values: dict[str, float] = {}
    written: dict[str, str] = {}
    for name, _ in table.raw_items():
        try:
            parsed: AddedMassName = parse_added_mass(name)
        except ValueError as exc:
            raise table.fail(name, str(exc),
                             "use an SNAME added-mass name such as X_udot or N_vdot") from None
        value = table.number(name, f"added-mass derivative, {parsed.unit}")
        if units == "primed":
            value *= 0.5 * rho * length ** parsed.prime_exponent()
        key = parsed.canonical
        if key in values and abs(values[key] - value) > 1e-12 * max(abs(value), 1.0):
            raise table.fail(name, f"differs from its symmetric partner {written[key]} "
                             f"({value:.6g} vs {values[key]:.6g}); M_A must be symmetric",
                             f"give one of {name} and {written[key]}, or equal values")
        values[key] = value
        written[key] = name
    table.finish()
    return values


def _read_damping(table: TableReader, units: str, rho: float, length: float | None,
                  speed: float | None) -> dict[str, float]:
    values: dict[str, float] = {}
    seen: dict[tuple, str] = {}
    for name, _ in table.raw_items():
        try:
            parsed: DampingName = parse_damping(name)
        except ValueError as exc:
            raise table.fail(name, str(exc), "use an SNAME velocity-derivative name such as X_u|u| or N_ur"
                             ) from None
        if parsed.monomial_key in seen:
            raise table.fail(name, f"is the same term as {seen[parsed.monomial_key]}",
                             "keep only one of the two")
        seen[parsed.monomial_key] = name
        value = table.number(name, f"velocity derivative, {parsed.unit}")
        if units == "primed":
            k, n = parsed.prime_exponents()
            if n != 0 and speed is None:
                raise table.fail(name, f"is of degree {parsed.degree}, so its primed value needs a "
                                 "reference speed", "add `speed = U` (m/s) to [hydrodynamics] "
                                 "or give the file in dimensional units")
            value *= 0.5 * rho * length ** k * (speed ** n if n else 1.0)
        values[name] = value
    table.finish()
    return values


def _read_cross_flow(table: TableReader) -> CrossFlow:
    cf = CrossFlow(
        Cd_y=table.number("Cd_y", "sway cross-flow drag coefficient", nonnegative=True),
        Cd_z=table.number("Cd_z", "heave cross-flow drag coefficient", nonnegative=True),
        x_tail=table.number("x_tail", "aft end of the hull, m"),
        x_nose=table.number("x_nose", "forward end of the hull, m"),
        height=table.number("height", "section height, m", positive=True),
        width=table.number("width", "section width, m", positive=True),
        points=table.integer("points", "Gauss-Legendre points", minimum=2),
    )
    if cf.x_nose <= cf.x_tail:
        raise table.fail("x_nose", f"must be greater than x_tail ({cf.x_nose} <= {cf.x_tail})",
                         "give the hull's extent from tail (negative x) to nose")
    table.finish()
    return cf


def _read_controller(table: TableReader, added_mass: dict, damping: dict,
                     cross_flow: CrossFlow | None) -> ControllerModel:
    names = table.strings("coefficients", "derivatives in the controller's nominal model")
    adapted = table.strings("adapted", "derivatives adapted on line (Theta_p)")
    use_cf = table.boolean("cross_flow", "whether the nominal model has the cross-flow block")
    canonical = []
    for name in names:
        key = _canonical(name)
        if key not in added_mass and key not in damping:
            raise table.fail("coefficients", f"names {name!r}, which the plant does not have",
                             "list only derivatives defined under [hydrodynamics]")
        canonical.append(key)
    for name in adapted:
        if _canonical(name) not in canonical:
            raise table.fail("adapted", f"names {name!r}, which is not in controller.coefficients",
                             "adapt only coefficients of the nominal model")
    if len(set(adapted)) != len(adapted):
        raise table.fail("adapted", "lists a coefficient twice", "list each once")
    if use_cf and cross_flow is None:
        raise table.fail("cross_flow", "is true but the plant has no [hydrodynamics.cross_flow]",
                         "set it to false or add the cross-flow block")
    table.finish()
    return ControllerModel(tuple(canonical), tuple(_canonical(a) for a in adapted), use_cf)


def _canonical(name: str) -> str:
    """Added-mass names to their row <= column partner; other names unchanged."""
    try:
        return parse_added_mass(name).canonical
    except ValueError:
        return name


def _check_definite(vehicle: Vehicle, path: str) -> None:
    """Reject a non-SPD inertia tensor, added-mass matrix or total mass matrix."""
    def fail(key: str, problem: str, fix: str) -> VehicleFileError:
        return VehicleFileError(path, key, problem, fix)

    eig_i = np.linalg.eigvalsh(vehicle.inertia_tensor())
    if eig_i.min() <= 0:
        raise fail("rigid_body.inertia", f"the inertia tensor is not positive definite "
                   f"(eigenvalues {np.array2string(eig_i, precision=4)})",
                   "check the products of inertia: Fossen's convention is I_b = "
                   "[[Ix, -Ixy, -Ixz], [-Ixy, Iy, -Iyz], [-Ixz, -Iyz, Iz]]")
    # Parallel-axis theorem (Fossen 2021 eq. 3.37): the inertia about the CG is
    # I_g = I_b - m S(r_g)^T S(r_g); M_RB > 0 exactly when I_g > 0.
    S = np.array([[0, -vehicle.r_g[2], vehicle.r_g[1]], [vehicle.r_g[2], 0, -vehicle.r_g[0]],
                  [-vehicle.r_g[1], vehicle.r_g[0], 0]])
    eig_g = np.linalg.eigvalsh(vehicle.inertia_tensor() - vehicle.mass * S.T @ S)
    if eig_g.min() <= 0:
        raise fail("rigid_body.r_g", f"the centre of gravity {list(vehicle.r_g)} m is too far from the origin "
                   f"for the inertia about the origin: the inertia about the CG, I_b - m S(r_g)^T S(r_g), "
                   f"has eigenvalues {np.array2string(eig_g, precision=4)} (M_RB is not positive definite)",
                   "check r_g (m, body axes) and that Ix, Iy, Iz are about the body origin, not the CG")
    principal = np.sort(eig_i)
    if principal[0] + principal[1] < principal[2] * (1 - 1e-9):
        raise fail("rigid_body.inertia", f"principal moments {np.array2string(principal, precision=4)} "
                   "violate the triangle inequality I1 + I2 >= I3", "check Ix, Iy, Iz")
    for name, value in vehicle.added_mass.items():
        d = parse_added_mass(name)
        if d.row == d.col and value > 0:
            raise fail(f"hydrodynamics.added_mass.{name}", f"is positive ({value:.6g} {d.unit}); a "
                       "submerged body's diagonal added-mass derivatives are negative "
                       "(M_A = -diag(X_udot, ...))",
                       f"write {name} = {-value:.6g} (SNAME sign convention)")
    eig_a = np.linalg.eigvalsh(vehicle.added_mass_matrix())
    scale = max(np.abs(eig_a).max(), 1e-300)
    if eig_a.min() < -1e-9 * scale:
        raise fail("hydrodynamics.added_mass", "M_A is not positive semi-definite (eigenvalues "
                   f"{np.array2string(eig_a, precision=4)}); an off-diagonal derivative is too large",
                   "check the off-diagonal derivatives (Y_rdot, Z_qdot, ...) and their signs")
    m_total = vehicle.rigid_body_mass_matrix() + vehicle.added_mass_matrix()
    eig = np.linalg.eigvalsh(m_total)
    if eig.min() <= 0:
        raise fail("hydrodynamics.added_mass", "M = M_RB + M_A is not positive definite "
                   f"(eigenvalues {np.array2string(eig, precision=4)})",
                   "check the added-mass values and their signs (SNAME: X_udot < 0)")
