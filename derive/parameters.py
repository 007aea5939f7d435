"""Named, unit-labelled model parameters and the symbols that stand for them."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from auvrac.core.sname import parse_added_mass, parse_damping
from auvrac.core.vehicle import Vehicle

__all__ = ["Parameter", "vehicle_parameters"]

_RIGID_BODY = (
    ("m", "kg", "rigid-body mass"),
    ("W", "N", "weight"),
    ("B", "N", "buoyancy"),
    ("x_g", "m", "centre of gravity, x"),
    ("y_g", "m", "centre of gravity, y"),
    ("z_g", "m", "centre of gravity, z"),
    ("x_b", "m", "centre of buoyancy, x"),
    ("y_b", "m", "centre of buoyancy, y"),
    ("z_b", "m", "centre of buoyancy, z"),
    ("I_x", "kg m^2", "moment of inertia about x"),
    ("I_y", "kg m^2", "moment of inertia about y"),
    ("I_z", "kg m^2", "moment of inertia about z"),
    ("I_xy", "kg m^2", "product of inertia (Fossen's sign)"),
    ("I_xz", "kg m^2", "product of inertia (Fossen's sign)"),
    ("I_yz", "kg m^2", "product of inertia (Fossen's sign)"),
)
_CROSS_FLOW = (
    ("rho", "kg/m^3", "water density"),
    ("Cd_y", "1", "sway cross-flow drag coefficient"),
    ("Cd_z", "1", "heave cross-flow drag coefficient"),
    ("x_tail", "m", "aft end of the hull"),
    ("x_nose", "m", "forward end of the hull"),
    ("height", "m", "hull section height"),
    ("width", "m", "hull section width"),
)


@dataclass(frozen=True)
class Parameter:
    """One entry of a model's run-time parameter vector.

    Attributes
    ----------
    name : str
        Name as in the vehicle file (``m``, ``X_udot``, ``X_u|u|``).
    symbol : sympy.Symbol
        The symbol standing for it in every expression.
    value : float
        Nominal value from the vehicle file, SI.
    unit : str
    description : str
    """

    name: str
    symbol: sp.Symbol
    value: float
    unit: str
    description: str


def vehicle_parameters(vehicle: Vehicle, coefficients: tuple[str, ...], cross_flow: bool
                       ) -> tuple[Parameter, ...]:
    """The parameter vector of a model of ``vehicle`` containing ``coefficients``.

    Order: rigid body, then added mass by (row, column), then velocity
    derivatives by (row, monomial), then the cross-flow block. The order is
    part of the model's structure and is written into the manifest.

    Parameters
    ----------
    vehicle : Vehicle
    coefficients : tuple of str
        Added-mass (canonical) and velocity-derivative names in the model.
    cross_flow : bool
        Whether the model has the cross-flow drag block.

    Returns
    -------
    tuple of Parameter
    """
    values = vehicle.nominal_values()
    params = [Parameter(n, sp.Symbol(n, real=True), values[n], u, d) for n, u, d in _RIGID_BODY]
    added = sorted((c for c in coefficients if c in vehicle.added_mass),
                   key=lambda c: (parse_added_mass(c).row, parse_added_mass(c).col))
    for name in added:
        params.append(Parameter(name, sp.Symbol(name, real=True), values[name],
                                parse_added_mass(name).unit, "added-mass derivative"))
    damping = sorted((c for c in coefficients if c in vehicle.damping),
                     key=lambda c: parse_damping(c).monomial_key)
    for name in damping:
        params.append(Parameter(name, sp.Symbol(name, real=True), values[name],
                                parse_damping(name).unit, "velocity derivative"))
    if cross_flow:
        params += [Parameter(n, sp.Symbol(n, real=True), values[n], u, d) for n, u, d in _CROSS_FLOW]
    return tuple(params)
