"""The law bound to a vehicle: its declaration over the nominal model, its parameter blocks, its signals.

Shared by the closed loop (:mod:`~auvrac.derive.closed_loop`) and the exported
law (:mod:`~auvrac.derive.exported_law`), so that both evaluate the law the
verifier certifies on the same signals, reading the same parameter blocks by
the same names:

- :func:`controller_law`: the controller's nominal model and the law declared over it;
- :func:`law_parameters`: the blocks of p the law reads (the nominal model, M0, K, Gamma,
  the scalar gains, kappa_g, the projection box);
- :func:`law_lets`: the signals the law reads (zeta, H0, e with the heading the short way,
  e_dot, the reference) as lets over the model, and tau_eta (paper eq. 6).
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from auvrac.core.laws import GAINS
from auvrac.core.vehicle import Vehicle

from .angles import angle_error
from .closed_loop_ports import col as _col
from .closed_loop_ports import sym as _sym
from .controllers import ControllerLaw, declare, signals
from .functions import Let
from .layout_builder import LayoutBuilder, matrix_symbols, symmetric_symbols
from .model import BodyModel, body_model, earth_model
from .regressor import Regressor, regressor

__all__ = ["controller_law", "law_parameters", "law_lets"]


def controller_law(vehicle: Vehicle, law_name: str) -> tuple:
    """The controller's model of ``vehicle`` and the law declared over it.

    Parameters
    ----------
    vehicle : Vehicle
    law_name : str

    Returns
    -------
    model_b : BodyModel
        The controller's (nominal) model in the body frame.
    model : EarthModel
        The same in the earth frame (M_eta, C_eta, D_eta, g_eta).
    reg : Regressor
        zeta over the vehicle's adapted parameters.
    sig0 : Signals
        The abstract signals the law is declared over (n = 6, p = the adapted count).
    law : ControllerLaw
    """
    model_b = body_model(vehicle, "controller")
    model = earth_model(model_b)
    reg = regressor(model, vehicle.controller.adapted)
    sig0 = signals(6, len(reg.adapted))
    return model_b, model, reg, sig0, declare(law_name, sig0)


def law_parameters(p: LayoutBuilder, model_b: BodyModel, law: ControllerLaw) -> tuple[dict, dict, sp.Symbol]:
    """The parameter blocks the law reads: the nominal model's vector, M0, K, Gamma, gains, kappa_g.

    Shared by the closed loop and the exported law (:mod:`~auvrac.derive.exported_law`), so that
    both read the same blocks by the same names.

    Parameters
    ----------
    p : LayoutBuilder
        The parameter vector the blocks are appended to.
    model_b : BodyModel
        The controller's nominal model (body frame).
    law : ControllerLaw
        The declared law (its signals give the size of Gamma).

    Returns
    -------
    own : dict
        The model's parameter symbols to their ``model.*`` block symbols.
    binding : dict
        The law's gain symbols (K, M0, Gamma, the scalar gains, the projection box) to
        the parameter blocks' symbols.
    kappa_g : Symbol
    """
    sig = law.sig
    own = {q.symbol: _sym(f"model.{q.name}") for q in model_b.parameters}
    p.add("model", sp.Matrix([own[q.symbol] for q in model_b.parameters]), "see elements",
          "the controller's nominal model's parameter vector (model bundle's p_model)",
          elements=[q.name for q in model_b.parameters])
    # The law's matrix gains become symmetric parameter blocks; its symbols are replaced.
    M0 = symmetric_symbols("M0", 6)
    K = symmetric_symbols("K", 6)
    Gamma = symmetric_symbols("Gamma", sig.p)
    p.add("M0", M0, "kg, kg m, kg m^2", "nominal M0 = M_eta of the model at an attitude", packing="symmetric")
    p.add("K", K, "N/m, N m/rad (on S)", "gain K = K^T > 0", packing="symmetric")
    p.add("Gamma", Gamma, "per parameter", "adaptation gain Gamma = Gamma^T > 0", packing="symmetric")
    gains = {}
    for g in GAINS:
        gains[g.signal] = p.add(f"gain.{g.key}", sp.Matrix([_sym(f"gain.{g.key}")]), g.unit, g.description)[0]
    kappa_g = p.add("kappa_g", sp.Matrix([_sym("kappa_g")]), "-", "1: the model's g_eta is in H0; 0: in d")[0]
    center = p.add("proj.center", _col("proj.center", sig.p), "SI of each parameter",
                   "centre of the box the projection keeps Theta_hat in (laws with projection)")
    radius = p.add("proj.radius", _col("proj.radius", sig.p), "SI of each parameter", "its half-widths (> 0)")
    binding = {sig.K[i, j]: K[i, j] for i in range(sig.n) for j in range(sig.n)}
    if law.reads(sig.K_lin):          # only the laws that read it have the block
        K_lin = matrix_symbols("K_lin", sig.n, 2 * sig.n)
        p.add("K_lin", K_lin, "N/m, N m/rad; N s/m, N m s/rad", "state feedback gain on [e; e_dot] (LQR)",
              packing="matrix")
        binding |= {sig.K_lin[i, j]: K_lin[i, j] for i in range(sig.n) for j in range(2 * sig.n)}
    binding |= {sig.M0[i, j]: M0[i, j] for i in range(sig.n) for j in range(sig.n)}
    binding |= {sig.Gamma[i, j]: Gamma[i, j] for i in range(sig.p) for j in range(sig.p)}
    binding |= {getattr(sig, name): value for name, value in gains.items()}
    binding |= {sig.theta_c[i]: center[i] for i in range(sig.p)} | {sig.theta_r[i]: radius[i] for i in range(sig.p)}
    return own, binding, kappa_g


def law_lets(law: ControllerLaw, reg: Regressor, g_eta: sp.Matrix, own: dict, kappa_g: sp.Symbol, eta: sp.Matrix,
             eta_dot: sp.Matrix, eta_des: sp.Matrix, eta_des_dot: sp.Matrix, eta_des_ddot: sp.Matrix,
             tau_eta: sp.Matrix, bind: Callable) -> tuple[tuple, sp.Matrix]:
    """The signals the law reads, as lets over the vehicle's model, and tau_eta (paper eq. 6).

    Shared by the closed loop and the exported law, so both evaluate the law on the same signals.

    Parameters
    ----------
    law : ControllerLaw
    reg : Regressor
        The controller model's H0 and zeta.
    g_eta : Matrix (6, 1)
        The controller model's restoring forces, in H0 when kappa_g = 1.
    own : dict
        Model parameter symbols to their ``model.*`` blocks (:func:`law_parameters`).
    kappa_g : Symbol
    eta, eta_dot : Matrix (6, 1)
        Measured position and attitude (m, rad), and their rate.
    eta_des, eta_des_dot, eta_des_ddot : Matrix (6, 1)
        The reference and its derivatives.
    tau_eta : Matrix (6, 1)
        The symbols tau_eta is bound to.
    bind : callable
        Replaces the law's gain symbols by the parameter blocks' (:func:`law_parameters`).

    Returns
    -------
    lets : tuple of Let
    H0 : Matrix (6, 1)
        H0 over the model's parameter blocks.
    """
    sig = law.sig
    H0 = (reg.H0 + kappa_g * g_eta).xreplace(own)
    gravity = (Let(sig.g_eta, value=g_eta.xreplace(own)),) if law.reads(sig.g_eta) else ()
    lets = gravity + (
        Let(sig.zeta.reshape(6 * sig.p, 1), value=reg.zeta.xreplace(own).reshape(6 * sig.p, 1)),
        Let(sig.H0, value=H0),
        Let(sig.e, value=angle_error(eta_des, eta)),                     # the heading the short way
        Let(sig.e_dot, value=eta_des_dot - eta_dot),
        Let(sig.eta_des_dot, value=eta_des_dot),
        Let(sig.eta_des_ddot, value=eta_des_ddot),
        Let(tau_eta, value=law.tau_eta.applyfunc(bind)),                 # paper eq. 6
    )
    return lets, H0


