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

import random
from dataclasses import dataclass

import sympy as sp

from .claims import PlantSymbols
from .controllers import ControllerLaw
from .matrices import declared_matrices
from .signs import Facts, decide

__all__ = ["SlackTemplate", "recognize_slack", "natural_vectors", "homogeneous_quadratic"]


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
    """The vectors a quadratic-form residual is written in.

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    """
    sig = law.sig
    return {"S": sig.e_dot + sig.e, "e": sig.e, "e_dot": sig.e_dot, "Theta_tilde": plant.Theta - sig.Theta_hat}


def random_value(s: sp.Symbol, rng: random.Random) -> sp.Rational:
    """A random non-zero rational of the sign ``s`` is declared with (either sign if none).

    Parameters
    ----------
    s : Symbol
    rng : random.Random
    """
    v = sp.Rational(rng.randint(1, 10**6), 999_983)
    if s.is_positive or s.is_nonnegative:
        return v
    if s.is_negative or s.is_nonpositive:
        return -v
    return v if rng.random() < 0.5 else -v


def homogeneous_quadratic(expr: sp.Expr, state: set, seed: int = 0, digits: int = 50) -> bool:
    """False if ``expr`` is shown not to be homogeneous of degree 2 in ``state``; True otherwise.

    A sum of quadratic forms -v^T Q v with Q free of the state satisfies R(2 x) = 4 R(x) for
    every state x and every value of the other symbols. This evaluates both sides at one
    random rational point (the other symbols of their declared signs) to ``digits`` digits and
    again to twice as many: a difference far above that precision, the same at both, shows that
    the identity fails there, and therefore as an identity. A point where ``expr`` is not finite
    proves nothing (True: the caller goes on to the exact check).

    Parameters
    ----------
    expr : Expr
    state : set of Symbol
    seed : int
    digits : int
        Working precision of the evaluation.
    """
    rng = random.Random(seed)
    point = {s: random_value(s, rng) for s in sorted(expr.free_symbols, key=lambda s: s.name)}
    doubled = {s: (2 * v if s in state else v) for s, v in point.items()}
    at, at_doubled = expr.xreplace(point), expr.xreplace(doubled)
    gaps = []
    for precision in (digits, 2 * digits):          # a gap that is real does not move with the precision
        r1, r2 = sp.N(at, precision), sp.N(at_doubled, precision)
        if not (r1.is_number and r2.is_number and r1.is_finite and r2.is_finite):
            return True
        gap = abs(r2 - 4 * r1)
        if not gap > sp.Float(10, precision) ** (10 - digits) * (abs(r2) + 4 * abs(r1) + 1):
            return True
        gaps.append(gap)
    return not abs(gaps[0] - gaps[1]) <= sp.Float("0.01") * gaps[1]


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
    in_coords = residual.xreplace(coords)
    groups = {"S": S, "e": sig.e, "Theta_tilde": th}
    state = set(S) | set(sig.e) | set(th)
    if not homogeneous_quadratic(in_coords, state):  # cheap, before the costly cancel
        return None, "the residual is not a quadratic form in the errors (R(2 x) != 4 R(x) at a point)"
    R = sp.cancel(sp.together(in_coords))
    num, den = sp.fraction(R)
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
