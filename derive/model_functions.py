"""The model bundle of a vehicle: dynamics, kinematics and the eta-frame terms."""

from __future__ import annotations

import sympy as sp

from auvrac.core.bundle_names import model_bundle_name, model_structure
from auvrac.core.vehicle import Vehicle

from .functions import Bundle, FunctionSpec, Let, Port, c_name
from .model import BodyModel, body_model, earth_model
from .regressor import regressor

__all__ = ["model_bundle", "ETA_UNITS", "NU_UNITS", "TAU_UNITS", "parameter_table", "state_ports"]

ETA_UNITS = "m, m, m, rad, rad, rad"
NU_UNITS = "m/s, m/s, m/s, rad/s, rad/s, rad/s"
TAU_UNITS = "N, N, N, N m, N m, N m"


def parameter_table(body: BodyModel) -> list[dict]:
    """The manifest's description of a model's parameter vector, in order.

    Parameters
    ----------
    body : BodyModel
    """
    return [{"name": p.name, "unit": p.unit, "description": p.description} for p in body.parameters]


def state_ports(body: BodyModel, p_name: str = "p") -> tuple[Port, Port, Port]:
    """eta, nu and the parameter vector of ``body`` as input ports.

    Parameters
    ----------
    body : BodyModel
    p_name : str
        name of the parameter-vector input
    """
    return (Port("eta", body.eta, ETA_UNITS, "position and Euler angles, NED"),
            Port("nu", body.nu, NU_UNITS, "body-fixed velocities"),
            Port(p_name, sp.Matrix([p.symbol for p in body.parameters]),
                 f"see parameters.{p_name}", f"parameters of the {body.part} model"))


def _matrix_specs(v: str, plant_body, plant, model, reg, eta: Port, nu: Port, p: Port, p_model: Port) -> tuple:
    """The model's matrices and vectors as functions: J, M, paper eq. 2-3 in the earth frame, H0, zeta."""

    def spec(name, inputs, outputs, description, **kw):
        return FunctionSpec(f"{v}_{name}", tuple(inputs), tuple(outputs), description, **kw)

    return (
        spec("J", [eta], [Port("J", plant_body.J, "mixed", "eta_dot = J nu")], "J(eta), eq. 1"),
        spec("J_inv", [eta], [Port("J_inv", plant_body.J_inv, "mixed", "closed-form inverse")],
             "J(eta)^-1"),
        spec("M", [p], [Port("M", plant_body.M, "kg, kg m, kg m^2", "M_RB + M_A")], "inertia matrix"),
        spec("M_eta", [eta, p], [Port("M_eta", plant.M_eta, "mixed", "J^-T M J^-1")], "paper eq. 2"),
        spec("C_eta", [eta, nu, p], [Port("C_eta", plant.C_eta, "mixed",
                                          "J^-T (C - M J^-1 J_dot) J^-1")], "paper eq. 2"),
        spec("D_eta", [eta, nu, p], [Port("D_eta", plant.D_eta, "mixed", "J^-T D J^-1")], "paper eq. 2"),
        spec("g_eta", [eta, p], [Port("g_eta", plant.g_eta, "N, N, N, N, N m, N m", "J^-T g")],
             "paper eq. 2"),
        spec("H", [eta, nu, p], [Port("H", plant.H, "N, N, N, N, N m, N m",
                                      "C_eta eta_dot + D_eta eta_dot")], "paper eq. 3, plant"),
        spec("M_eta_model", [eta, p_model], [Port("M_eta", model.M_eta, "mixed",
                                                  "nominal model's J^-T M J^-1")], "for M0"),
        spec("H0", [eta, nu, p_model], [Port("H0", reg.H0, "N, N, N, N, N m, N m",
                                             "known part of H")], "paper eq. 3"),
        spec("zeta", [eta, nu, p_model], [Port("zeta", reg.zeta, "per unit of Theta_p",
                                               "regressor, columns in order of Theta_p")],
             "paper eq. 3"),
    )


