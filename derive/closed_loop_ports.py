"""The closed loop's output ports: the signals, the allocation, the diagnostics, the Lyapunov function.

What :func:`~auvrac.derive.closed_loop.closed_loop_bundle` exports besides its
right-hand side: the run's signals at an output time (``{bundle}_outputs``), the
true inertia, lumped uncertainty and accelerations (``{bundle}_diagnostics``),
and V with the claimed bound over the run's truths (``{bundle}_lyapunov``), so
that the along-run check of the integrated inequality tests what was proved.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from .claims import PlantSymbols, claimed_bound, lyapunov_function
from .controllers import ControllerLaw, Signals
from .environment import Current
from .functions import Let, Port
from .guidance import Guidance
from .layout_builder import matrix_symbols
from .model import BodyModel, EarthModel
from .model_functions import ETA_UNITS, TAU_UNITS
from .reference import Reference

__all__ = ["RATES", "ACCELERATIONS", "col", "sym", "output_ports", "guidance_ports", "allocation_ports",
           "diagnostic_ports", "true_inertia", "lyapunov_ports"]

RATES = "m/s, m/s, m/s, rad/s, rad/s, rad/s"
ACCELERATIONS = "m/s^2, m/s^2, m/s^2, rad/s^2, rad/s^2, rad/s^2"


def col(name: str, k: int, **assumptions) -> sp.Matrix:
    """A column of k real symbols ``name[i]`` (with extra assumptions).

    Parameters
    ----------
    name : str
    k : int
    """
    return sp.Matrix([sp.Symbol(f"{name}[{i}]", real=True, **assumptions) for i in range(k)])


def sym(name: str, **assumptions) -> sp.Symbol:
    """A real symbol called ``name`` (a parameter block's entry).

    Parameters
    ----------
    name : str
    """
    return sp.Symbol(name, real=True, **assumptions)


def output_ports(law: ControllerLaw, ref: Reference, cur: Current, bind: Callable, tau_plant: sp.Matrix,
                 tau_sym: sp.Matrix, tau_eta_sym: sp.Matrix, d_sym: sp.Matrix, actuators: object | None) -> tuple:
    """The outputs a run records: forces, errors, reference, disturbance, current, the law's weights.

    Parameters
    ----------
    law : ControllerLaw
    ref : Reference
    cur : Current
    bind : Callable
    tau_plant : sp.Matrix
    tau_sym : sp.Matrix
    tau_eta_sym : sp.Matrix
    d_sym : sp.Matrix
    actuators : object | None
    """
    sig = law.sig
    w_beta = law.dead_zone_beta if law.dead_zone_beta is not None else sp.S.One
    w_alpha = law.dead_zone_alpha if law.dead_zone_alpha is not None else sp.S.One
    return (
        Port("tau", tau_plant, TAU_UNITS, "body-frame force on the plant (achieved by the actuators)"),
        Port("tau_cmd", tau_sym, TAU_UNITS, "body-frame force the law commands, J^T tau_eta"),
        Port("tau_eta", tau_eta_sym, TAU_UNITS + " (earth frame)", "paper eq. 6"),
        Port("e", sig.e, ETA_UNITS, "eta_des - eta, yaw wrapped into (-pi, pi]"),
        Port("e_dot", sig.e_dot, RATES, "eta_des_dot - eta_dot"),
        Port("S", law.S, RATES, "e_dot + e"),
        Port("S_r", law.S_r, ACCELERATIONS, "eta_des_ddot + e_dot"),
        Port("eta_des", ref.eta_des, ETA_UNITS, "desired trajectory"),
        Port("eta_des_dot", ref.eta_des_dot, RATES, "its rate"),
        Port("eta_des_ddot", ref.eta_des_ddot, ACCELERATIONS, "its acceleration"),
        Port("d", d_sym, TAU_UNITS, "earth-frame disturbance acting"),
        Port("v_c", cur.v_c, "m/s", "current, NED"),
        Port("w_alpha", sp.Matrix([bind(w_alpha)]), "-", "dead-zone weight on alpha_hat_dot (1: none)"),
        Port("w_beta", sp.Matrix([bind(w_beta)]), "-", "dead-zone weight on beta_hat_dot (1: none)"),
        Port("c", sp.Matrix([bind(law.c)]), "W", "c(t)"),
    ) + (() if actuators is None else (
        Port("thrust", actuators.force, "N (N m for moment axes)", "actuator forces acting"),
        Port("B", actuators.B, "m and -", "allocation matrix, tau = B f"),
    ))


def guidance_ports(guide: Guidance, cur: Current, tau_fluid: sp.Matrix) -> tuple:
    """The guidance's signals (derive/guidance.py) and the fluid's: waves, elevation, force.

    Parameters
    ----------
    guide : Guidance
    cur : Current
    tau_fluid : sp.Matrix
    """
    return (
        Port("cross_track", sp.Matrix([guide.cross]), "m", "cross-track error e on the leg (> 0: right of it)"),
        Port("along_track", sp.Matrix([guide.along]), "m", "the vehicle's distance along the leg"),
        Port("along_error", sp.Matrix([guide.along_error]), "m", "the along-path point's distance ahead"),
        Port("psi_los", sp.Matrix([guide.heading]), "rad", "the (I)LOS heading"),
        Port("v_w", cur.v_w, "m/s", "the waves' orbital velocity at the vehicle, NED"),
        Port("elevation", sp.Matrix([cur.elevation]), "m", "surface elevation above the vehicle (up)"),
        Port("tau_fluid", tau_fluid, TAU_UNITS, "the fluid's force on the body: M_A nu_c_dot + "
             "Froude-Krylov - C_A(nu_r) nu_r - D(nu_r) nu_r"),
    )


def allocation_ports(allocation: object, command: sp.Matrix, sat: sp.Expr) -> tuple:
    """The outputs of the allocation: the commands, which actuators are at a limit, attainability.

    Parameters
    ----------
    allocation : object
    command : sp.Matrix
    sat : sp.Expr
    """
    return (
        Port("command", command, "N (N m for moment axes)", "actuator commands (allocated, or held)"),
        Port("saturated", allocation.saturated, "-", "1 for an actuator whose command is at a limit"),
        Port("attainable", sp.Matrix([1 - sat]), "-", "1 where the actuators meet the commanded force"),
        Port("allocation_residual", sp.Matrix([allocation.residual]), "- (scaled)",
             "optimality residual of the in-loop allocation (0 at its solution)"),
    )


def diagnostic_ports(sig: Signals, eta_dd: sp.Matrix, nu_dot_sym: sp.Matrix, M_eta_true: sp.Matrix,
                     M_eta_dot_true: sp.Matrix, Delta: sp.Matrix) -> tuple:
    """The diagnostic outputs: accelerations, the true M_eta and its rate, Delta (eq. 21), zeta.

    Parameters
    ----------
    sig : Signals
    eta_dd : sp.Matrix
    nu_dot_sym : sp.Matrix
    M_eta_true : sp.Matrix
    M_eta_dot_true : sp.Matrix
    Delta : sp.Matrix
    """
    return (
        Port("eta_dd", eta_dd, ACCELERATIONS, "earth-frame acceleration"),
        Port("nu_dot", nu_dot_sym, ACCELERATIONS, "body acceleration"),
        Port("M_eta", M_eta_true, "mixed", "true M_eta = J^-T M J^-1"),
        Port("M_eta_dot", M_eta_dot_true, "mixed", "its rate along the motion"),
        Port("Delta", Delta, TAU_UNITS, "lumped uncertainty H_Delta - d (eq. 21); d = -Delta in eq. 5"),
        Port("zeta", sig.zeta, "per unit of Theta_p", "regressor"),
    )


def true_inertia(plant_b: BodyModel, plant: EarthModel, M_plant: sp.Matrix, eta_dot: sp.Matrix,
                 nu_dot: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """The plant's M_eta = J^-T M J^-1 in the earth frame, its rate along the motion, and eta_dd.

    Parameters
    ----------
    plant_b : BodyModel
    plant : EarthModel
    M_plant : sp.Matrix
    eta_dot : sp.Matrix
    nu_dot : sp.Matrix
    """
    J_inv, eta, nu = plant_b.J_inv, plant_b.eta, plant_b.nu
    M_eta_true = J_inv.T * M_plant * J_inv
    J_inv_dot = sp.zeros(6, 6)
    for k in (3, 4, 5):
        J_inv_dot += J_inv.diff(eta[k]) * eta_dot[k]
    M_eta_dot_true = J_inv_dot.T * M_plant * J_inv + J_inv.T * M_plant * J_inv_dot
    return M_eta_true, M_eta_dot_true, plant_b.J * nu_dot + plant.J_dot * nu


def lyapunov_ports(law: ControllerLaw, lets: tuple, bind: Callable, theta_true: sp.Matrix, eta_dd: sp.Matrix,
                    M_eta_true: sp.Matrix, M_eta_dot_true: sp.Matrix, Delta: sp.Matrix, alpha: sp.Symbol,
                    beta: sp.Symbol) -> tuple[tuple, tuple]:
    """V, the claimed bound and its terms, over the run's truths (the ports of ``{bundle}_lyapunov``).

    Parameters
    ----------
    law : ControllerLaw
    lets : tuple
    bind : Callable
    theta_true : sp.Matrix
    eta_dd : sp.Matrix
    M_eta_true : sp.Matrix
    M_eta_dot_true : sp.Matrix
    Delta : sp.Matrix
    alpha : sp.Symbol
    beta : sp.Symbol
    """
    sig = law.sig
    # Lyapunov function and claimed bound: the claim's plant symbols are the run's truths.
    M_Delta_sym = matrix_symbols("M_Delta", 6, 6)
    M_Delta_dot_sym = matrix_symbols("M_Delta_dot", 6, 6)
    Delta_sym = col("Delta", 6)
    y_sym = col("Gamma_inv_theta_tilde", sig.p)
    psym = PlantSymbols(M_Delta=M_Delta_sym, M_Delta_dot=M_Delta_dot_sym, Theta=theta_true, d=-Delta_sym,
                        Delta=Delta_sym, eta_dd=eta_dd, alpha1=alpha, alpha2=alpha, alpha=alpha, beta=beta)
    lyapunov_lets = lets + (
        Let(M_Delta_sym.reshape(36, 1), value=(M_eta_true - sig.M0).reshape(36, 1)),
        Let(M_Delta_dot_sym.reshape(36, 1), value=M_eta_dot_true.reshape(36, 1)),
        Let(Delta_sym, value=Delta),
        Let(y_sym, solve=(sig.Gamma, theta_true - sig.Theta_hat)),
    )
    claim = claimed_bound(law, psym, with_user_terms=False)
    V = lyapunov_function(law, psym, Gamma_inv_Theta_tilde=y_sym)
    lyapunov = (
        Port("V", sp.Matrix([bind(V)]), "J", "V (eq. 11), or U = V + beta_tilde^2/(2 gamma_b) (eq. 24)"),
        Port("bound", sp.Matrix([bind(claim.bound)]), "W", "the claimed bound on its rate: " + claim.text),
        Port("dissipation", sp.Matrix([bind(claim.dissipation)]), "W", "its dissipation term (>= 0)"),
        Port("supply", sp.Matrix([bind(claim.supply)]), "W", "its supply term"),
        Port("extra", sp.Matrix([bind(claim.extra)]), "W", "its dead-zone terms"),
    )
    lyapunov_lets = tuple(let.with_operands(lambda m: m.applyfunc(bind)) for let in lyapunov_lets)
    return lyapunov, lyapunov_lets


