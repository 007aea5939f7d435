"""An independent reader of vehicle files, for reference models in the tests.

Reads the TOML with ``tomllib`` and converts every value itself, without
importing auvrac: SNAME names are parsed here from their definition, and
primed (nondimensional) values are made dimensional from the prime system's
definitions (Fossen 2021 App. D), not from auvrac's exponent tables:

    force' = force / (rho/2 U^2 L^2),   moment' = moment / (rho/2 U^2 L^3),
    u' = u / U (linear velocity),       p' = p L / U (angular rate),
    u_dot' = u_dot L / U^2,             p_dot' = p_dot L^2 / U^2.

A derivative F_m multiplies a monomial m of velocities (or one acceleration);
F = F_m m, so F_m = F'_m (rho/2 U^2 L^a) / (scale of m), where a = 2 for a
force and 3 for a moment, and the scale of m is the product of its factors'
scales. The reference speed U cancels for added mass and for degree-2
monomials.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROWS = "XYZKMN"
VELS = "uvwpqr"


def _factor_scale(letter: str, L: float, U: float) -> float:
    """Scale of one velocity factor in the prime system: U for u, v, w; U / L for p, q, r."""
    return U if letter in "uvw" else U / L


def primed_added_mass_to_si(name: str, value: float, rho: float, L: float) -> float:
    """X_udot' -> X_udot, from F' / a' with a the acceleration of the name's column."""
    row, col = name[0], name[2]
    U = 1.0  # cancels: force U^2 over acceleration U^2
    force_scale = rho / 2 * U**2 * L ** (2 if row in "XYZ" else 3)
    accel_scale = U**2 / L if col in "uvw" else U**2 / L**2
    return value * force_scale / accel_scale


def parse_monomial(text: str) -> list[tuple[str, bool]]:
    """'u|u|' -> [('u', False), ('u', True)]."""
    return [(a or b, bool(a)) for a, b in re.findall(r"\|([uvwpqr])\||([uvwpqr])", text)]


def primed_damping_to_si(name: str, value: float, rho: float, L: float, U: float | None) -> float:
    """F'_m -> F_m for the monomial in the name (see the module docstring)."""
    row, monomial = name[0], parse_monomial(name[2:])
    degree = len(monomial)
    U_eff = 1.0 if U is None else U
    if degree != 2 and U is None:
        raise ValueError(f"{name}: degree {degree} needs a reference speed")
    force_scale = rho / 2 * U_eff**2 * L ** (2 if row in "XYZ" else 3)
    scale = np.prod([_factor_scale(letter, L, U_eff) for letter, _ in monomial])
    return value * force_scale / scale


@dataclass
class RawVehicle:
    """Dimensional values read straight from a vehicle file.

    ``added_mass`` maps (row, col) -> M_A entry (already -derivative, both
    triangles); ``damping`` is a list of (row, [(vel index, is_abs)], value):
    the force on ``row`` is value * product of factors.
    """

    name: str
    rho: float
    g: float
    m: float
    W: float
    B: float
    r_g: np.ndarray
    r_b: np.ndarray
    I_b: np.ndarray
    M_A: np.ndarray
    damping: list = field(default_factory=list)
    cross_flow: dict | None = None
    controller_coefficients: tuple = ()
    adapted: tuple = ()
    thrusters: dict | None = None
    raw: dict = field(default_factory=dict)

    @property
    def M_RB(self) -> np.ndarray:
        # [m I, -m S(r_g); m S(r_g), I_b] (Fossen 2021 eq. 3.44), written out.
        x, y, z = self.r_g
        S = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        return np.block([[self.m * np.eye(3), -self.m * S], [self.m * S, self.I_b]])

    def value(self, name: str) -> float:
        """Dimensional value of a derivative by its (as-written) name."""
        if name.endswith("dot"):
            i, j = ROWS.index(name[0]), VELS.index(name[2])
            return -self.M_A[i, j]
        for _row, _monomial, value, written in self.damping:
            if written == name:
                return value
        raise KeyError(name)

    def subset(self, names) -> RawVehicle:
        """The same vehicle with only the named derivatives (the controller's model)."""
        keep = set(names)
        M_A = np.zeros((6, 6))
        for i in range(6):
            for j in range(6):
                a, b = sorted((i, j))
                for cand in (f"{ROWS[a]}_{VELS[b]}dot", f"{ROWS[b]}_{VELS[a]}dot"):
                    if cand in keep:
                        M_A[i, j] = self.M_A[i, j]
        damping = [d for d in self.damping if d[3] in keep]
        return RawVehicle(**{**self.__dict__, "M_A": M_A, "damping": damping})


def read_raw_vehicle(path: str | Path) -> RawVehicle:
    """Read a vehicle file without auvrac (see the module docstring)."""
    path = Path(path)
    doc = tomllib.loads(path.read_text())
    env, body, hydro = doc["environment"], doc["rigid_body"], doc["hydrodynamics"]
    rho = float(env["rho"])
    primed = hydro["units"] == "primed"
    L = float(hydro.get("length", 1.0))
    U = hydro.get("speed")
    inertia = body["inertia"]
    I_b = np.array([[inertia["Ix"], -inertia["Ixy"], -inertia["Ixz"]],
                    [-inertia["Ixy"], inertia["Iy"], -inertia["Iyz"]],
                    [-inertia["Ixz"], -inertia["Iyz"], inertia["Iz"]]], dtype=float)
    M_A = np.zeros((6, 6))
    for name, value in hydro["added_mass"].items():
        value = primed_added_mass_to_si(name, value, rho, L) if primed else float(value)
        i, j = ROWS.index(name[0]), VELS.index(name[2])
        M_A[i, j] = M_A[j, i] = -value
    damping = []
    for name, value in hydro.get("damping", {}).items():
        value = primed_damping_to_si(name, value, rho, L, U) if primed else float(value)
        monomial = [(VELS.index(letter), is_abs) for letter, is_abs in parse_monomial(name[2:])]
        damping.append((ROWS.index(name[0]), monomial, value, name))
    ctl = doc["controller"]
    return RawVehicle(
        name=doc["name"], rho=rho, g=float(env["g"]), m=float(body["mass"]), W=float(body["weight"]),
        B=float(body["buoyancy"]), r_g=np.array(body["r_g"], float), r_b=np.array(body["r_b"], float),
        I_b=I_b, M_A=M_A, damping=damping, cross_flow=hydro.get("cross_flow"),
        controller_coefficients=tuple(ctl["coefficients"]), adapted=tuple(ctl["adapted"]),
        thrusters=doc.get("thrusters") or doc.get("actuators"), raw=doc)