def model_bundle(vehicle: Vehicle) -> Bundle:
    """Every model function of ``vehicle``, named ``{vehicle}_{quantity}``.

    Plant functions take the plant's parameter vector ``p``; H0, zeta and the
    controller's M_eta take the nominal model's ``p_model``.

    Parameters
    ----------
    vehicle : Vehicle

    Returns
    -------
    Bundle
    """
    v = c_name(vehicle.name)
    plant_body = body_model(vehicle, "plant")
    plant = earth_model(plant_body)
    model_body = body_model(vehicle, "controller")
    model = earth_model(model_body)
    reg = regressor(model, vehicle.controller.adapted)

    eta, nu, p = state_ports(plant_body, "p")
    _, _, p_model = state_ports(model_body, "p_model")
    tau_sym = sp.Matrix(sp.symbols("X Y Z K M N", real=True))
    tau = Port("tau", tau_sym, TAU_UNITS, "generalised control force, body axes")
    # Body-frame forward dynamics, paper eq. 1 / Fossen eq. 6.2, by a linear solve.
    nu_dot_sym = sp.Matrix(sp.symbols("nu_dot0:6", real=True))
    solve_nu_dot = Let(nu_dot_sym, solve=(plant_body.M, tau_sym - plant_body.forces()))
    # For the integrator, M^-1 is a run-time parameter (M is constant in a run): the
    # Jacobian of a symbolic solve with respect to every parameter would dominate
    # the library's size and compile time. The runtime computes M^-1 from {v}_M(p).
    M_inv_sym = sp.Matrix(6, 6, sp.symbols("M_inv0:36", real=True))
    p_dae = Port("p", sp.Matrix.vstack(p.expr, M_inv_sym.reshape(36, 1)),
                 "see parameters.p, then M^-1 row-major", "plant parameters, then M^-1 row by row")
    nu_dot_dae = Let(nu_dot_sym, value=M_inv_sym * (tau_sym - plant_body.forces()))
    eta_dot = Port("eta_dot", plant.eta_dot, ETA_UNITS.replace("m", "m/s").replace("rad", "rad/s"),
                   "J(eta) nu")
    t = Port("t", sp.Matrix([sp.Symbol("t", real=True)]), "s", "time (unused: autonomous)")
    x = Port("x", sp.Matrix.vstack(plant_body.eta, plant_body.nu), f"{ETA_UNITS}, {NU_UNITS}",
             "state [eta; nu]")
    z = Port("z", sp.zeros(0, 1), "", "no algebraic states")
    empty = sp.zeros(0, 1)

    def spec(name, inputs, outputs, description, **kw):
        return FunctionSpec(f"{v}_{name}", tuple(inputs), tuple(outputs), description, **kw)

    functions = (
        spec("forward_dynamics", [eta, nu, tau, p],
             [eta_dot, Port("nu_dot", nu_dot_sym, "m/s^2, m/s^2, m/s^2, rad/s^2, rad/s^2, rad/s^2",
                            "M^-1 (tau - C nu - D nu - g)")],
             "body-frame dynamics, paper eq. 1", lets=(solve_nu_dot,), forward=True),
        spec("plant_dae", [t, x, z, p_dae, Port("u", tau_sym, TAU_UNITS, "tau, piecewise constant")],
             [Port("ode", sp.Matrix.vstack(plant.eta_dot, nu_dot_sym), "d/dt of x",
                   "[J nu; M^-1 (tau - C nu - D nu - g)]"),
              Port("alg", empty, "", ""), Port("quad", empty, "", ""), Port("zero", empty, "", "")],
             "open-loop plant in CasADi's DAE signature, for CVODES", lets=(nu_dot_dae,),
             jacobian=True, dae=True),
        *_matrix_specs(v, plant_body, plant, model, reg, eta, nu, p, p_model),
    )
    return Bundle(
        name=model_bundle_name(vehicle.name), functions=functions,
        parameter_vectors={"p": parameter_table(plant_body), "p_model": parameter_table(model_body)},
        structure=model_structure(vehicle), metadata={"prefix": v},
    )
