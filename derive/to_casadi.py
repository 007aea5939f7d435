"""SymPy expressions to CasADi SX, keeping shared subexpressions.

Square roots of arguments SymPy knows to be non-negative (norms) get a
derivative of 0 at 0 instead of nan (see ``_safe_sqrt``).

A memoised walk over the SymPy tree: every distinct subexpression becomes one
SX node, so the sharing SymPy has (structural hashing) carries over to the
CasADi graph. This avoids ``lambdify``'s pitfalls with CasADi (a printer that
emits ``math.sin``, which returns nan on SX; SymPy numbers multiplied into SX;
``sign``/``Piecewise``/``Max`` without a mapping): each SymPy function has an
explicit CasADi counterpart here, and anything else is an error that names it.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping

import casadi as ca
import sympy as sp

__all__ = ["SympyToCasadi", "UnsupportedExpressionError"]


class UnsupportedExpressionError(ValueError):
    """A SymPy construct has no CasADi mapping."""


_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.Abs: ca.fabs, sp.sign: ca.sign, sp.tanh: ca.tanh, sp.asin: ca.asin, sp.acos: ca.acos,
    sp.atan: ca.atan, sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.erf: ca.erf,
}
_RELATIONS = {
    sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b,
    sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
}
#: n-ary SymPy functions folded pairwise.
_FOLDS = {sp.Max: ca.fmax, sp.Min: ca.fmin, sp.And: ca.logic_and, sp.Or: ca.logic_or}


def _safe_sqrt(s: ca.SX) -> ca.SX:
    """sqrt of a non-negative argument whose derivative at 0 is 0, not nan.

    ``sqrt(x^T x)`` (a norm) has the derivative x/||x||, 0/0 at x = 0, and
    CVODES stalls on the nan Jacobian. Both branches of ``if_else`` are
    evaluated, so the argument of the inner sqrt is kept at 1 where s = 0;
    the value is exactly sqrt(s) everywhere, and the derivative at 0 is the
    subgradient 0.
    """
    positive = s > 0
    return ca.if_else(positive, ca.sqrt(ca.if_else(positive, s, 1.0)), 0.0)


class SympyToCasadi:
    """Translate SymPy expressions to SX over a fixed symbol map.

    Parameters
    ----------
    symbols : mapping of sympy.Symbol to casadi.SX
        Every free symbol of the expressions must be a key.
    """

    def __init__(self, symbols: Mapping[sp.Symbol, ca.SX]) -> None:
        self._memo: dict[sp.Basic, ca.SX] = dict(symbols)

    def matrix(self, expr: sp.MatrixBase) -> ca.SX:
        """Translate a SymPy matrix, entry by entry, to a dense SX of the same shape."""
        rows, cols = expr.shape
        out = ca.SX(rows, cols)
        for i in range(rows):
            for j in range(cols):
                out[i, j] = self.scalar(expr[i, j])
        return out

    def scalar(self, expr: sp.Basic) -> ca.SX:
        """Translate one SymPy scalar expression."""
        limit = sys.getrecursionlimit()
        sys.setrecursionlimit(max(limit, 20000))
        try:
            return self._convert(sp.sympify(expr))
        finally:
            sys.setrecursionlimit(limit)

    def _convert(self, e: sp.Basic) -> ca.SX:
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        out = self._build(e)
        self._memo[e] = out
        return out

    def _build(self, e: sp.Basic) -> ca.SX:
        if e.is_Number or e is sp.pi or e.is_Symbol:
            return self._atom(e)
        if e.is_Add:
            total = self._convert(e.args[0])
            for a in e.args[1:]:
                total = total + self._convert(a)
            return total
        if e.is_Mul:
            return self._mul(e)
        if e.is_Pow:
            return self._pow(e)
        func = type(e)
        if func in _UNARY:
            return _UNARY[func](self._convert(e.args[0]))
        if func is sp.atan2:
            return ca.atan2(self._convert(e.args[0]), self._convert(e.args[1]))
        if func in _RELATIONS:
            return _RELATIONS[func](self._convert(e.args[0]), self._convert(e.args[1]))
        if func in _FOLDS:
            acc = self._convert(e.args[0])
            for a in e.args[1:]:
                acc = _FOLDS[func](acc, self._convert(a))
            return acc
        if e is sp.true or e is sp.false:
            return ca.SX(1.0 if e is sp.true else 0.0)
        if func is sp.Piecewise:
            return self._piecewise(e)
        raise UnsupportedExpressionError(
            f"no CasADi mapping for SymPy {func.__name__} (in {str(e)[:80]}); add one to "
            "auvrac/derive/to_casadi.py")

    @staticmethod
    def _atom(e: sp.Basic) -> ca.SX:
        if e is sp.pi:
            return ca.SX(float(sp.pi))
        if e.is_Symbol:
            raise UnsupportedExpressionError(f"free symbol {e} has no CasADi counterpart; "
                                             "it must be a function input")
        if e in (sp.nan, sp.zoo, sp.oo, -sp.oo):
            raise UnsupportedExpressionError(f"non-finite number {e} in an expression")
        return ca.SX(float(e))

    def _mul(self, e: sp.Mul) -> ca.SX:
        numeric = [a for a in e.args if a.is_Number]
        factors = [a for a in e.args if not a.is_Number]
        product = self._convert(factors[0])
        for a in factors[1:]:
            product = product * self._convert(a)
        for a in numeric:  # SymPy keeps at most one numeric factor in front
            product = ca.SX(float(a)) * product
        return product

    def _pow(self, e: sp.Pow) -> ca.SX:
        base, exponent = e.args
        b = self._convert(base)
        if exponent.is_Integer:
            n = int(exponent)
            if n == 2:
                return b * b
            if n == -1:
                return 1 / b
            if n < 0:
                return 1 / (b ** (-n))
            return b**n
        if exponent == sp.S.Half:
            return _safe_sqrt(b) if base.is_nonnegative else ca.sqrt(b)
        if exponent == -sp.S.Half:
            return 1 / ca.sqrt(b)
        return b ** self._convert(exponent)

    def _piecewise(self, e: sp.Piecewise) -> ca.SX:
        """Piecewise((v1, c1), (v2, c2), ..., (vn, True)) as nested if_else."""
        pieces = list(e.args)
        value, cond = pieces[-1]
        if cond is not sp.true:
            raise UnsupportedExpressionError(f"Piecewise without an 'otherwise' branch: {e}")
        acc = self._convert(value)
        for value, cond in reversed(pieces[:-1]):
            acc = ca.if_else(self._convert(cond), self._convert(value), acc)
        return acc
