"""The closed loop: plant + controller + adaptation + reference filter as one DAE.

State x, in order (the manifest lists it):

    eta (6), nu (6)                      plant, earth position/attitude and body velocity
    Theta_hat (p), alpha_hat, beta_hat   controller states (beta_hat constant for Theorem 1)
    eta_des, eta_des_dot, eta_des_ddot   third-order reference filter (Fossen 2021 eq. 12.12)

Piecewise-constant input u: d_eta (6, earth frame, paper eq. 2) and the
reference set-point r (6). Parameters p: the plant's vector, the plant's
M^-1 (it carries the unstructured inertia perturbation and avoids a symbolic
solve), the controller model's vector, M0, K, Gamma (upper triangles, row by
row), the scalar gains, kappa_g (1: g_eta in H0), a time offset, the current
and the reference filter's bandwidths and damping ratios.

Plant with a constant irrotational current v_c (NED), Fossen 2021 eq. 10.x:

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g
        = tau + J^T d_eta,   nu_r = nu - [R^T v_c; 0],  nu_c_dot = [-S(w) R^T v_c; 0]
"""

from __future__ import annotations

import sympy as sp

from auvrac.bundles import closed_loop_bundle_name, closed_loop_structure
from auvrac.vehicle import Vehicle

from .controllers import ControllerLaw, declare, signals
from .functions import Bundle, FunctionSpec, Let, Port
from .kinematics import Smtrx
from .model import body_model, earth_model
from .model_functions import ETA_UNITS, NU_UNITS, TAU_UNITS, parameter_table
from .regressor import regressor

__all__ = ["closed_loop_bundle", "upper", "SCALAR_GAINS"]

#: Scalar parameters of the closed loop after the matrices, in order; in the parameter
#: table they are named ``gain.<name>`` (the plant has a ``rho`` of its own: water density).
SCALAR_GAINS = ("gamma_a", "gamma_b", "rho", "delta", "sigma", "epsilon", "width", "kappa_g",
                "t_offset")


def upper(M: sp.Matrix) -> list[sp.Expr]:
    """Upper-triangle entries of a symmetric matrix, row by row."""
    n = M.shape[0]
    return [M[i, j] for i in range(n) for j in range(i, n)]


def _table(names, unit, description):
    return [{"name": n, "unit": unit, "description": description} for n in names]


