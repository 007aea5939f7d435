"""Where a law's switch (dead zone, anti-windup) equals 1, in terms of the signal norm it reads.

Remark 5's claim adds (1 - w) beta_tilde ||S|| to Theorem 2's bound: the term
vanishes where w = 1, and the claim is only worth something if it says where
that is. A switch may read any norm of the signals: ||e|| (the paper's dead
zone), ||S||, ||e_dot||, or a weighted norm sqrt(e^T P e); :func:`switch_region`
finds the norm the switch reads (a square root, or an absolute value at
n = 1) and the threshold of the branch on which it is 1, so that the claim
can state "w = 1 wherever ||S|| >= epsilon + width" and the verifier can
decide it with the norm as a non-negative variable r. A saturation-aware
switch is, besides, 1 only where no actuator saturates (sat = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .controllers import ControllerLaw

__all__ = ["SwitchRegion", "switch_region"]


@dataclass(frozen=True)
class SwitchRegion:
    """The region where a switch claims to be 1.

    Attributes
    ----------
    r : Symbol or None
        The norm as a non-negative variable (None for a switch that reads no norm).
    norm_text : str
        ``||e||``, ``||S||``, ``||e_dot||`` or ``sqrt(...)``.
    w_r : Expr
        The switch with its norm replaced by ``r``.
    threshold : tuple of (Expr, bool) or None
        w = 1 is claimed wherever r >= X (r > X where the flag says strict) for each (X, flag).
    saturation : bool
        And no actuator saturated.
    """

    r: sp.Symbol | None
    norm_text: str
    w_r: sp.Expr
    threshold: tuple | None
    saturation: bool

    @property
    def text(self) -> str:
        """The region in words."""
        parts = []
        for X, strict in self.threshold or ():
            parts.append(f"{self.norm_text} {'>' if strict else '>='} {sp.sstr(X)}")
        if self.saturation:
            parts.append("no actuator saturated")
        return " and ".join(parts) or "everywhere"

    def assumptions(self) -> list:
        """The region as relations on ``r`` (empty where it is everywhere)."""
        return [(sp.StrictGreaterThan if strict else sp.GreaterThan)(self.r, X) for X, strict in self.threshold or ()]


def _norm_name(q: sp.Expr, law: ControllerLaw) -> str:
    sig = law.sig
    q = sp.expand(q)
    for name, v in (("||e||", sig.e), ("||S||", sig.e_dot + sig.e), ("||e_dot||", sig.e_dot),
                    ("||S_r||", sig.eta_des_ddot + sig.e_dot)):
        if sp.expand(q - (v.T * v)[0]) == 0:
            return name
    return f"sqrt({sp.sstr(q)})"


def _norm_atoms(w: sp.Expr, signals: set) -> list[tuple[sp.Expr, sp.Expr]]:
    """(atom, its square) for each square root or absolute value of the signals in ``w``, outermost first."""
    found = []
    for a in w.atoms(sp.Pow, sp.Abs):
        if isinstance(a, sp.Abs):
            arg, square = a.args[0], a.args[0] ** 2
        elif a.exp == sp.S.Half:
            arg, square = a.base, a.base
        else:
            continue
        if arg.free_symbols & signals:
            found.append((a, square))
    return sorted(found, key=lambda x: -sp.count_ops(x[0]))


def _linear_threshold(cond, r: sp.Symbol) -> tuple[sp.Expr, bool] | None:
    """(X, strict) with ``cond`` equivalent to r >= X (r > X if strict), for a relation linear in r with
    a positive slope (a negative one is left to the verifier, which then fails to show w = 1 there)."""
    if isinstance(cond, (sp.GreaterThan, sp.StrictGreaterThan)):
        f = cond.lhs - cond.rhs
    elif isinstance(cond, (sp.LessThan, sp.StrictLessThan)):
        f = cond.rhs - cond.lhs
    else:
        return None
    a = sp.diff(f, r)
    if a == 0 or a.has(r):
        return None
    return sp.simplify(r - f / a), isinstance(cond, (sp.StrictGreaterThan, sp.StrictLessThan))


def _conjunction(conds: list, r: sp.Symbol) -> tuple | None:
    """The thresholds of a conjunction of relations on r, the weaker ones dropped where SymPy sees it."""
    out = []
    for c in conds:
        parts = c.args if isinstance(c, sp.And) else (c,)
        for part in parts:
            t = _linear_threshold(part, r)
            if t is None:
                return None
            out.append(t)
    kept = [t for t in out if not any(o is not t and (o[0] - t[0]).is_positive for o in out)]
    return tuple(dict.fromkeys(kept)) or None


def _threshold(w_r: sp.Expr, r: sp.Symbol) -> tuple | None:
    """The thresholds ((X, strict), ...) of the branch of ``w_r`` whose value is 1: w = 1 claimed where
    r >= X (r > X if strict) for each.

    Max, Min and Heaviside are written as Piecewise first; a condition is solved for r where
    it is linear in it (a r + b >= 0 gives X = -b / a); a conjunction gives one threshold per
    relation (the weaker dropped where SymPy decides it). A last branch ``(1, True)`` holds
    where the conditions before it fail: ``(0, r <= epsilon), (1, True)`` gives r > epsilon.
    """
    w_r = w_r.rewrite(sp.Piecewise) if w_r.has(sp.Max, sp.Min, sp.Heaviside) else w_r
    w_r = sp.piecewise_fold(w_r)
    for pw in w_r.atoms(sp.Piecewise):
        previous = []
        for value, cond in pw.args:
            if sp.simplify(value - 1) == 0:
                conds = [p.negated for p in previous] if cond is sp.true else [cond]
                if all(isinstance(c, sp.core.relational.Relational) or isinstance(c, sp.And) for c in conds):
                    found = _conjunction(conds, r)
                    if found:
                        return found
            previous.append(cond)
    return None


def switch_region(law: ControllerLaw, w: sp.Expr) -> SwitchRegion:
    """The region where the switch ``w`` of ``law`` claims to be 1 (see the module docstring).

    Parameters
    ----------
    law : ControllerLaw
        Bound to the verifier's signals.
    w : Expr
        One of its switches.
    """
    sig = law.sig
    w = sp.sympify(w)
    signals = set(sig.e) | set(sig.e_dot)
    saturation = law.saturation_aware and sig.sat in w.free_symbols
    for atom, square in _norm_atoms(w, signals):
        r = sp.Dummy("r", nonnegative=True)
        w_r = w.xreplace({atom: r})
        if w_r.free_symbols & signals:
            continue                    # the switch reads the signals through more than this norm
        w_one = w_r.xreplace({sig.sat: 0}) if saturation else w_r     # where no actuator saturates
        return SwitchRegion(r, _norm_name(square, law), w_r, _threshold(w_one, r), saturation)
    return SwitchRegion(None, "", w, None, saturation)
