"""Lyapunov functions and claimed V_dot bounds of the declared laws, over plant symbols.

One source for both consumers: the verifier proves ``V_dot <= bound`` for
these expressions, and the closed-loop generator compiles the very same V
and bound (with the run's true values substituted for the plant symbols), so
that the along-run check of the integrated inequality tests what was proved.

- V, paper eq. 11: e^T K e + 1/2 S^T M_eta S + alpha_tilde^2/(2 gamma_a)
  + 1/2 Theta_tilde^T Gamma^-1 Theta_tilde, M_eta = M0 + M_Delta;
  U = V + beta_tilde^2/(2 gamma_b) for the laws with beta_hat (eq. 24).
- Theorem 1, eq. 16: V_dot <= -e^T K e - e_dot^T K e_dot
  - (S + rho d)^T (S + rho d)/(2 rho) + rho ||d||^2/2 + c(t).
- Theorem 2, eq. 28: U_dot <= -e^T K e - e_dot^T K e_dot + 2 c(t).
- Remark 5: + (1 - w) beta_tilde ||S|| (zero outside the dead zone, w = 1),
  and with a dead zone on alpha_hat + (1 - w_a) alpha_tilde (||S||^2/2 + ||S|| ||S_r||).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .controllers import ControllerLaw, norm, symbol_column
from .matrices import symmetric_matrix
from .switches import switch_region

__all__ = ["PlantSymbols", "plant_symbols", "Claim", "lyapunov_function", "claimed_bound", "true_S_r"]


@dataclass(frozen=True)
class PlantSymbols:
    """Symbols of the perturbed plant, eq. (4), (5), (20), (21).

    Attributes
    ----------
    M_Delta, M_Delta_dot : Matrix (n, n)
        Symmetric, ||M_Delta|| <= alpha1, ||M_Delta_dot|| <= alpha2.
    Theta : Matrix (p, 1)
        The true parameters.
    d : Matrix (n, 1)
        Equivalent disturbance d = d_eta - g_eta (Theorem 1).
    Delta : Matrix (n, 1)
        Lumped uncertainty H_Delta - d, ||Delta|| <= beta (Theorem 2).
    eta_dd : Matrix (n, 1)
    alpha1, alpha2, alpha, beta : Symbol
        Bounds, alpha = max(alpha1, alpha2).
    """

    M_Delta: sp.Matrix
    M_Delta_dot: sp.Matrix
    Theta: sp.Matrix
    d: sp.Matrix
    Delta: sp.Matrix
    eta_dd: sp.Matrix
    alpha1: sp.Symbol
    alpha2: sp.Symbol
    alpha: sp.Symbol
    beta: sp.Symbol

    def symbols(self) -> set:
        """Every symbol of the plant (none of them is available to a controller)."""
        out = set(self.M_Delta) | set(self.M_Delta_dot) | set(self.Theta) | set(self.d) | set(self.Delta)
        return out | set(self.eta_dd) | {self.alpha1, self.alpha2, self.alpha, self.beta}


def plant_symbols(n: int = 6, p: int = 2) -> PlantSymbols:
    """Fresh plant symbols.

    Parameters
    ----------
    n : int
        degrees of freedom
    p : int
        number of adapted parameters
    """
    col = symbol_column
    nonneg = lambda name: sp.Symbol(name, nonnegative=True)  # noqa: E731
    return PlantSymbols(M_Delta=symmetric_matrix("MD", n), M_Delta_dot=symmetric_matrix("MDdot", n),
                        Theta=col("Theta", p), d=col("d", n), Delta=col("Delta", n), eta_dd=col("eta_dd", n),
                        alpha1=nonneg("alpha1"), alpha2=nonneg("alpha2"), alpha=nonneg("alpha"),
                        beta=nonneg("beta"))


def _dot(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
    return (a.T * b)[0]


def true_S_r(law: ControllerLaw) -> sp.Matrix:
    """S_r as the dynamics define it: M_eta S_dot = M_eta S_r - M_eta eta_dd (corrected, eq. 13).

    Parameters
    ----------
    law : ControllerLaw
    """
    return law.sig.eta_des_ddot + law.sig.e_dot


def lyapunov_function(law: ControllerLaw, plant: PlantSymbols,
                      Gamma_inv_Theta_tilde: sp.Matrix | None = None) -> sp.Expr:
    """V of paper eq. 11 (U of eq. 24 for laws with beta_hat), with the law's own gains.

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    Gamma_inv_Theta_tilde : Matrix (p, 1), optional
        Gamma^-1 Theta_tilde where it is computed elsewhere (the generated code solves
        Gamma y = Theta_tilde); by default from the explicit inverse (small p).
    """
    sig = law.sig
    S = law.S
    M_eta = sig.M0 + plant.M_Delta
    th_t = plant.Theta - sig.Theta_hat
    a_t = plant.alpha - sig.alpha_hat
    y = Gamma_inv_Theta_tilde if Gamma_inv_Theta_tilde is not None else sig.Gamma.adjugate() * th_t / sig.Gamma.det()
    V = (_dot(sig.e, sig.K * sig.e) + sp.Rational(1, 2) * _dot(S, M_eta * S) + a_t**2 / (2 * sig.gamma_a)
         + sp.Rational(1, 2) * _dot(th_t, y))
    if law.uses_beta:
        V += (plant.beta - sig.beta_hat) ** 2 / (2 * sig.gamma_b)
    return V


@dataclass(frozen=True)
class Claim:
    """A claimed bound V_dot <= bound = -dissipation + supply + extra.

    Attributes
    ----------
    bound : Expr
    dissipation : Expr
        The part that integrates to the left of eq. (19) (non-negative).
    supply : Expr
        What the run may gain: rho ||d||^2/2 + c(t) (Theorem 1) or 2 c(t) (Theorem 2).
    extra : Expr
        Dead-zone terms and terms a law of its own declares (``claim_extra``).
    text : str
    """

    bound: sp.Expr
    dissipation: sp.Expr
    supply: sp.Expr
    extra: sp.Expr
    text: str


def claimed_bound(law: ControllerLaw, plant: PlantSymbols, with_user_terms: bool = True) -> Claim:
    """The bound the law claims for V_dot (U_dot), see the module docstring.

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    with_user_terms : bool
        Include the terms of ``law.claim_extra`` (the lemma instances it returns are the
        verifier's business).
    """
    sig = law.sig
    S = law.S
    c = law.c                                  # the law's own c(t); the verifier proves it integrable
    nS, nSr = norm(S), norm(true_S_r(law))
    dissipation = _dot(sig.e, sig.K * sig.e) + _dot(sig.e_dot, sig.K * sig.e_dot)
    if law.uses_beta:
        supply = 2 * c
        text = f"U_dot <= -e^T K e - e_dot^T K e_dot + 2 c(t), c(t) = {sp.sstr(c)}   (eq. 28)"
    else:
        rho = sig.rho
        sq = S + rho * plant.d
        dissipation = dissipation + _dot(sq, sq) / (2 * rho)
        supply = rho * _dot(plant.d, plant.d) / 2 + c
        text = ("V_dot <= -e^T K e - e_dot^T K e_dot - (S + rho d)^T (S + rho d)/(2 rho) + rho ||d||^2/2 + c(t), "
                f"c(t) = {sp.sstr(c)}   (eq. 16)")
    extra = sp.S.Zero
    if law.dead_zone_beta is not None:
        extra += (1 - law.dead_zone_beta) * (plant.beta - sig.beta_hat) * nS
        text += ("; switch on beta_hat: + (1 - w) beta_tilde ||S||, 0 where w = 1 "
                 f"({switch_region(law, law.dead_zone_beta).text})")
    if law.dead_zone_alpha is not None:
        extra += (1 - law.dead_zone_alpha) * (plant.alpha - sig.alpha_hat) * ((S.T * S)[0] / 2 + nS * nSr)
        text += ("; switch on alpha_hat: + (1 - w_a) alpha_tilde (||S||^2/2 + ||S|| ||S_r||), 0 where w_a = 1 "
                 f"({switch_region(law, law.dead_zone_alpha).text})")
    if with_user_terms and law.claim_extra is not None:
        user_terms, _ = law.claim_extra(law, plant)
        extra += user_terms
        text += f"; declared with the law: + {sp.sstr(user_terms)}"
    return Claim(-dissipation + supply + extra, dissipation, supply, extra, text)
