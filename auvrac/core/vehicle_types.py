"""What a vehicle is, once its file is read: the validated, dimensional (SI) description.

:class:`Vehicle` and its parts (:class:`CrossFlow`, :class:`ControllerModel`,
:class:`Thrusters`, :class:`Actuators`): frozen data, read from a vehicle
file by :mod:`auvrac.core.vehicle` and used by both stages.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .errors import VehicleFileError
from .sname import parse_added_mass

__all__ = ["MAX_MAGNITUDE", "check_magnitude", "Actuators", "CrossFlow", "ControllerModel", "Thrusters", "Vehicle",
           "with_ideal_actuators"]


#: Largest magnitude of any value of a vehicle in SI units (after the primed conversion). The
#: largest ships (3e8 kg, 400 m) have masses, inertias and hydrodynamic derivatives below
#: ~1e13; beyond this a value is a typo or a units mistake, and products of two overflow
#: double precision's exactness long before they overflow its range.
MAX_MAGNITUDE = 1e15


def check_magnitude(path: str, key: str, value: float) -> None:
    """Refuse a value beyond :data:`MAX_MAGNITUDE` in SI, naming its key.

    Parameters
    ----------
    path : str
        The vehicle file.
    key : str
    value : float
    """
    if abs(value) > MAX_MAGNITUDE:
        raise VehicleFileError(path, key, f"is {value:.6g} in SI units, beyond {MAX_MAGNITUDE:.0e}: no vessel "
                               "has such a value (a 400 m ship's largest are about 1e13)",
                               "check the value, its exponent and its units")


@dataclass(frozen=True)
class CrossFlow:
    """Strip-theory cross-flow drag of a hull of constant section.

    Attributes
    ----------
    Cd_y, Cd_z : float
        Cross-flow drag coefficients in sway and heave (dimensionless).
    x_tail, x_nose : float
        Hull extent along the body x axis, m.
    height, width : float
        Section height (sway drag) and width (heave drag), m.
    points : int
        Gauss-Legendre points of the strip integral.
    """

    Cd_y: float
    Cd_z: float
    x_tail: float
    x_nose: float
    height: float
    width: float
    points: int


@dataclass(frozen=True)
class ControllerModel:
    """The controller's nominal model and adapted parameter set Theta_p.

    Attributes
    ----------
    coefficients : tuple of str
        Added-mass and velocity derivatives in the nominal model (a subset of
        the plant's); everything else the plant has is unmodelled (H_Delta).
    adapted : tuple of str
        Coefficients the controller estimates on line (Theta_p), in order.
    cross_flow : bool
        Whether the nominal model contains the cross-flow drag block.
    """

    coefficients: tuple[str, ...]
    adapted: tuple[str, ...]
    cross_flow: bool


@dataclass(frozen=True)
class Thrusters:
    """Thruster layout: positions and unit directions in body axes.

    Attributes
    ----------
    names : tuple of str
    positions : ndarray, shape (n, 3)
        Thruster positions r_i, m.
    directions : ndarray, shape (n, 3)
        Unit thrust directions e_i.
    """

    names: tuple[str, ...]
    positions: np.ndarray
    directions: np.ndarray

    def allocation(self) -> np.ndarray:
        """Allocation matrix B (6 x n) with columns [e_i; r_i x e_i]."""
        moments = np.cross(self.positions, self.directions)
        return np.vstack([self.directions.T, moments.T])


@dataclass(frozen=True)
class Actuators:
    """Actuator limits and dynamics (the ``[actuators]`` block).

    Attributes
    ----------
    kind : str
        ``"thrusters"`` (the ``[thrusters]`` layout, allocation B = [e_i; r_i x e_i])
        or ``"axes"`` (one virtual actuator per axis of tau, B = I).
    names : tuple of str
    forward, reverse : ndarray (m,)
        Largest forward force and largest reverse force magnitude of each
        actuator, N (N m for the moment axes): its force is in [-reverse, forward].
    time_constant : float or None
        First-order lag of every actuator, s (None: the force follows the command).
    deadband : ndarray (m,)
        Commands of magnitude below it give no force, N (0: none).
    source : str
        Where the numbers come from.
    """

    kind: str
    names: tuple[str, ...]
    forward: np.ndarray
    reverse: np.ndarray
    time_constant: float | None
    deadband: np.ndarray
    source: str

    @property
    def count(self) -> int:
        """Number of actuators m."""
        return len(self.names)


@dataclass(frozen=True)
class Vehicle:
    """A validated vehicle, all values dimensional (SI).

    Attributes
    ----------
    name, description, source : str
    path : str
        File it was read from.
    rho : float
        Water density, kg/m^3.
    gravity : float
        Acceleration of gravity, m/s^2.
    mass : float
        Rigid-body mass m, kg.
    weight, buoyancy : float
        W and B, N.
    r_g, r_b : tuple of float
        Centres of gravity and buoyancy in body axes, m.
    inertia : dict
        ``I_x, I_y, I_z, I_xy, I_xz, I_yz`` in kg m^2, Fossen's sign
        convention ``I_b = [[I_x, -I_xy, -I_xz], [-I_xy, I_y, -I_yz], ...]``.
    added_mass : dict
        Canonical added-mass name (row <= column) -> value, SI.
    damping : dict
        Velocity-derivative name -> value, SI.
    cross_flow : CrossFlow or None
    controller : ControllerModel
    thrusters : Thrusters or None
    unchecked : tuple of str
        Keys whose values could not be checked against the original source.
    actuators : Actuators or None
        Limits and dynamics of the actuators (scenarios with ``[plant] actuators = true``).
    """

    name: str
    description: str
    source: str
    path: str
    rho: float
    gravity: float
    mass: float
    weight: float
    buoyancy: float
    r_g: tuple[float, float, float]
    r_b: tuple[float, float, float]
    inertia: dict[str, float]
    added_mass: dict[str, float]
    damping: dict[str, float]
    cross_flow: CrossFlow | None
    controller: ControllerModel
    thrusters: Thrusters | None
    unchecked: tuple[str, ...] = field(default=())
    actuators: Actuators | None = None

    def actuator_matrix(self) -> np.ndarray:
        """B of the ``[actuators]`` (6 x m): the thrusters' [e_i; r_i x e_i], or I for per-axis actuators.

        Raises
        ------
        VehicleFileError
            If the vehicle has no ``[actuators]`` block.
        """
        if self.actuators is None:
            raise VehicleFileError(self.path, "actuators", "the vehicle file has no [actuators] block",
                                   "add one (docs/formats.md, \"[actuators]\")")
        return self.thrusters.allocation() if self.actuators.kind == "thrusters" else np.eye(6)

    def inertia_tensor(self) -> np.ndarray:
        """I_b about the body origin, kg m^2 (Fossen 2021 eq. 3.34 convention)."""
        i = self.inertia
        return np.array([[i["I_x"], -i["I_xy"], -i["I_xz"]],
                         [-i["I_xy"], i["I_y"], -i["I_yz"]],
                         [-i["I_xz"], -i["I_yz"], i["I_z"]]])

    def added_mass_matrix(self) -> np.ndarray:
        """M_A = -[X_udot ...] as a symmetric 6x6 array (Fossen 2021 eq. 6.x)."""
        m_a = np.zeros((6, 6))
        for name, value in self.added_mass.items():
            d = parse_added_mass(name)
            m_a[d.row, d.col] = m_a[d.col, d.row] = -value
        return m_a

    def rigid_body_mass_matrix(self) -> np.ndarray:
        """M_RB = [m I, -m S(r_g); m S(r_g), I_b] (Fossen 2021 eq. 3.44)."""
        m = self.mass
        x, y, z = self.r_g
        s_rg = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        return np.block([[m * np.eye(3), -m * s_rg], [m * s_rg, self.inertia_tensor()]])

    def structure(self) -> dict:
        """What defines the generated code's shape, as JSON-able data.

        Two vehicle files with equal structures differ only in numbers, which
        are run-time inputs: editing a value needs no regeneration, while
        adding or removing a coefficient, changing the adapted set or the
        cross-flow quadrature does (docs/formats.md).
        """
        return {
            "vehicle": self.name,
            "plant": {"added_mass": sorted(self.added_mass), "damping": sorted(self.damping),
                      "cross_flow_points": self.cross_flow.points if self.cross_flow else 0},
            "controller": {"coefficients": list(self.controller.coefficients),
                           "adapted": list(self.controller.adapted),
                           "cross_flow": self.controller.cross_flow},
        }

    def nominal_values(self) -> dict[str, float]:
        """Every numeric value by name, SI, as the parameter vector uses them."""
        values = {"m": self.mass, "W": self.weight, "B": self.buoyancy,
                  "x_g": self.r_g[0], "y_g": self.r_g[1], "z_g": self.r_g[2],
                  "x_b": self.r_b[0], "y_b": self.r_b[1], "z_b": self.r_b[2]}
        values.update(self.inertia)
        values.update(self.added_mass)
        values.update(self.damping)
        if self.cross_flow is not None:
            cf = self.cross_flow
            values.update({"rho": self.rho, "Cd_y": cf.Cd_y, "Cd_z": cf.Cd_z,
                           "x_tail": cf.x_tail, "x_nose": cf.x_nose,
                           "height": cf.height, "width": cf.width})
        return values


def with_ideal_actuators(vehicle: Vehicle) -> Vehicle:
    """``vehicle`` with one ideal actuator per axis (limits of 1e12 N, N m; no lag, no deadband), if it has no
    ``[actuators]`` block: the force is the command (software in the loop of such a vehicle).

    Parameters
    ----------
    vehicle : Vehicle
    """
    if vehicle.actuators is not None:
        return vehicle
    ideal = Actuators("axes", ("X", "Y", "Z", "K", "M", "N"), np.full(6, 1e12), np.full(6, 1e12), None,
                      np.zeros(6), "ideal actuators (no [actuators] block): the force is the command")
    return dataclasses.replace(vehicle, actuators=ideal)


