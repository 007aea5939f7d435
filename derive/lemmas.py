"""Lemmas the Lyapunov proofs use, as instances whose hypotheses the verifier checks.

A :class:`LemmaInstance` names a lemma and its arguments; the remainder R it
contributes (claimed <= 0) is computed from those arguments by the lemma
itself, and :meth:`LemmaInstance.check` checks every hypothesis against the
problem (:class:`LemmaContext`): that a norm argument is the norm of its
vector, that a bound is one of the problem's declared assumptions, that a
scale or a denominator has the sign the lemma needs. There is no way to hand
the verifier a remainder it takes on trust: it recomputes each remainder
from the lemma's kind and arguments and dispatches only to the kinds below.

===================  =========================================================
kind                 R <= 0 because
===================  =========================================================
cauchy_schwarz       a^T X b <= ||a|| ||X|| ||b|| <= bound ||a|| ||b||
                     (or a^T b <= ||a|| ||b|| <= bound ||a||), ||X|| <= bound assumed
rayleigh             s^T X s <= ||X|| ||s||^2, scale >= 0
fraction_bound       x^2/(x + c) = x - c + c^2/(x + c) >= x - c, x >= 0, c > 0
completing_square    -scale ||v||^2 <= 0, scale >= 0
quadratic_form       -scale v^T P v <= 0, P positive semi-definite, scale >= 0
nonpositive          R itself decided <= 0 (SymPy or z3)
projection           sum_i (Theta_i - Theta_hat_i) (chi_hi_i max(z_i, 0) - chi_lo_i max(-z_i, 0))
                     <= 0: chi_hi_i > 0 only where Theta_hat_i > theta_c_i + theta_r_i >= Theta_i,
                     chi_lo_i > 0 only where Theta_hat_i < theta_c_i - theta_r_i <= Theta_i,
                     Theta_p in the box assumed, the switches the canonical C^1 ramps
===================  =========================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .definiteness import prove_definite
from .signs import Decision, Facts, decide

__all__ = ["LemmaInstance", "LemmaContext", "cauchy_schwarz", "rayleigh", "fraction_bound", "completing_square",
           "quadratic_form", "nonpositive_factor", "projection", "ramp", "KINDS"]


def _dot(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
    return (a.T * b)[0]


@dataclass(frozen=True)
class LemmaContext:
    """What a lemma's hypotheses are checked against.

    Attributes
    ----------
    bounds : tuple of (Matrix, tuple of Expr, str)
        Declared norm bounds: a matrix (or column) and the symbols known to
        bound its norm, with the assumption's text (``||M_Delta|| <= alpha1 <= alpha``).
    facts : Facts
        Proven signs (estimates >= 0, dead-zone weights in [0, 1]).
    """

    bounds: tuple = ()
    facts: Facts = field(default_factory=Facts)
    boxes: tuple = ()
    """Declared boxes ``(Theta, theta_c, theta_r, text)``: |Theta_i - theta_c_i| <= theta_r_i."""


@dataclass(frozen=True)
class LemmaInstance:
    """A lemma applied to arguments; its remainder is computed, its hypotheses are checked.

    Attributes
    ----------
    lemma : str
        The lemma's name, for the report.
    statement : str
    kind : str
        One of :data:`KINDS`.
    args : tuple
        The arguments, in the order of the kind's constructor function.
    assumption : str
        The assumption it relies on, for the report.
    """

    lemma: str
    statement: str
    kind: str
    args: tuple
    assumption: str

    @property
    def remainder(self) -> sp.Expr:
        """R, from the kind and the arguments."""
        return _REMAINDERS[self.kind](*self.args)

    def check(self, context: LemmaContext | None = None) -> tuple[bool, str]:
        """Check every hypothesis; ``(passed, why)``."""
        if self.kind not in _CHECKS:
            return False, f"unknown lemma kind {self.kind!r}"
        ok, why, _ = _CHECKS[self.kind](context or LemmaContext(), *self.args)
        return ok, why

    def check_with_engines(self, context: LemmaContext) -> tuple[bool, str, str]:
        """Like :meth:`check`, and the engines that decided it."""
        if type(self) is not LemmaInstance or self.kind not in _CHECKS:
            return False, f"unknown lemma {self.lemma!r} (kind {self.kind!r}); use the lemmas of " \
                          "auvrac.derive.lemmas", ""
        return _CHECKS[self.kind](context, *self.args)


# ----------------------------------------------------------------------------- remainders

def _r_cauchy(a, X, b, bound, norm_a, norm_b):
    if X is None:
        return _dot(a, b) - bound * norm_a
    return (a.T * X * b)[0] - bound * norm_a * norm_b


def _r_rayleigh(s, X, bound, norm_s, scale):
    return scale * ((s.T * X * s)[0] - bound * norm_s**2)


def _r_fraction(x, c):
    return -x**2 / (x + c) + x - c


def _r_square(v, scale):
    return -scale * _dot(v, v)


def _r_quadratic(v, P, scale):
    return -scale * (v.T * P * v)[0]


def _r_nonpositive(expr):
    return expr


def _r_projection(Theta, Theta_hat, theta_c, theta_r, eps, z, chi_hi, chi_lo, a, b):
    return sum(((Theta[i] - Theta_hat[i]) * (chi_hi[i] * a[i] - chi_lo[i] * b[i]) for i in range(Theta.rows)),
               sp.S.Zero)


_REMAINDERS = {"cauchy_schwarz": _r_cauchy, "rayleigh": _r_rayleigh, "fraction_bound": _r_fraction,
               "completing_square": _r_square, "quadratic_form": _r_quadratic, "nonpositive": _r_nonpositive,
               "projection": _r_projection}
KINDS = tuple(_REMAINDERS)


# ----------------------------------------------------------------------------- hypotheses

def _is_norm_of(norm: sp.Expr, v: sp.Matrix, facts: Facts) -> tuple[bool, str, str]:
    """norm = ||v||: norm^2 - v^T v = 0 exactly and norm >= 0."""
    if not isinstance(v, sp.MatrixBase) or v.shape[1] != 1:
        return False, "the vector argument is not a column", ""
    if sp.expand(sp.expand(norm**2) - sp.expand(_dot(v, v))) != 0:
        return False, f"{sp.sstr(norm)[:60]} is not the norm of its vector (its square is not v^T v)", ""
    d = decide(norm, ">= 0", facts)
    if not d.proved:
        return False, f"{sp.sstr(norm)[:60]} is not shown >= 0", d.engine
    return True, "", d.engine


def _declared_bound(X, bound, context: LemmaContext) -> tuple[bool, str, str]:
    """||X|| <= bound follows from a declared assumption (and bound >= the declared one)."""
    for matrix, bounds, text in context.bounds:
        if matrix.shape == X.shape and all(a == b for a, b in zip(matrix, X, strict=True)):
            if bound in bounds:
                return True, text, "assumption"
            for b in bounds:
                d = decide(bound - b, ">= 0", context.facts)
                if d.proved:
                    return True, f"{text}, and {sp.sstr(bound)} >= {b}", d.engine
            return False, f"{sp.sstr(bound)} is not one of the bounds assumed on it ({text})", ""
    return False, "its matrix (or vector) has no norm bound among the problem's assumptions", ""


def _c_cauchy(context: LemmaContext, a, X, b, bound, norm_a, norm_b):
    engines = []
    ok, why, eng = _is_norm_of(norm_a, a, context.facts)
    if not ok:
        return False, why, eng
    engines.append(eng)
    if X is None:
        ok, why, eng = _declared_bound(b, bound, context)
        return ok, why if not ok else f"norms checked; {why}", eng
    ok, why, eng = _is_norm_of(norm_b, b, context.facts)
    if not ok:
        return False, why, eng
    ok, text, eng2 = _declared_bound(X, bound, context)
    if not ok:
        return False, text, eng2
    return True, f"norms checked; {text}", ", ".join(sorted({e for e in (*engines, eng, eng2) if e}))


def _c_rayleigh(context: LemmaContext, s, X, bound, norm_s, scale):
    ok, why, eng = _is_norm_of(norm_s, s, context.facts)
    if not ok:
        return False, why, eng
    if any(sp.expand(X[i, j] - X[j, i]) != 0 for i in range(X.shape[0]) for j in range(i)):
        return False, "X is not symmetric", ""
    ok, text, eng2 = _declared_bound(X, bound, context)
    if not ok:
        return False, text, eng2
    d = decide(scale, ">= 0", context.facts)
    if not d.proved:
        return False, f"the scale {sp.sstr(scale)} is not shown >= 0", d.engine
    return True, f"norm checked, {text}, scale >= 0", ", ".join(sorted({e for e in (eng, eng2, d.engine) if e}))


def _c_fraction(context: LemmaContext, x, c):
    dx = decide(x, ">= 0", context.facts)
    if not dx.proved:
        return False, f"x = {sp.sstr(x)[:80]} is not shown >= 0" + (f" ({dx.detail})" if dx.detail else ""), \
            dx.engine
    dc = decide(c, "> 0", context.facts)
    if not dc.proved:
        return False, f"c = {sp.sstr(c)} is not shown > 0", dc.engine
    return True, "x >= 0 and c > 0", ", ".join(sorted({dx.engine, dc.engine} - {""}))


def _c_square(context: LemmaContext, v, scale):
    d = decide(scale, ">= 0", context.facts)
    if not d.proved:
        return False, f"the scale {sp.sstr(scale)} is not shown >= 0", d.engine
    return True, "scale >= 0", d.engine


def _c_quadratic(context: LemmaContext, v, P, scale):
    d = decide(scale, ">= 0", context.facts)
    if not d.proved:
        return False, f"the scale {sp.sstr(scale)} is not shown >= 0", d.engine
    pd = prove_definite(P, context.facts, semi=True)
    if not pd.proved:
        return False, f"the matrix is not shown positive semi-definite ({pd.detail})", pd.engine
    return True, f"P >= 0 ({pd.detail}), scale >= 0", ", ".join(sorted({d.engine, pd.engine} - {""}))


def _c_nonpositive(context: LemmaContext, expr):
    d: Decision = decide(expr, "<= 0", context.facts)
    if not d.proved:
        return False, f"{sp.sstr(expr)[:100]} is not shown <= 0" + (f" ({d.detail})" if d.detail else ""), \
            d.engine
    return True, "decided <= 0", d.engine


def ramp(x: sp.Expr) -> sp.Expr:
    """The canonical C^1 ramp: 0 for x <= 0, 1 for x >= 1, 3 x^2 - 2 x^3 between (in [0, 1]).

    Parameters
    ----------
    x : sp.Expr
    """
    return sp.Piecewise((0, x <= 0), (1, x >= 1), (3 * x**2 - 2 * x**3, True))


def _ramp_properties() -> tuple[bool, str, str]:
    """ramp(x) = 0 for x <= 0 and 0 <= ramp(x) <= 1: the middle piece on 0 < x < 1, decided once."""
    x = sp.Symbol("x", positive=True)
    facts = Facts().with_unit_interval(x)
    lo = decide(3 * x**2 - 2 * x**3, ">= 0", facts)
    hi = decide(1 - (3 * x**2 - 2 * x**3), ">= 0", facts)
    return lo.proved and hi.proved, lo.detail or hi.detail, lo.engine or hi.engine


def _c_projection(context: LemmaContext, Theta, Theta_hat, theta_c, theta_r, eps, z, chi_hi, chi_lo, a, b):
    declared = [text for T, c, r, text in context.boxes if T == Theta and c == theta_c and r == theta_r]
    if not declared:
        return False, "no declared assumption puts Theta_p in the box theta_c +- theta_r", ""
    if not (decide(eps, "> 0", context.facts).proved
            and all(decide(r, "> 0", context.facts).proved for r in theta_r)):
        return False, "the boundary layer or a half-width is not shown > 0", ""
    for i in range(Theta.rows):
        if sp.simplify(a[i] - sp.Max(z[i], 0)) != 0 or sp.simplify(b[i] - sp.Max(-z[i], 0)) != 0:
            return False, f"component {i}: the removed parts are not max(z_i, 0) and max(-z_i, 0)", ""
        u = (Theta_hat[i] - theta_c[i]) / theta_r[i]
        if chi_hi[i] != ramp((u - 1) / eps) or chi_lo[i] != ramp((-u - 1) / eps):
            return False, f"component {i}: the switches are not the canonical ramps of Theta_hat_i past the " \
                          "box (they could act inside it)", ""
    ok, detail, engine = _ramp_properties()
    if not ok:
        return False, f"the ramp's range is not shown to be [0, 1] ({detail})", engine
    return True, f"{declared[0]}; each switch vanishes inside the box and lies in [0, 1], so every term " \
                 "is (Theta_i - Theta_hat_i) times a number of the opposite sign", engine or "structure"


_CHECKS = {"cauchy_schwarz": _c_cauchy, "rayleigh": _c_rayleigh, "fraction_bound": _c_fraction,
           "completing_square": _c_square, "quadratic_form": _c_quadratic, "nonpositive": _c_nonpositive,
           "projection": _c_projection}


# ----------------------------------------------------------------------------- constructors

def cauchy_schwarz(a: sp.Matrix, X: sp.Matrix | None, b: sp.Matrix, bound: sp.Expr, norm_a: sp.Expr,
                   norm_b: sp.Expr | None, assumption: str) -> LemmaInstance:
    """a^T X b - bound ||a|| ||b|| <= 0, from a^T X b <= ||a|| ||X|| ||b|| and ||X|| <= bound.

    With ``X = None``: a^T b - bound ||a|| <= 0 from Cauchy-Schwarz and ||b|| <= bound
    (then ``norm_b`` is ignored).

    Parameters
    ----------
    a, b : Matrix (n, 1)
    X : Matrix (n, n) or None
    bound : Expr
        bound on ||X|| (or on ||b||); must be a declared assumption's
    norm_a, norm_b : Expr
        ||a|| and ||b|| (checked)
    assumption : str
        for the report
    """
    if X is None:
        return LemmaInstance("Cauchy-Schwarz", "a^T b <= ||a|| ||b|| <= bound ||a||", "cauchy_schwarz",
                             (a, None, b, bound, norm_a, None), assumption)
    return LemmaInstance("Cauchy-Schwarz with the induced norm", "a^T X b <= ||a|| ||X|| ||b||", "cauchy_schwarz",
                         (a, X, b, bound, norm_a, norm_b), assumption)


def rayleigh(s: sp.Matrix, X: sp.Matrix, bound: sp.Expr, norm_s: sp.Expr, scale: sp.Expr,
             assumption: str) -> LemmaInstance:
    """scale (s^T X s - bound ||s||^2) <= 0 for scale >= 0, from s^T X s <= ||X|| ||s||^2.

    Parameters
    ----------
    s : Matrix (n, 1)
    X : Matrix (n, n)
        symmetric
    bound : Expr
        bound on ||X|| (a declared assumption's)
    norm_s : Expr
        ||s|| (checked)
    scale : Expr
        decided >= 0
    assumption : str
        for the report
    """
    return LemmaInstance("Rayleigh quotient (induced norm)", "s^T X s <= ||X|| ||s||^2", "rayleigh",
                         (s, X, bound, norm_s, scale), assumption)


def fraction_bound(x: sp.Expr, c: sp.Expr) -> LemmaInstance:
    """-x^2/(x + c) + x - c = -c^2/(x + c) <= 0 for x >= 0, c > 0 (paper eq. 15, 27).

    Parameters
    ----------
    x : Expr
        decided >= 0
    c : Expr
        decided > 0
    """
    return LemmaInstance("x^2/(x + c) >= x - c", "x^2/(x + c) = x - c + c^2/(x + c), x >= 0, c > 0",
                         "fraction_bound", (x, c), "x >= 0 and c(t) > 0")


def completing_square(v: sp.Matrix, scale: sp.Expr, assumption: str) -> LemmaInstance:
    """-scale ||v||^2 <= 0 for scale >= 0.

    Parameters
    ----------
    v : Matrix (n, 1)
    scale : Expr
        decided >= 0
    assumption : str
        for the report
    """
    return LemmaInstance("completing the square", "-(scale) ||v||^2 <= 0", "completing_square", (v, scale),
                         assumption)


def quadratic_form(v: sp.Matrix, P: sp.Matrix, scale: sp.Expr = sp.S.One,
                   assumption: str = "P >= 0") -> LemmaInstance:
    """-scale v^T P v <= 0 for P positive semi-definite and scale >= 0.

    Parameters
    ----------
    v : Matrix (n, 1)
    P : Matrix (n, n)
        shown positive semi-definite from its structure (declared matrices, sums, multiples)
    scale : Expr
        decided >= 0
    assumption : str
        for the report
    """
    return LemmaInstance("quadratic form of a positive semi-definite matrix", "v^T P v >= 0 for P >= 0",
                         "quadratic_form", (v, P, scale), assumption)


def projection(Theta: sp.Matrix, Theta_hat: sp.Matrix, theta_c: sp.Matrix, theta_r: sp.Matrix, eps: sp.Expr,
               z: sp.Matrix, chi_hi: sp.Matrix, chi_lo: sp.Matrix, a: sp.Matrix, b: sp.Matrix) -> LemmaInstance:
    """The extra term of a projected update, sum (Theta_i - Theta_hat_i) m_i <= 0 (Ioannou and Sun, sec. 8.5).

    Parameters
    ----------
    Theta, Theta_hat : Matrix (p, 1)
        True parameters (assumed in the box) and estimates.
    theta_c, theta_r : Matrix (p, 1)
        Centre and half-widths of the box (checked > 0).
    eps : Expr
        Boundary layer, a fraction of the half-widths (checked > 0).
    z : Matrix (p, 1)
        The unprojected direction.
    chi_hi, chi_lo, a, b : Matrix (p, 1)
        The parts of m (checked to be the canonical ramps and max(+-z, 0)).
    """
    return LemmaInstance("projection onto a box", "(Theta - Theta_hat)^T m <= 0 when Theta is in the box",
                         "projection", (Theta, Theta_hat, theta_c, theta_r, eps, z, chi_hi, chi_lo, a, b),
                         "Theta_p in the projection box")


def nonpositive_factor(expr: sp.Expr, why: str) -> LemmaInstance:
    """An expression decided <= 0 by the sign engine (SymPy, then z3).

    Parameters
    ----------
    expr : Expr
    why : str
        the assumption that is expected to decide its sign (for the report only)
    """
    return LemmaInstance("sign decided", why, "nonpositive", (expr,), why)
