"""The control law alone, for export to a vehicle's computer: its functions and their layouts.

Two functions, over the vehicle's nominal (controller) model, from the same
declaration the verifier certifies (:func:`~auvrac.derive.controllers.declare`)
and with the parameter blocks of the closed loop
(:func:`~auvrac.derive.closed_loop.law_parameters`), so the exported law reads
the numbers the simulated one reads, by the same names:

- ``{prefix}_law_eval(t, eta, nu, eta_des, eta_des_dot, eta_des_ddot, theta_hat,
  alpha_hat, beta_hat, sat, p)``: tau (body frame, tau = J^T tau_eta), tau_eta
  (paper eq. 6), and the rates of the estimates Theta_hat, alpha_hat, beta_hat
  (eq. 9, 10, 23, 29);
- ``{prefix}_filter_eval(x, setpoint, p_ref)``: the third-order reference
  filter (Fossen 2021 eq. 12.12): eta_des and its two derivatives, and the
  state's rate, for a user who generates the reference from set-points.

The C around them (state, step, discretisation) is written by
:mod:`auvrac.app.export.package`.
"""

from __future__ import annotations

import hashlib

import sympy as sp

from auvrac.core.bundle_names import c_name
from auvrac.core.laws import law_info
from auvrac.core.vehicle import Vehicle

from .closed_loop_ports import ACCELERATIONS, RATES
from .functions import Bundle, FunctionSpec, Port
from .law_signals import controller_law, law_lets, law_parameters
from .layout_builder import LayoutBuilder
from .model_functions import ETA_UNITS, NU_UNITS, TAU_UNITS
from .reference import reference

__all__ = ["law_bundle", "export_prefix"]



def export_prefix(vehicle_name: str, law: str) -> str:
    """Default C prefix of an exported law (``nps_auv2_remark5``).

    Parameters
    ----------
    vehicle_name : str
        e.g. ``nps-auv2``
    law : str
        e.g. ``remark5``
    """
    return f"{c_name(vehicle_name)}_{c_name(law)}"


def _col(name: str, k: int) -> sp.Matrix:
    return sp.Matrix([sp.Symbol(f"{name}[{i}]", real=True) for i in range(k)])


def _filter_function(prefix: str) -> tuple[LayoutBuilder, FunctionSpec]:
    """The third-order reference filter alone (Fossen 2021 eq. 12.12), and its parameter layout."""
    p_ref = LayoutBuilder("p_ref")
    omega = p_ref.add("omega", _col("ref.omega", 6), "rad/s", "reference filter bandwidth per axis")
    zeta = p_ref.add("zeta", _col("ref.zeta", 6), "-", "reference filter damping ratio per axis")
    x_f, x_f_dot, x_f_ddot = _col("x_f", 6), _col("x_f_dot", 6), _col("x_f_ddot", 6)
    setpoint = _col("setpoint", 6)
    none = sp.zeros(6, 0)
    ref = reference(sp.Symbol("t", real=True), x_f, x_f_dot, x_f_ddot, setpoint, omega, zeta, none, none, none)
    filter_state = sp.Matrix.vstack(x_f, x_f_dot, x_f_ddot)
    ref_fn = FunctionSpec(
        f"{prefix}_filter_eval",
        (Port("x", filter_state, "m, rad and their first two rates", "filter state [x_f; x_f_dot; x_f_ddot]"),
         Port("setpoint", setpoint, ETA_UNITS, "set-point"),
         Port("p_ref", p_ref.column(), "see layouts.p_ref", "filter parameters")),
        (Port("x_dot", sp.Matrix.vstack(x_f_dot, x_f_ddot, ref.x_f_dddot), "per s", "the filter state's rate"),
         Port("eta_des", ref.eta_des, ETA_UNITS, "desired trajectory"),
         Port("eta_des_dot", ref.eta_des_dot, RATES, "its rate"),
         Port("eta_des_ddot", ref.eta_des_ddot, ACCELERATIONS, "its acceleration")),
        "third-order reference filter (Fossen 2021 eq. 12.12)")
    return p_ref, ref_fn


