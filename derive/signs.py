"""Decide the sign of an expression under the problem's assumptions: SymPy, then z3.

An obligation such as ``alpha_hat ||S_r|| ||S|| + c(t) > 0`` is decided in
two ways, and the decision records which engine decided it:

1. SymPy's assumptions, after abstraction: proven-nonnegative symbols and
   norms (square roots of non-negative expressions) become non-negative
   symbols, exponentials positive ones. SymPy's answer is sound when it is
   True; it often cannot decide.
2. z3's nonlinear real arithmetic (nlsat): the negated claim with the same
   atoms as real variables under their constraints (a norm a with a >= 0 and
   a^2 = its argument, an exponential > 0, a proven weight in [0, 1]);
   ``unsat`` proves the claim for all values, ``sat`` refutes it with a
   model, anything else leaves it undecided.

Abstracting an atom by a variable with weaker constraints over-approximates
the set of values, so a proof stays a proof (a refutation may be spurious
and is only reported as such).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

__all__ = ["Facts", "Decision", "decide", "Z3Problem", "z3_available"]

try:  # z3-solver is a dependency; its absence is reported, not fatal
    import z3
except ImportError:  # pragma: no cover
    z3 = None


def z3_available() -> bool:
    """Whether the z3 engine can be used."""
    return z3 is not None


@dataclass(frozen=True)
class Facts:
    """What is known besides the symbols' own assumptions.

    Attributes
    ----------
    nonnegative : frozenset of Symbol
        Symbols proven >= 0 (e.g. alpha_hat, by forward invariance).
    unit_interval : tuple of Expr
        Expressions proven to lie in [0, 1] (dead-zone weights).
    positive : frozenset of Symbol
        Symbols proven > 0.
    """

    nonnegative: frozenset = field(default_factory=frozenset)
    unit_interval: tuple = ()
    positive: frozenset = field(default_factory=frozenset)

    def with_nonnegative(self, *symbols: sp.Symbol) -> Facts:
        """These facts and ``symbols >= 0``."""
        return Facts(self.nonnegative | set(symbols), self.unit_interval, self.positive)

    def with_unit_interval(self, *exprs: sp.Expr) -> Facts:
        """These facts and ``0 <= expr <= 1``."""
        return Facts(self.nonnegative, self.unit_interval + tuple(exprs), self.positive)


@dataclass(frozen=True)
class Decision:
    """The outcome of deciding a sign.

    Attributes
    ----------
    proved : bool
    refuted : bool
        True when an engine found values violating the claim.
    engine : str
        ``"sympy"``, ``"z3"``, ``"sympy, z3"`` or ``""``.
    detail : str
        A witness for a refutation, or why it stayed undecided.
    """

    proved: bool
    refuted: bool = False
    engine: str = ""
    detail: str = ""


_RELATIONS = (">= 0", "> 0", "<= 0", "< 0")


def _sympy_abstract(expr: sp.Expr, facts: Facts) -> sp.Expr:
    """Replace what SymPy cannot reason about by symbols carrying the known signs."""
    replacements = {}
    for s in expr.free_symbols:
        if s in facts.positive:
            replacements[s] = sp.Dummy(s.name, positive=True)
        elif s in facts.nonnegative:
            replacements[s] = sp.Dummy(s.name, nonnegative=True)
    out = expr.xreplace(replacements)
    atoms = {}
    for p in out.atoms(sp.Pow):
        if p.exp == sp.S.Half:
            base = p.base
            if base.is_positive:
                atoms[p] = sp.Dummy("norm", positive=True)
            elif base.is_nonnegative:
                atoms[p] = sp.Dummy("norm", nonnegative=True)
    for f in out.atoms(sp.exp):
        atoms[f] = sp.Dummy("exp", positive=True)
    return out.xreplace(atoms) if atoms else out


def _sympy_decide(expr: sp.Expr, relation: str, facts: Facts) -> bool | None:
    e = _sympy_abstract(sp.sympify(expr), facts)
    checks = {">= 0": e.is_nonnegative, "> 0": e.is_positive, "<= 0": e.is_nonpositive, "< 0": e.is_negative}
    if checks[relation]:
        return True
    opposite = {">= 0": e.is_negative, "> 0": e.is_nonpositive, "<= 0": e.is_positive, "< 0": e.is_nonnegative}
    if opposite[relation]:
        return False
    return None


class Z3Problem:
    """SymPy expressions translated to z3 reals, with the constraints of their atoms.

    Parameters
    ----------
    facts : Facts
    """

    def __init__(self, facts: Facts | None = None) -> None:
        if z3 is None:  # pragma: no cover
            raise RuntimeError("z3-solver is not installed (pip install z3-solver)")
        self.facts = facts or Facts()
        self.vars: dict = {}
        self.memo: dict = {}
        self.constraints: list = []
        for w in self.facts.unit_interval:
            v = self.expr(w)
            self.constraints += [v >= 0, v <= 1]

    def var(self, s: sp.Symbol):
        """The z3 real of a SymPy symbol, with its sign assumptions as constraints."""
        if s not in self.vars:
            v = z3.Real(f"{s.name}_{len(self.vars)}")
            self.vars[s] = v
            if s.is_positive or s in self.facts.positive:
                self.constraints.append(v > 0)
            elif s.is_nonnegative or s in self.facts.nonnegative:
                self.constraints.append(v >= 0)
            elif s.is_negative:
                self.constraints.append(v < 0)
            elif s.is_nonpositive:
                self.constraints.append(v <= 0)
        return self.vars[s]

    def _atom(self, e: sp.Expr, lo=None, hi=None, positive=False):
        v = z3.Real(f"atom_{len(self.memo)}")
        if positive:
            self.constraints.append(v > 0)
        if lo is not None:
            self.constraints.append(v >= lo)
        if hi is not None:
            self.constraints.append(v <= hi)
        return v

    def expr(self, e):
        """Translate a SymPy expression (or relational) to z3."""
        e = sp.sympify(e)
        if e in self.memo:
            return self.memo[e]
        out = self._build(e)
        self.memo[e] = out
        return out

    def _build(self, e):
        if e.is_Rational:
            return z3.RealVal(f"{e.p}/{e.q}")
        if e.is_Float:
            fr = Fraction(float(e))
            return z3.RealVal(f"{fr.numerator}/{fr.denominator}")
        if e.is_Symbol:
            return self.var(e)
        if e is sp.true or e is sp.false:
            return z3.BoolVal(e is sp.true)
        if e.is_Add:
            return z3.Sum([self.expr(a) for a in e.args])
        if e.is_Mul:
            out = self.expr(e.args[0])
            for a in e.args[1:]:
                out = out * self.expr(a)
            return out
        if e.is_Pow:
            return self._pow(e)
        if isinstance(e, sp.exp):
            return self._atom(e, positive=True)
        if isinstance(e, (sp.sin, sp.cos)):
            return self._atom(e, lo=-1, hi=1)
        for kind, build in self._BUILDERS:
            if isinstance(e, kind):
                return build(self, e)
        return self._atom(e)

    def _pow(self, e):
        base, exp = e.args
        if exp.is_Integer:
            n = int(exp)
            b = self.expr(base)
            if n == 0:
                return z3.RealVal(1)
            power = b
            for _ in range(abs(n) - 1):
                power = power * b
            if n < 0:
                self.constraints.append(b != 0)
                return 1 / power
            return power
        if exp == sp.S.Half:
            b = self.expr(base)
            a = self._atom(e, lo=0)
            self.constraints.append(a * a == b)
            return a
        if exp == -sp.S.Half:
            b = self.expr(base)
            a = self._atom(e, positive=True)
            self.constraints.append(a * a * b == 1)
            return a
        return self._atom(e)

    def _abs(self, e):
        a = self.expr(e.args[0])
        return z3.If(a >= 0, a, -a)

    def _piecewise(self, e):
        out = None
        for value, cond in reversed(e.args):
            v = self.expr(value)
            out = v if out is None else z3.If(self.expr(cond), v, out)
        return out

    def _extremum(self, e):
        out = self.expr(e.args[0])
        for a in e.args[1:]:
            b = self.expr(a)
            out = z3.If(out >= b, out, b) if isinstance(e, sp.Max) else z3.If(out <= b, out, b)
        return out

    def _relation(self, e):
        lhs, rhs = self.expr(e.lhs), self.expr(e.rhs)
        return {sp.StrictGreaterThan: lambda: lhs > rhs, sp.GreaterThan: lambda: lhs >= rhs,
                sp.StrictLessThan: lambda: lhs < rhs, sp.LessThan: lambda: lhs <= rhs,
                sp.Eq: lambda: lhs == rhs}[type(e)]()

    def _logic(self, e):
        if isinstance(e, sp.Not):
            return z3.Not(self.expr(e.args[0]))
        return (z3.And if isinstance(e, sp.And) else z3.Or)([self.expr(a) for a in e.args])

    #: SymPy constructs translated by a method of their own (checked in order).
    _BUILDERS = ((sp.Abs, _abs), (sp.Piecewise, _piecewise), ((sp.Max, sp.Min), _extremum),
                 ((sp.StrictGreaterThan, sp.GreaterThan, sp.StrictLessThan, sp.LessThan, sp.Eq), _relation),
                 ((sp.And, sp.Or, sp.Not), _logic))

    def add_definiteness(self) -> None:
        """For each declared positive (semi-)definite matrix whose off-diagonal entries occur: its
        principal minors of order <= 3 on the indices that occur, > 0 (>= 0): what z3 needs to know
        that P_00 P_11 - P_01^2, a denominator of P^-1, is not zero."""
        from .matrices import declared_blocks, principal_minors

        for block, kind in declared_blocks(set(self.vars)):
            for minor in principal_minors(block):
                v = self.expr(minor)
                self.constraints.append(v > 0 if kind == "positive definite" else v >= 0)

    def check(self, claims: Iterable, timeout_ms: int = 4000) -> tuple[str, object]:
        """``"proved"``, ``"refuted"`` or ``"unknown"`` for the conjunction of ``claims``, and a model."""
        translated = [self.expr(c) for c in claims]
        self.add_definiteness()
        solver = z3.Solver()
        solver.set("timeout", timeout_ms)
        solver.add(*self.constraints)
        solver.add(z3.Not(z3.And(translated)) if len(translated) != 1 else z3.Not(translated[0]))
        result = solver.check()
        if result == z3.unsat:
            return "proved", None
        if result == z3.sat:
            return "refuted", solver.model()
        return "unknown", solver.reason_unknown()


def _relation(expr: sp.Expr, relation: str) -> sp.Basic:
    return {">= 0": sp.GreaterThan, "> 0": sp.StrictGreaterThan, "<= 0": sp.LessThan,
            "< 0": sp.StrictLessThan}[relation](expr, 0, evaluate=False)


def decide(expr: sp.Expr, relation: str, facts: Facts | None = None, smt: bool = True,
           assumptions: Iterable = (), timeout_ms: int = 4000) -> Decision:
    """Decide ``expr <relation>`` for all values allowed by the assumptions.

    Parameters
    ----------
    expr : Expr
    relation : str
        One of ``">= 0"``, ``"> 0"``, ``"<= 0"``, ``"< 0"``.
    facts : Facts, optional
    smt : bool
        Also ask z3 (always when SymPy cannot decide).
    assumptions : iterable of relational
        Extra hypotheses (e.g. ``r >= epsilon + width``).
    timeout_ms : int
        z3's time limit.

    Returns
    -------
    Decision
    """
    if relation not in _RELATIONS:
        raise ValueError(f"relation must be one of {_RELATIONS}")
    facts = facts or Facts()
    assumptions = list(assumptions)
    engines = []
    by_sympy = _sympy_decide(expr, relation, facts) if not assumptions else None
    if by_sympy is True:
        engines.append("sympy")
    if by_sympy is False:
        return Decision(False, True, "sympy", "SymPy decides the opposite from the assumptions")
    if (smt or by_sympy is None) and z3 is not None:
        problem = Z3Problem(facts)
        for a in assumptions:
            problem.constraints.append(problem.expr(a))
        status, info = problem.check([_relation(sp.sympify(expr), relation)], timeout_ms)
        if status == "proved":
            engines.append("z3")
        elif status == "refuted" and by_sympy is None:
            return Decision(False, True, "z3", f"z3 finds values where it fails: {_model_text(problem, info)}")
        elif by_sympy is None:
            return Decision(False, False, "", f"undecided (z3: {info})")
    if engines:
        return Decision(True, False, ", ".join(engines))
    return Decision(False, False, "", "undecided (SymPy cannot decide it; z3 is not installed)")


def _model_text(problem: Z3Problem, model, limit: int = 8) -> str:
    parts = []
    for s, v in problem.vars.items():
        value = model.eval(v, model_completion=True)
        parts.append(f"{s} = {value}")
        if len(parts) >= limit:
            break
    return ", ".join(parts)
