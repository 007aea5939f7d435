"""The symbolic 6-DOF model: body frame (paper eq. 1) and earth frame (eq. 2, 3, 20).

Body frame (Fossen 2021 eq. 6.2):

    M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau,    eta_dot = J(eta) nu

Earth frame (paper eq. 2):

    M_eta eta_dd + C_eta eta_dot + D_eta eta_dot + g_eta = tau_eta
    M_eta = J^-T M J^-1,  C_eta = J^-T (C - M J^-1 J_dot) J^-1,
    D_eta = J^-T D J^-1,  g_eta = J^-T g,  tau_eta = J^-T tau

Every expression keeps its structure: J^-1 is the closed form, products are
formed without expansion, nothing is simplified. The domain is
|theta| < pi/2 (:data:`~auvrac.derive.kinematics.PITCH_SINGULARITY`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from auvrac.core.vehicle import Vehicle

from .hydrodynamics import D_cross_flow, D_listed, M_added
from .kinematics import PITCH_SINGULARITY, J_inverse, J_matrix
from .parameters import Parameter, vehicle_parameters
from .restoring import g_restoring
from .rigid_body import M_rigid_body, m2c

__all__ = ["BodyModel", "EarthModel", "body_model", "earth_model", "state_symbols"]

#: Indices of the attitude angles in eta.
PHI, THETA, PSI = 3, 4, 5


def state_symbols() -> tuple[sp.Matrix, sp.Matrix]:
    """eta = [x, y, z, phi, theta, psi] (m, rad) and nu = [u, v, w, p, q, r] (m/s, rad/s)."""
    eta = sp.Matrix(sp.symbols("x y z phi theta psi", real=True))
    nu = sp.Matrix(sp.symbols("u v w p q r", real=True))
    return eta, nu


@dataclass(frozen=True)
class BodyModel:
    """Body-frame model of one vehicle, as plant or as the controller's nominal model.

    Attributes
    ----------
    vehicle : str
        Vehicle name.
    part : str
        ``"plant"`` (all coefficients of the file) or ``"controller"``.
    eta, nu : Matrix, shape (6, 1)
        State symbols (m, rad; m/s, rad/s).
    parameters : tuple of Parameter
        The run-time parameter vector, in order.
    coefficients : tuple of str
        Hydrodynamic derivatives in the model (its structure).
    cross_flow_points : int
        Quadrature points of the cross-flow block, 0 without it.
    J, J_inv, M_RB, M_A, M, C_RB, C_A, C, D, g : Matrix
        Fossen's matrices; C = C_RB + C_A from m2c, M = M_RB + M_A.
    """

    vehicle: str
    part: str
    eta: sp.Matrix
    nu: sp.Matrix
    parameters: tuple[Parameter, ...]
    coefficients: tuple[str, ...]
    cross_flow_points: int
    J: sp.Matrix
    J_inv: sp.Matrix
    M_RB: sp.Matrix
    M_A: sp.Matrix
    M: sp.Matrix
    C_RB: sp.Matrix
    C_A: sp.Matrix
    C: sp.Matrix
    D: sp.Matrix
    g: sp.Matrix

    #: Valid attitude domain of J and everything in the earth frame.
    domain = "|theta| < pi/2: T_zyx and J are singular at pitch theta = +-pi/2"
    pitch_singularity = PITCH_SINGULARITY

    def symbol(self, name: str) -> sp.Symbol:
        """The symbol of parameter ``name``."""
        for p in self.parameters:
            if p.name == name:
                return p.symbol
        raise KeyError(f"{self.vehicle} ({self.part}) has no parameter {name!r}; "
                       f"it has {', '.join(p.name for p in self.parameters)}")

    def values(self) -> dict[sp.Symbol, float]:
        """Nominal parameter values keyed by symbol."""
        return {p.symbol: p.value for p in self.parameters}

    def forces(self) -> sp.Matrix:
        """C(nu) nu + D(nu) nu + g(eta): everything but M nu_dot on the left of eq. 1."""
        return self.C * self.nu + self.D * self.nu + self.g


def body_model(vehicle: Vehicle, part: str = "plant") -> BodyModel:
    """Derive the body-frame model of ``vehicle``.

    Parameters
    ----------
    vehicle : Vehicle
    part : {"plant", "controller"}
        The plant has every coefficient of the file; the controller's nominal
        model has ``vehicle.controller.coefficients`` only.

    Returns
    -------
    BodyModel
    """
    if part == "plant":
        coefficients = tuple(vehicle.added_mass) + tuple(vehicle.damping)
        cross_flow = vehicle.cross_flow is not None
    elif part == "controller":
        coefficients = vehicle.controller.coefficients
        cross_flow = vehicle.controller.cross_flow
    else:
        raise ValueError(f"part must be 'plant' or 'controller', got {part!r}")
    params = vehicle_parameters(vehicle, coefficients, cross_flow)
    s = {p.name: p.symbol for p in params}
    eta, nu = state_symbols()

    r_g = sp.Matrix([s["x_g"], s["y_g"], s["z_g"]])
    r_b = sp.Matrix([s["x_b"], s["y_b"], s["z_b"]])
    I_b = sp.Matrix([[s["I_x"], -s["I_xy"], -s["I_xz"]],
                     [-s["I_xy"], s["I_y"], -s["I_yz"]],
                     [-s["I_xz"], -s["I_yz"], s["I_z"]]])  # Fossen eq. 3.34
    M_RB = M_rigid_body(s["m"], r_g, I_b)
    M_A = M_added({n: s[n] for n in coefficients if n in vehicle.added_mass})
    D = D_listed({n: s[n] for n in coefficients if n in vehicle.damping}, nu)
    points = 0
    if cross_flow:
        points = vehicle.cross_flow.points
        D = D + D_cross_flow(nu, s["rho"], s["Cd_y"], s["Cd_z"], s["x_tail"], s["x_nose"],
                             s["height"], s["width"], points)
    C_RB, C_A = m2c(M_RB, nu), m2c(M_A, nu)
    return BodyModel(
        vehicle=vehicle.name, part=part, eta=eta, nu=nu, parameters=params,
        coefficients=tuple(p.name for p in params if p.description in
                           ("added-mass derivative", "velocity derivative")),
        cross_flow_points=points, J=J_matrix(eta), J_inv=J_inverse(eta),
        M_RB=M_RB, M_A=M_A, M=M_RB + M_A, C_RB=C_RB, C_A=C_A, C=C_RB + C_A, D=D,
        g=g_restoring(eta, s["W"], s["B"], r_g, r_b),
    )


@dataclass(frozen=True)
class EarthModel:
    """Earth-frame (eta-frame) form of a body model (paper eq. 2).

    Attributes
    ----------
    body : BodyModel
    eta_dot : Matrix, shape (6, 1)
        J nu.
    J_dot : Matrix, shape (6, 6)
        dJ/dt along eta_dot = J nu.
    M_eta, C_eta, D_eta : Matrix, shape (6, 6)
        C_eta and D_eta are formed when first read (the closed loops need neither; C_eta's
        products cost 0.25 s of SymPy per model).
    g_eta : Matrix, shape (6, 1)
    a : Matrix, shape (6, 1)
        J^-1 J_dot nu, the kinematic term of C_eta eta_dot; it does not depend
        on any parameter.
    H : Matrix, shape (6, 1)
        C_eta eta_dot + D_eta eta_dot (paper eq. 3), formed as
        J^-T (C nu + D nu - M J^-1 J_dot nu), which is the same expression
        with eta_dot = J nu substituted; formed when first read.
    """

    body: BodyModel
    eta_dot: sp.Matrix
    J_dot: sp.Matrix
    M_eta: sp.Matrix
    g_eta: sp.Matrix
    a: sp.Matrix

    @functools.cached_property
    def C_eta(self) -> sp.Matrix:
        """J^-T (C - M J^-1 J_dot) J^-1 (paper eq. 2)."""
        J_inv = self.body.J_inv
        return J_inv.T * (self.body.C - self.body.M * J_inv * self.J_dot) * J_inv

    @functools.cached_property
    def D_eta(self) -> sp.Matrix:
        """J^-T D J^-1 (paper eq. 2)."""
        return self.body.J_inv.T * self.body.D * self.body.J_inv

    @functools.cached_property
    def H(self) -> sp.Matrix:
        """J^-T (C nu + D nu - M a), paper eq. 3 with eta_dot = J nu."""
        b = self.body
        return b.J_inv.T * (b.C * b.nu + b.D * b.nu - b.M * self.a)


def earth_model(body: BodyModel) -> EarthModel:
    """Transform a body model to the earth frame (paper eq. 2).

    Parameters
    ----------
    body : BodyModel

    Returns
    -------
    EarthModel
    """
    eta, nu = body.eta, body.nu
    J, J_inv = body.J, body.J_inv
    eta_dot = J * nu
    # J_dot = sum_i dJ/d eta_i * eta_dot_i; only the attitude angles enter J.
    J_dot = sp.zeros(6, 6)
    for i in (PHI, THETA, PSI):
        J_dot += J.diff(eta[i]) * eta_dot[i]
    J_inv_T = J_inv.T
    M_eta = J_inv_T * (body.M * J_inv)                      # paper eq. 2 (C_eta, D_eta, H: when read)
    g_eta = J_inv_T * body.g
    a = J_inv * (J_dot * nu)
    return EarthModel(body=body, eta_dot=eta_dot, J_dot=J_dot, M_eta=M_eta, g_eta=g_eta, a=a)