def law_bundle(vehicle: Vehicle, law_name: str, prefix: str | None = None) -> Bundle:
    """The exported law of ``vehicle`` under ``law_name``.

    Parameters
    ----------
    vehicle : Vehicle
    law_name : str
        A registered law (:mod:`auvrac.core.laws`).
    prefix : str, optional
        C prefix of the functions (default :func:`export_prefix`).

    Returns
    -------
    Bundle
        Functions ``{prefix}_law_eval`` and ``{prefix}_filter_eval``; layouts ``p``
        (the law's parameters) and ``p_ref`` (the filter's).
    """
    info = law_info(law_name)
    prefix = prefix or export_prefix(vehicle.name, law_name)
    model_b, model, reg, sig0, law = controller_law(vehicle, law_name)
    sig = law.sig
    p = LayoutBuilder("p")
    own, binding, kappa_g = law_parameters(p, model_b, law)
    bind = lambda e: e.xreplace(binding)  # noqa: E731

    eta, nu = model_b.eta, model_b.nu
    eta_des, eta_des_dot, eta_des_ddot = _col("eta_des", 6), _col("eta_des_dot", 6), _col("eta_des_ddot", 6)
    tau_eta = _col("tau_eta", 6)
    lets, _ = law_lets(law, reg, model.g_eta, own, kappa_g, eta, model_b.J * nu, eta_des, eta_des_dot, eta_des_ddot,
                       tau_eta, bind)
    inputs = (
        Port("t", sp.Matrix([sig.t]), "s", "time since the controller started (c(t) = delta exp(-sigma t))"),
        Port("eta", eta, ETA_UNITS, "position (NED) and Euler angles (zyx), from the navigation filter"),
        Port("nu", nu, NU_UNITS, "body-fixed velocities, from the navigation filter"),
        Port("eta_des", eta_des, ETA_UNITS, "desired position and attitude"),
        Port("eta_des_dot", eta_des_dot, RATES, "its rate"),
        Port("eta_des_ddot", eta_des_ddot, ACCELERATIONS, "its acceleration"),
        Port("theta_hat", sig.Theta_hat, "SI of each parameter", "estimates of Theta_p"),
        Port("alpha_hat", sp.Matrix([sig.alpha_hat]), "N m", "estimate of alpha"),
        Port("beta_hat", sp.Matrix([sig.beta_hat]), "N", "estimate of beta"),
        Port("sat", sp.Matrix([sig.sat]), "-", "1 while the actuators cannot produce the command (anti-windup laws)"),
        Port("p", p.column(), "see layouts.p", "the law's parameters"),
    )
    outputs = (
        Port("tau", model_b.J.T * tau_eta, TAU_UNITS, "body-frame force and moment to command, J^T tau_eta"),
        Port("tau_eta", tau_eta, TAU_UNITS + " (earth frame)", "paper eq. 6"),
        Port("theta_hat_dot", law.Theta_hat_dot.applyfunc(bind), "SI/s", "rate of Theta_hat"),
        Port("alpha_hat_dot", sp.Matrix([bind(law.alpha_hat_dot)]), "N m/s", "rate of alpha_hat (>= 0)"),
        Port("beta_hat_dot", sp.Matrix([bind(law.beta_hat_dot) if law.uses_beta else sp.S.Zero]), "N/s",
             "rate of beta_hat (>= 0; 0 without it)"),
    )
    law_fn = FunctionSpec(f"{prefix}_law_eval", inputs, outputs, f"{info.description}: the control law", lets=lets)

    p_ref, ref_fn = _filter_function(prefix)
    metadata = {"prefix": prefix, "law": {"name": law_name, "description": info.description,
                                          "uses_beta": law.uses_beta, "adapted": [q.name for q in reg.adapted],
                                          "gains": list(info.gains), "saturation_aware": law.saturation_aware,
                                          "c_floor": law.c_floor is not None},
                "model_units": {q.name: q.unit for q in model_b.parameters}}
    declaration = (law.tau_eta, law.Theta_hat_dot, law.alpha_hat_dot, law.beta_hat_dot, law.dead_zone_alpha,
                   law.dead_zone_beta)
    metadata["law"]["declaration_sha256"] = hashlib.sha256(sp.srepr(declaration).encode()).hexdigest()
    structure = {"kind": "exported law", "vehicle": vehicle.name, "law": law_name,
                 "coefficients": list(vehicle.controller.coefficients), "adapted": [q.name for q in reg.adapted]}
    return Bundle(name=prefix, functions=(law_fn, ref_fn), layouts={"p": p.layout(), "p_ref": p_ref.layout()},
                  structure=structure, metadata=metadata, single_file=True)
