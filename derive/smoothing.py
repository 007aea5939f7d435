"""The smoothing term c(t) of the laws: positive, integrable, or integrable up to a declared floor.

The proofs of Theorems 1 and 2 bound V_dot by a supply that contains c(t)
(paper eq. 16, 28); what they conclude needs more of c than c > 0:

- eq. (19) and its Theorem 2 analogue integrate the bound, so they need
  int_0^inf c(t) dt < inf. With c = delta exp(-sigma t) (erratum 2
  corrected) that is delta / sigma, for delta > 0 and sigma > 0. The printed
  c = delta exp(-sigma) is a constant: the pointwise inequality holds, its
  integral does not.
- A law sampled on a vehicle's computer cannot let c decay to 0 (its robust
  gain beta_hat^2 / c grows without bound): a declared floor c_min gives
  c(t) = delta exp(-sigma t) + c_min (a smooth upper bound of
  max(delta exp(-sigma t), c_min), at most twice it). Integrated, Theorem 2's
  bound then gives int_0^T (e^T K e + e_dot^T K e_dot) dt <= U(0) + 2 delta /
  sigma + 2 c_min T: an ultimate bound, the mean of e^T K e + e_dot^T K e_dot
  at most 2 c_min (c_min for Theorem 1 with d = 0), not convergence.

:func:`analyse_smoothing` rewrites c into sum_k A_k exp(-B_k t) + floor
(powers a^x as exp(x log a), a maximum of non-negative terms bounded by
their sum) and decides A_k >= 0, B_k > 0 and the floor's sign; the verifier
accepts a non-zero floor only where the law declares it (``c_floor``), so
that the claim it certifies says what the law gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .identity import powers_as_exp
from .signs import Facts, decide

__all__ = ["Smoothing", "analyse_smoothing"]


@dataclass(frozen=True)
class Smoothing:
    """c(t) decomposed: c <= sum A_k exp(-B_k t) + floor (equal unless c is a maximum).

    Attributes
    ----------
    recognised : bool
        Whether c has that form with A_k >= 0 and B_k > 0 decided.
    terms : tuple of (Expr, Expr)
        The (A_k, B_k).
    floor : Expr
        The part that does not decay (0 for an integrable c).
    integral : Expr
        int_0^inf of the decaying part, sum A_k / B_k.
    detail : str
        Why it is not recognised (empty when it is).
    engine : str
    """

    recognised: bool
    terms: tuple
    floor: sp.Expr
    integral: sp.Expr
    detail: str
    engine: str = ""

    @property
    def integrable(self) -> bool:
        """int_0^inf c dt < inf: recognised, with no floor."""
        return self.recognised and self.floor == 0


def _terms_of(c: sp.Expr, t: sp.Symbol) -> tuple[list, list, str]:
    """(decaying terms as (A, B), constant terms, problem) of c, c <= their sum."""
    decaying, constant = [], []
    for term in sp.Add.make_args(sp.expand(c)):
        if isinstance(term, sp.Max):                  # max(a, b, ...) <= a + b + ... for a, b >= 0
            d, k, problem = _terms_of(sp.Add(*term.args), t)
            if problem:
                return [], [], problem
            decaying += d
            constant += k
            continue
        if not term.has(t):
            constant.append(term)
            continue
        coeff, dependent = term.as_independent(t, as_Add=False)
        dependent = sp.powsimp(dependent, combine="exp")
        if not isinstance(dependent, sp.exp):
            return [], [], f"the term {sp.sstr(term)} is not a constant times exp(-B t)"
        arg = sp.expand(dependent.args[0])
        B = -sp.diff(arg, t)
        if B.has(t):
            return [], [], f"the exponent of {sp.sstr(term)} is not linear in t"
        A = coeff * sp.exp(sp.expand(arg + B * t))
        decaying.append((sp.simplify(A), B))
    return decaying, constant, ""


def analyse_smoothing(c: sp.Expr, t: sp.Symbol, facts: Facts | None = None) -> Smoothing:
    """Decompose c(t) and decide the signs its integral needs (see the module docstring).

    Parameters
    ----------
    c : Expr
        The law's c(t).
    t : Symbol
        Time, s.
    facts : Facts, optional
    """
    facts = facts or Facts()
    decaying, constant, problem = _terms_of(powers_as_exp(sp.sympify(c)), t)
    floor = sp.simplify(sp.Add(*constant))
    if problem:
        return Smoothing(False, (), floor, sp.S.Zero, problem)
    engines = set()
    for A, B in decaying:
        dA, dB = decide(A, ">= 0", facts), decide(B, "> 0", facts)
        engines |= {dA.engine, dB.engine}
        if not dA.proved:
            return Smoothing(False, tuple(decaying), floor, sp.S.Zero,
                             f"the coefficient {sp.sstr(A)} of exp(-({sp.sstr(B)}) t) is not shown >= 0")
        if not dB.proved:
            grows = decide(B, "< 0", facts, smt=False).proved or decide(B, "<= 0", facts, smt=False).proved
            how = "it grows or stays" if grows else "it is not shown to decay"
            return Smoothing(False, tuple(decaying), floor, sp.S.Zero,
                             f"its rate {sp.sstr(B)} in exp(-({sp.sstr(B)}) t) is not shown > 0: {how}")
    if floor != 0:
        d = decide(floor, ">= 0", facts)
        engines.add(d.engine)
        if not d.proved:
            return Smoothing(False, tuple(decaying), floor, sp.S.Zero,
                             f"its constant part {sp.sstr(floor)} is not shown >= 0")
    integral = sp.Add(*[A / B for A, B in decaying])
    return Smoothing(True, tuple(decaying), floor, integral, "", ", ".join(sorted(engines - {""})) or "structure")
