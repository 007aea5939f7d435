"""A residual V_dot - bound - remainders that is a non-positive quadratic form (a larger gain).

A law with more damping than its claim needs (2 K S, or K S + K2 S) leaves a
residual such as -S^T K S: not zero, but <= 0. :func:`recognize_slack` finds
such a residual at a small size: in the natural coordinates (S = e_dot + e,
Theta_tilde, alpha_tilde, beta_tilde, e) it must be a sum of quadratic forms
-v^T Q_v v, one per vector and without cross terms, each Q_v a combination
sum_j c_j P_j of declared matrices with coefficients c_j decided >= 0. The
result is a :class:`SlackTemplate` in terms of the vectors' and the
matrices' names, which the verifier instantiates at every size and checks
there: the residual plus the template must vanish identically.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .claims import PlantSymbols
from .controllers import ControllerLaw
from .matrices import declared_matrices
from .signs import Facts, decide

__all__ = ["SlackTemplate", "recognize_slack", "natural_vectors"]


@dataclass(frozen=True)
class SlackTemplate:
    """-sum over (vector, coefficient, matrix prefix) of c v^T P v.

    Attributes
    ----------
    terms : tuple of (str, Expr, str)
    engines : str
    """

    terms: tuple
    engines: str

    def instantiate(self, law: ControllerLaw, plant: PlantSymbols) -> sp.Expr | None:
        """The template's expression at the law's size (None if a matrix is missing there)."""
        vectors = natural_vectors(law, plant)
        out = sp.S.Zero
        for name, c, prefix in self.terms:
            v = vectors[name]
            P = _matrix_by_prefix(law, prefix, v.shape[0])
            if P is None:
                return None
            out -= c * (v.T * P * v)[0]
        return out

    def text(self) -> str:
        """The template as text."""
        return " ".join(f"- {sp.sstr(c)} {name}^T {prefix} {name}" for name, c, prefix in self.terms)


def natural_vectors(law: ControllerLaw, plant: PlantSymbols) -> dict[str, sp.Matrix]:
    """The vectors a quadratic-form residual is written in."""
    sig = law.sig
    return {"S": sig.e_dot + sig.e, "e": sig.e, "e_dot": sig.e_dot, "Theta_tilde": plant.Theta - sig.Theta_hat}


def _prefix(M: sp.Matrix) -> str:
    return M[0, 0].name.rsplit("_", 2)[0]


def _matrix_by_prefix(law: ControllerLaw, prefix: str, n: int) -> sp.Matrix | None:
    symbols = set()
    for e in (*law.tau_eta, *law.Theta_hat_dot, law.alpha_hat_dot, law.beta_hat_dot, *law.sig.K, *law.sig.Gamma):
        symbols |= sp.sympify(e).free_symbols
    for M, _ in declared_matrices(symbols):
        if _prefix(M) == prefix and M.shape[0] == n:
            return M
    return None


def recognize_slack(residual: sp.Expr, law: ControllerLaw, plant: PlantSymbols, facts: Facts
                    ) -> tuple[SlackTemplate | None, str]:
    """A template for ``residual`` if it is a sum of non-positive quadratic forms; and why not.

    Parameters
    ----------
    residual : Expr
        V_dot - bound - remainders, at a small size (it is expanded).
    law : ControllerLaw
    plant : PlantSymbols
    facts : Facts
    """
    sig = law.sig
    n, p = sig.n, sig.p
    S = sp.Matrix(sp.symbols(f"slackS0:{n}", real=True))
    th = sp.Matrix(sp.symbols(f"slackTh0:{p}", real=True))
    coords = {sig.e_dot[i]: S[i] - sig.e[i] for i in range(n)}
    coords |= {sig.Theta_hat[k]: plant.Theta[k] - th[k] for k in range(p)}
    R = sp.cancel(sp.together(residual.xreplace(coords)))
    num, den = sp.fraction(R)
    groups = {"S": S, "e": sig.e, "Theta_tilde": th}
    state = set(S) | set(sig.e) | set(th)
    if den.free_symbols & state:
        return None, "the residual is not a polynomial in the errors"
    R = sp.expand(num / den)
    if R == 0:
        return None, "the residual is zero"
    hessians = {}
    total = sp.S.Zero
    for name, v in groups.items():
        H = sp.hessian(R, list(v))
        Q = (-H / 2).applyfunc(sp.expand)
        if any(q.free_symbols & state for q in Q):
            return None, f"the residual is not quadratic in {name}"
        if any(q != 0 for q in Q):
            hessians[name] = Q
            total += (v.T * Q * v)[0]
    if sp.expand(R + total) != 0:
        return None, "the residual is not a sum of quadratic forms in S, e and Theta_tilde (cross or other terms)"
    terms = []
    engines = set()
    for name, Q in hessians.items():
        rest = Q
        used = declared_matrices(set().union(*[q.free_symbols for q in Q]))
        for P, _ in used:
            if P.shape != Q.shape:
                continue
            c = sp.expand(sp.diff(rest[0, 0], P[0, 0]))
            if c == 0:
                continue
            rest = (rest - c * P).applyfunc(sp.expand)
            d = decide(c, ">= 0", facts)
            if not d.proved:
                return None, f"the coefficient {sp.sstr(c)} of {_prefix(P)} in the residual is not shown >= 0"
            engines.add(d.engine)
            terms.append((name, c, _prefix(P)))
        if any(q != 0 for q in rest):
            return None, f"the quadratic form in {name} is not a combination of declared matrices"
    return SlackTemplate(tuple(terms), ", ".join(sorted(engines - {""}))), ""
