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
    threshold : Expr or None
        w = 1 is claimed wherever r >= threshold.
    saturation : bool
        And no actuator saturated.
    """

    r: sp.Symbol | None
    norm_text: str
    w_r: sp.Expr
    threshold: sp.Expr | None
    saturation: bool

    @property
    def text(self) -> str:
        """The region in words."""
        parts = []
        if self.threshold is not None:
            parts.append(f"{self.norm_text} >= {sp.sstr(self.threshold)}")
        if self.saturation:
            parts.append("no actuator saturated")
        return " and ".join(parts) or "everywhere"

    def assumptions(self) -> list:
        """The region as relations on ``r`` (empty where it is everywhere)."""
        return [sp.GreaterThan(self.r, self.threshold)] if self.threshold is not None else []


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


def _threshold(w_r: sp.Expr, r: sp.Symbol) -> sp.Expr | None:
    """X where a branch of a Piecewise in ``w_r`` whose value is 1 holds for r >= X (or r > X).

    The branch's condition is solved for r where it is linear in it (a r + b >= 0 gives
    X = -b / a; the verifier then decides that w = 1 for r >= X, which fails if a < 0).
    """
    for pw in w_r.atoms(sp.Piecewise):
        for value, cond in pw.args:
            if sp.simplify(value - 1) != 0:
                continue
            if isinstance(cond, (sp.GreaterThan, sp.StrictGreaterThan)):
                f = cond.lhs - cond.rhs
            elif isinstance(cond, (sp.LessThan, sp.StrictLessThan)):
                f = cond.rhs - cond.lhs
            else:
                continue
            a = sp.diff(f, r)
            if a == 0 or a.has(r):
                continue
            return sp.simplify(r - f / a)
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
        return SwitchRegion(r, _norm_name(square, law), w_r, _threshold(w_r, r), saturation)
    return SwitchRegion(None, "", w, None, saturation)
