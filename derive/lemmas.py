"""Lemmas the Lyapunov proofs use, as checkable instances.

Each :class:`LemmaInstance` is a remainder term R claimed to be <= 0, the
lemma that says so, and a check of the instance: that R has the lemma's form
exactly (an identity SymPy verifies), or that SymPy decides its sign from
the symbols' assumptions. Nothing is taken on trust.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["LemmaInstance", "cauchy_schwarz", "rayleigh", "fraction_bound", "completing_square",
           "nonpositive_factor"]


@dataclass(frozen=True)
class LemmaInstance:
    """A remainder R <= 0 with its justification.

    Attributes
    ----------
    lemma : str
        Name of the lemma (for the report).
    statement : str
        The inequality it uses.
    remainder : Expr
        R; the verifier checks V_dot = bound + sum of R exactly.
    form : Expr
        What R must equal for the lemma to apply (checked: R - form == 0).
    sign_expr : Expr or None
        An expression whose sign SymPy must decide as <= 0 (for lemmas proved
        by an identity, such as x^2/(x + c) >= x - c).
    assumption : str
        The assumption of the problem the instance relies on.
    """

    lemma: str
    statement: str
    remainder: sp.Expr
    form: sp.Expr
    sign_expr: sp.Expr | None
    assumption: str

    def check(self) -> tuple[bool, str]:
        """Check the instance: its form, and the sign where SymPy must decide it."""
        diff = sp.expand(sp.together(self.remainder - self.form).as_numer_denom()[0])
        if diff != 0:
            return False, f"remainder does not have the lemma's form (difference {sp.sstr(diff)[:200]})"
        if self.sign_expr is not None:
            if sp.simplify(self.sign_expr - sp.together(self.remainder)) != 0:
                return False, "sign expression differs from the remainder"
            if not (self.sign_expr.is_nonpositive or (-self.sign_expr).is_nonnegative):
                return False, f"SymPy cannot decide {sp.sstr(self.sign_expr)[:120]} <= 0"
        return True, "instance checked"


def _dot(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
    return (a.T * b)[0]


def cauchy_schwarz(a: sp.Matrix, X: sp.Matrix | None, b: sp.Matrix, bound: sp.Expr, norm_a: sp.Expr,
                   norm_b: sp.Expr, assumption: str) -> LemmaInstance:
    """a^T X b - bound ||a|| ||b|| <= 0, from a^T X b <= ||a|| ||X|| ||b|| and ||X|| <= bound.

    With ``X = None``: a^T b - bound ||a|| <= 0 from Cauchy-Schwarz and ||b|| <= bound
    (then ``norm_b`` is ignored).

    Parameters
    ----------
    a, b : Matrix (n, 1)
    X : Matrix (n, n) or None
    bound : Expr
        bound on ||X|| (or on ||b||)
    norm_a, norm_b : Expr
        ||a|| and ||b||
    assumption : str
        for the report
    """
    if X is None:
        term = _dot(a, b) - bound * norm_a
        return LemmaInstance("Cauchy-Schwarz", "a^T b <= ||a|| ||b|| <= bound ||a||", term, term, None,
                             assumption)
    term = (a.T * X * b)[0] - bound * norm_a * norm_b
    return LemmaInstance("Cauchy-Schwarz with the induced norm", "a^T X b <= ||a|| ||X|| ||b||",
                         term, term, None, assumption)


def rayleigh(s: sp.Matrix, X: sp.Matrix, bound: sp.Expr, norm_s: sp.Expr, scale: sp.Expr,
             assumption: str) -> LemmaInstance:
    """scale (s^T X s - bound ||s||^2) <= 0 for scale >= 0, from s^T X s <= ||X|| ||s||^2.

    Parameters
    ----------
    s : Matrix (n, 1)
    X : Matrix (n, n)
        symmetric
    bound : Expr
        bound on ||X||
    norm_s : Expr
        ||s||
    scale : Expr
        non-negative factor
    assumption : str
        for the report
    """
    term = scale * ((s.T * X * s)[0] - bound * norm_s**2)
    return LemmaInstance("Rayleigh quotient (induced norm)", "s^T X s <= ||X|| ||s||^2", term, term, None,
                         assumption)


def fraction_bound(x: sp.Expr, c: sp.Expr) -> LemmaInstance:
    """-x^2/(x + c) + x - c = -c^2/(x + c) <= 0 for x >= 0, c > 0 (paper eq. 15, 27).

    Parameters
    ----------
    x : Expr
        non-negative
    c : Expr
        positive
    """
    term = -x**2 / (x + c) + x - c
    return LemmaInstance("x^2/(x + c) >= x - c", "x^2/(x + c) = x - c + c^2/(x + c), x >= 0, c > 0",
                         term, term, -c**2 / (x + c), "x >= 0 and c(t) > 0")


def completing_square(v: sp.Matrix, scale: sp.Expr, assumption: str) -> LemmaInstance:
    """-scale ||v||^2 <= 0 for scale > 0.

    Parameters
    ----------
    v : Matrix (n, 1)
    scale : Expr
        positive
    assumption : str
        for the report
    """
    term = -scale * _dot(v, v)
    return LemmaInstance("completing the square", "-(scale) ||v||^2 <= 0", term, term, term, assumption)


def nonpositive_factor(expr: sp.Expr, why: str) -> LemmaInstance:
    """An expression SymPy decides to be <= 0 from the symbols' assumptions.

    Parameters
    ----------
    expr : Expr
    why : str
        the assumption that decides its sign
    """
    return LemmaInstance("sign from assumptions", why, expr, expr, expr, why)
