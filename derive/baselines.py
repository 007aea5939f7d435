"""Baseline controllers, declared like the paper's laws, to measure what the paper's terms buy.

Over the same :class:`~auvrac.derive.controllers.Signals` (so they are generated,
simulated and exported by the same machinery), with the same error metrics
S = e_dot + e and S_r = eta_des_ddot + e_dot:

- ``computed_torque``: feedback linearisation with the nominal model,
  tau_eta = K S + M0 S_r + H0 + zeta Theta_hat, Theta_hat held at its initial
  value (the nominal one): no adaptation, no robust term;
- ``slotine_li``: the adaptive law of Slotine and Li (1987) in this notation,
  the same tau_eta with Theta_hat_dot = Gamma zeta^T S (paper eq. 9) and no
  alpha_hat, beta_hat terms;
- ``slotine_li`` with ``robust=True``: plus the Theorem 2 robust term
  beta_hat^2 S / (||S|| beta_hat + c(t)), beta_hat_dot = gamma_b ||S||;
- ``pd_gravity``: PD in the earth frame with gravity compensation,
  tau_eta = K (e + e_dot) + g_eta(eta) with the nominal model's restoring
  forces (Fossen 2021, sec. 12.2.5), the same K as the paper's laws;
- ``lqr``: tau_eta = K_lin [e; e_dot] + g_eta(eta), K_lin the LQR gain of the
  gravity-compensated model linearised at the set-point (computed at run time,
  :mod:`auvrac.runtime.linearize`).

They carry no claim of their own: ``auvrac verify`` checks them against the
Theorem 1 or Theorem 2 bound, which they do not meet (no term for M_Delta);
the certificate says which obligation fails, and the simulation shows what
that costs.
"""

from __future__ import annotations

import sympy as sp

from .controllers import ControllerLaw, Signals, norm

__all__ = ["computed_torque", "slotine_li", "pd_gravity", "lqr"]


def _base(sig: Signals):
    S = sig.e_dot + sig.e
    S_r = sig.eta_des_ddot + sig.e_dot
    tau_a = sig.zeta * sig.Theta_hat
    return S, S_r, tau_a, sig.K * S + sig.M0 * S_r + sig.H0 + tau_a


def computed_torque(sig: Signals, errata: tuple[str, ...] = ()) -> ControllerLaw:
    """Computed torque with the nominal model: tau_eta = K S + M0 S_r + H0 + zeta Theta_hat, Theta_hat fixed.

    Parameters
    ----------
    sig : Signals
    errata : tuple of str
        Must be empty (the paper's errata do not concern it).
    """
    if errata:
        raise ValueError("the baselines have no printed errata")
    S, S_r, tau_a, tau_eta = _base(sig)
    return ControllerLaw("computed-torque", "computed torque (feedback linearisation), nominal model", sig, S, S_r,
                         sp.S.Zero, tau_a, sp.zeros(sig.n, 1), tau_eta, sp.zeros(sig.p, 1), sp.S.Zero, sp.S.Zero,
                         False)


def slotine_li(sig: Signals, errata: tuple[str, ...] = (), robust: bool = False) -> ControllerLaw:
    """Slotine-Li adaptive control, optionally with the Theorem 2 robust term.

    Parameters
    ----------
    sig : Signals
    errata : tuple of str
        Must be empty.
    robust : bool
        Add beta_hat^2 S / (||S|| beta_hat + c(t)) with beta_hat_dot = gamma_b ||S||.
    """
    if errata:
        raise ValueError("the baselines have no printed errata")
    S, S_r, tau_a, tau_eta = _base(sig)
    Theta_hat_dot = sig.Gamma * sig.zeta.T * S
    if not robust:
        return ControllerLaw("slotine-li", "Slotine-Li adaptive control", sig, S, S_r, sp.S.Zero, tau_a,
                             sp.zeros(sig.n, 1), tau_eta, Theta_hat_dot, sp.S.Zero, sp.S.Zero, False)
    c = sig.delta * sp.exp(-sig.sigma * sig.t)
    nS = norm(S)
    robust_term = sig.beta_hat**2 * S / (nS * sig.beta_hat + c)
    return ControllerLaw("slotine-li-robust", "Slotine-Li adaptive control with the Theorem 2 robust term", sig, S,
                         S_r, c, tau_a + robust_term, sp.zeros(sig.n, 1), tau_eta + robust_term, Theta_hat_dot,
                         sp.S.Zero, sig.gamma_b * nS, True)


def _fixed(name: str, description: str, sig: Signals, tau_eta: sp.Matrix, errata: tuple[str, ...]) -> ControllerLaw:
    """A law without adaptation (Theta_hat held at its initial value, no alpha_hat, beta_hat)."""
    if errata:
        raise ValueError("the baselines have no printed errata")
    S = sig.e_dot + sig.e
    return ControllerLaw(name, description, sig, S, sig.eta_des_ddot + sig.e_dot, sp.S.Zero, sp.zeros(sig.n, 1),
                         sp.zeros(sig.n, 1), tau_eta, sp.zeros(sig.p, 1), sp.S.Zero, sp.S.Zero, False)


def pd_gravity(sig: Signals, errata: tuple[str, ...] = ()) -> ControllerLaw:
    """PD with gravity compensation in the earth frame: tau_eta = K (e + e_dot) + g_eta(eta).

    Parameters
    ----------
    sig : Signals
    errata : tuple of str
        Must be empty.
    """
    return _fixed("pd-gravity", "PD with gravity compensation (earth frame)", sig,
                  sig.K * (sig.e + sig.e_dot) + sig.g_eta, errata)


def lqr(sig: Signals, errata: tuple[str, ...] = ()) -> ControllerLaw:
    """LQR state feedback with gravity compensation: tau_eta = K_lin [e; e_dot] + g_eta(eta).

    Parameters
    ----------
    sig, errata : as for :func:`pd_gravity`
    """
    return _fixed("lqr", "LQR on the linearised model, with gravity compensation", sig,
                  sig.K_lin * sp.Matrix.vstack(sig.e, sig.e_dot) + sig.g_eta, errata)