def closed_loop_bundle(vehicle: Vehicle, law_name: str) -> Bundle:
    """Generate-ready closed loop of ``vehicle`` under the declared law ``law_name``.

    Parameters
    ----------
    vehicle : Vehicle
    law_name : str
        ``theorem1``, ``theorem2``, ``remark5``, ``theorem2-alpha-dz``, ``remark5-alpha-dz``.

    Returns
    -------
    Bundle
        ``{bundle}_dae`` (CVODES right-hand side with its Jacobian) and
        ``{bundle}_outputs`` (forces, errors and what V needs, per output time).
    """
    plant_b = body_model(vehicle, "plant")
    plant = earth_model(plant_b)
    model_b = body_model(vehicle, "controller")
    model = earth_model(model_b)
    reg = regressor(model, vehicle.controller.adapted)
    p = len(reg.adapted)
    sig = signals(6, p)
    law: ControllerLaw = declare(law_name, sig)
    name = closed_loop_bundle_name(vehicle.name, law_name)

    eta, nu = plant_b.eta, plant_b.nu
    J, J_inv = plant_b.J, plant_b.J_inv
    ref = [sp.Matrix(sp.symbols(f"{n}0:6", real=True)) for n in ("eta_des", "eta_des_dot", "eta_des_ddot")]
    x_syms = sp.Matrix.vstack(eta, nu, sig.Theta_hat, sp.Matrix([sig.alpha_hat, sig.beta_hat]), *ref)
    d_eta = sp.Matrix(sp.symbols("d_eta0:6", real=True))
    r_set = sp.Matrix(sp.symbols("r0:6", real=True))
    t_int = sp.Symbol("t_int", real=True)

    p_plant = [q.symbol for q in plant_b.parameters]
    M_inv = sp.Matrix(6, 6, sp.symbols("M_plant_inv0:36", real=True))
    # The controller's nominal values are its own parameters, distinct from the plant's.
    own = {q.symbol: sp.Symbol(f"model.{q.name}", real=True) for q in model_b.parameters}
    p_model = [own[q.symbol] for q in model_b.parameters]
    kappa_g, t_offset = sp.symbols("kappa_g t_offset", real=True)
    v_c = sp.Matrix(sp.symbols("v_c0:3", real=True))
    omega_ref = sp.Matrix(sp.symbols("omega_ref0:6", positive=True))
    zeta_ref = sp.Matrix(sp.symbols("zeta_ref0:6", positive=True))
    gains = [sig.gamma_a, sig.gamma_b, sig.rho, sig.delta, sig.sigma, sig.epsilon, sig.width,
             kappa_g, t_offset]
    p_syms = sp.Matrix(p_plant + list(M_inv) + p_model + upper(sig.M0) + upper(sig.K)
                       + upper(sig.Gamma) + gains + list(v_c) + list(omega_ref) + list(zeta_ref))

    # --- plant, body frame, with current (relative velocity) ---
    R = J[:3, :3]
    nu_c = sp.Matrix.vstack(R.T * v_c, sp.zeros(3, 1))
    nu_r_sym = sp.Matrix(sp.symbols("nu_r0:6", real=True))
    to_rel = dict(zip(nu, nu_r_sym, strict=True))
    hydro = plant_b.C_A.xreplace(to_rel) * nu_r_sym + plant_b.D.xreplace(to_rel) * nu_r_sym
    nu_c_dot = sp.Matrix.vstack(-Smtrx(nu[3:, :]) * (R.T * v_c), sp.zeros(3, 1))
    eta_dot_sym = sp.Matrix(sp.symbols("eta_dot0:6", real=True))

    # --- controller on the nominal model, measured eta, eta_dot = J nu, nu ---
    H0_total = (reg.H0 + kappa_g * model.g_eta).xreplace(own)
    zeta_model = reg.zeta.xreplace(own)
    tau_eta_sym = sp.Matrix(sp.symbols("tau_eta0:6", real=True))
    tau_sym = sp.Matrix(sp.symbols("tau0:6", real=True))
    nu_dot_sym = sp.Matrix(sp.symbols("nu_dot0:6", real=True))
    lets = (
        Let(eta_dot_sym, value=J * nu),
        Let(nu_r_sym, value=nu - nu_c),
        Let(sig.zeta.reshape(6 * p, 1), value=zeta_model.reshape(6 * p, 1)),
        Let(sig.H0, value=H0_total),
        Let(sig.e, value=ref[0] - eta),
        Let(sig.e_dot, value=ref[1] - eta_dot_sym),
        Let(sig.eta_des_dot, value=ref[1]),
        Let(sig.eta_des_ddot, value=ref[2]),
        Let(sp.Matrix([sig.t]), value=sp.Matrix([t_int + t_offset])),
        Let(tau_eta_sym, value=law.tau_eta),                   # paper eq. 6
        Let(tau_sym, value=J.T * tau_eta_sym),                 # tau = J^T tau_eta
        Let(nu_dot_sym, value=M_inv * (tau_sym + J.T * d_eta - plant_b.C_RB * nu - hydro - plant_b.g
                                       + plant_b.M_A * nu_c_dot)),
    )
    W, Z = sp.diag(*omega_ref), sp.diag(*zeta_ref)
    I6 = sp.eye(6)
    # Third-order reference filter, Fossen 2021 eq. 12.12 (per axis).
    eta_des_dddot = W**3 * (r_set - ref[0]) - (2 * Z + I6) * W * ref[2] - (2 * Z + I6) * W**2 * ref[1]
    ode = sp.Matrix.vstack(eta_dot_sym, nu_dot_sym, law.Theta_hat_dot,
                           sp.Matrix([law.alpha_hat_dot, law.beta_hat_dot if law.uses_beta else 0]),
                           ref[1], ref[2], eta_des_dddot)
    empty = sp.zeros(0, 1)
    x_units = f"{ETA_UNITS}, {NU_UNITS}, Theta_p units, -, -, {ETA_UNITS} (and rates)"
    t_port = Port("t", sp.Matrix([t_int]), "s", "integrator time (t + t_offset is the run's time)")
    x_port = Port("x", x_syms, x_units, "closed-loop state")
    p_port = Port("p", p_syms, "see parameters.p", "closed-loop parameters")
    u_port = Port("u", sp.Matrix.vstack(d_eta, r_set), f"{TAU_UNITS}, {ETA_UNITS}",
                  "earth-frame disturbance d_eta and reference set-point r")
    dae = FunctionSpec(f"{name}_dae",
                       (t_port, x_port, Port("z", empty, "", "none"), p_port, u_port),
                       (Port("ode", ode, "d/dt of x", "closed-loop right-hand side"),
                        Port("alg", empty, "", ""), Port("quad", empty, "", ""), Port("zero", empty, "", "")),
                       f"{law.description}: closed loop for CVODES", lets=lets, jacobian=True, dae=True)

    # --- outputs per output time: forces, errors, and what V and alpha, beta need ---
    theta_true = sp.Matrix(sp.symbols(f"theta_true0:{p}", real=True))
    M_plant = sp.Matrix(6, 6, sp.symbols("M_plant0:36", real=True))
    M_eta_true = J_inv.T * M_plant * J_inv
    eta_dd = J * nu_dot_sym + plant.J_dot * nu
    # Lumped uncertainty of eq. 20-21: (M0 + M_Delta) eta_dd + H0 + zeta Theta_p = tau_eta - Delta,
    # M_Delta = M_eta(true) - M0; everything the controller's model misses (unmodelled terms,
    # current, disturbance, g_eta unless in H0) is in Delta.
    Delta = tau_eta_sym - M_eta_true * eta_dd - H0_total - sig.zeta * theta_true
    p_out = Port("p_out", sp.Matrix.vstack(theta_true, M_plant.reshape(36, 1)), "Theta_p, kg...",
                 "true Theta_p and the plant's (perturbed) M, row by row")
    outputs = FunctionSpec(
        f"{name}_outputs", (t_port, x_port, p_port, u_port, p_out),
        (Port("tau", tau_sym, TAU_UNITS, "body-frame control force"),
         Port("tau_eta", tau_eta_sym, "earth frame", "paper eq. 6"),
         Port("e", sig.e, ETA_UNITS, "eta_des - eta"),
         Port("e_dot", sig.e_dot, "rates", "eta_des_dot - eta_dot"),
         Port("S", law.S, "rates", "e_dot + e"),
         Port("S_r", law.S_r, "rates", "eta_des_ddot + e_dot"),
         Port("M_eta", M_eta_true, "mixed", "true M_eta = J^-T M J^-1"),
         Port("Delta", Delta, "earth frame", "lumped uncertainty H_Delta - d (eq. 21)"),
         Port("eta_dd", eta_dd, "m/s^2, rad/s^2", "earth-frame acceleration"),
         Port("zeta", sig.zeta, "per Theta_p", "regressor"),
         Port("nu_dot", nu_dot_sym, "m/s^2, rad/s^2", "body acceleration")),
        "closed-loop signals at an output time", lets=lets)

    params = (parameter_table(plant_b)
              + _table([f"M_plant_inv[{i}][{j}]" for i in range(6) for j in range(6)], "1/kg...",
                       "plant M^-1 (perturbed), row by row")
              + [dict(e, name=f"model.{e['name']}") for e in parameter_table(model_b)]
              + _table([f"M0[{i}][{j}]" for i in range(6) for j in range(i, 6)], "kg...", "nominal M0")
              + _table([f"K[{i}][{j}]" for i in range(6) for j in range(i, 6)], "N/m...", "gain K")
              + _table([f"Gamma[{i}][{j}]" for i in range(p) for j in range(i, p)], "-", "adaptation gain")
              + _table([f"gain.{g}" for g in SCALAR_GAINS], "-", "scalar gain or option")
              + _table(["v_c[0]", "v_c[1]", "v_c[2]"], "m/s", "current, NED")
              + _table([f"omega_ref[{i}]" for i in range(6)], "rad/s", "reference bandwidth")
              + _table([f"zeta_ref[{i}]" for i in range(6)], "-", "reference damping ratio"))
    state = (["x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
             + [f"theta_hat[{q.name}]" for q in reg.adapted] + ["alpha_hat", "beta_hat"]
             + [f"{n}[{i}]" for n in ("eta_des", "eta_des_dot", "eta_des_ddot") for i in range(6)])
    return Bundle(name=name, functions=(dae, outputs),
                  parameter_vectors={"p": params, "x": _table(state, "-", "state"),
                                     "p_out": _table([f"theta_true[{q.name}]" for q in reg.adapted]
                                                     + [f"M_plant[{i}][{j}]" for i in range(6)
                                                        for j in range(6)], "-", "")},
                  structure=closed_loop_structure(vehicle, law_name))
