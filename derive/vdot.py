"""V_dot along the closed loop, for the V of :func:`~auvrac.derive.claims.lyapunov_function`.

Two derivations, which must agree (the verifier checks it at small sizes):

- :func:`vdot_chain_rule`: the chain rule over every time-varying symbol of V
  (e -> e_dot, e_dot -> eta_des_ddot - eta_dd, M_Delta -> M_Delta_dot, the
  estimates -> their declared update laws), then eta_dd eliminated with the
  plant through a multiplier lambda found and checked: V_dot is affine in
  eta_dd with coefficient row -lambda^T M_eta, and the plant gives
  M_eta eta_dd = F;
- :func:`vdot_matrix_form`: the same derivative written with matrices, for
  constant symmetric K, M0, Gamma (which the verifier checks the law's are)::

      V_dot = e^T (K + K^T) e_dot + S^T (M_eta (eta_des_ddot + e_dot) - F) + 1/2 S^T M_Delta_dot S
              - alpha_tilde alpha_hat_dot / gamma_a - Theta_tilde^T sym(Gamma^-1) Theta_hat_dot
              [- beta_tilde beta_hat_dot / gamma_b],

  sym(X) = (X + X^T)/2: a quadratic form reads only its matrix's symmetric part, so
  d/dt (e^T K e) = e^T (K + K^T) e_dot for a gain that is not symmetric (2 e^T K e_dot only
  for one that is),

  with F = tau_eta + d - H0 - zeta Theta_p (Theorem 1, eq. 5) or
  tau_eta - Delta - H0 - zeta Theta_p (Theorem 2, eq. 20-21).
"""

from __future__ import annotations

import sympy as sp

from .claims import PlantSymbols, lyapunov_function
from .controllers import ControllerLaw

__all__ = ["plant_force", "vdot_chain_rule", "vdot_matrix_form", "time_varying"]


def _dot(a, b):
    return (a.T * b)[0]


def plant_force(law: ControllerLaw, plant: PlantSymbols) -> sp.Matrix:
    """F with M_eta eta_dd = F: eq. 5 (Theorem 1) or eq. 20-21 (laws with beta_hat).

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    """
    sig = law.sig
    if law.uses_beta:
        return law.tau_eta - plant.Delta - sig.H0 - sig.zeta * plant.Theta
    return law.tau_eta + plant.d - sig.H0 - sig.zeta * plant.Theta


def time_varying(law: ControllerLaw, plant: PlantSymbols) -> set:
    """Every symbol that changes along a run (signals, estimates, time, the plant's signals).

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    """
    sig = law.sig
    out = {sig.t, sig.alpha_hat, sig.beta_hat, sig.sat}
    for m in (sig.e, sig.e_dot, sig.eta_des_dot, sig.eta_des_ddot, sig.zeta, sig.H0, sig.g_eta, sig.Theta_hat,
              plant.M_Delta, plant.M_Delta_dot, plant.d, plant.Delta, plant.eta_dd):
        out |= set(m)
    return out


def _sym(X: sp.Matrix) -> sp.Matrix:
    """The symmetric part (X + X^T)/2 (X itself when it is symmetric entry by entry)."""
    return X if X == X.T else (X + X.T) / 2


def _gamma_inverse(G: sp.Matrix) -> sp.Matrix:
    return G.adjugate() / G.det()


def vdot_matrix_form(law: ControllerLaw, plant: PlantSymbols, Gamma_inv: sp.Matrix | None = None) -> sp.Expr:
    """V_dot in matrix form, eta_dd eliminated (see the module docstring).

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    Gamma_inv : Matrix (p, p), optional
        Gamma^-1 where it is known otherwise (numbers); by default the adjugate over the determinant.
    """
    sig = law.sig
    S = law.S
    M_eta = sig.M0 + plant.M_Delta
    th_t = plant.Theta - sig.Theta_hat
    a_t = plant.alpha - sig.alpha_hat
    F = plant_force(law, plant)
    G_inv = Gamma_inv if Gamma_inv is not None else _gamma_inverse(sig.Gamma)
    out = (2 * _dot(sig.e, _sym(sig.K) * sig.e_dot) + _dot(S, M_eta * (sig.eta_des_ddot + sig.e_dot) - F)
           + sp.Rational(1, 2) * _dot(S, plant.M_Delta_dot * S) - a_t * law.alpha_hat_dot / sig.gamma_a
           - _dot(th_t, _sym(G_inv) * law.Theta_hat_dot))
    if law.uses_beta:
        out -= (plant.beta - sig.beta_hat) * law.beta_hat_dot / sig.gamma_b
    return out


def vdot_chain_rule(law: ControllerLaw, plant: PlantSymbols) -> tuple[sp.Expr, sp.Matrix, str]:
    """V_dot by the chain rule with eta_dd eliminated; the multiplier; a note (see the module docstring).

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols

    Raises
    ------
    ValueError
        If V_dot is not of the form lambda^T M_eta eta_dd + (terms free of eta_dd).
    """
    sig = law.sig
    V = lyapunov_function(law, plant)
    rates = {}
    for i in range(sig.n):
        rates[sig.e[i]] = sig.e_dot[i]
        rates[sig.e_dot[i]] = sig.eta_des_ddot[i] - plant.eta_dd[i]
    for i in range(sig.n):
        for j in range(i, sig.n):
            rates[plant.M_Delta[i, j]] = plant.M_Delta_dot[i, j]
    rates[sig.alpha_hat] = law.alpha_hat_dot
    rates[sig.beta_hat] = law.beta_hat_dot if law.uses_beta else sp.S.Zero
    for k in range(sig.p):
        rates[sig.Theta_hat[k]] = law.Theta_hat_dot[k]
    free = V.free_symbols
    Vdot = sum((sp.diff(V, x) * xdot for x, xdot in rates.items() if x in free), sp.S.Zero)
    M_eta = sig.M0 + plant.M_Delta
    coeff = sp.Matrix([sp.diff(Vdot, a) for a in plant.eta_dd])
    at_identity = {**{sig.M0[i, j]: (1 if i == j else 0) for i in range(sig.n) for j in range(sig.n)},
                   **{plant.M_Delta[i, j]: 0 for i in range(sig.n) for j in range(sig.n)}}
    lam = -coeff.xreplace(at_identity)
    if any(sp.expand(r) != 0 for r in coeff.T + lam.T * M_eta):
        raise ValueError("V_dot is not of the form lambda^T M_eta eta_dd: the plant cannot be substituted")
    F = plant_force(law, plant)
    Vdot = Vdot + (lam.T * (M_eta * plant.eta_dd - F))[0]
    Vdot = Vdot.xreplace({a: 0 for a in plant.eta_dd})
    same = all(sp.expand(lam[i] - law.S[i]) == 0 for i in range(sig.n))
    return Vdot, lam, "lambda = S" if same else "lambda != S"
