"""SymPy -> CasADi translation: every mapped construct, exactly, and no silent nan."""

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from auvrac.derive.to_casadi import SympyToCasadi, UnsupportedExpressionError

x, y = sp.symbols("x y", real=True)
X, Y = ca.SX.sym("x"), ca.SX.sym("y")

CASES = [
    sp.sin(x) * y**2 / 3 + sp.Rational(1, 7) * x,
    sp.Abs(x) * sp.sign(y),
    sp.Max(x, y, 0) - sp.Min(x, 2 * y),
    1 / sp.sqrt(x**2 + 1),
    sp.Piecewise((x, x > 1), (y, sp.And(x <= 1, y > 0)), (0, True)),
    sp.tan(x) * sp.cos(y) - sp.exp(-x) * sp.pi,
    x**-3 + x**5 - sp.Float("1e-3") * y,
    (x**2 + 1) ** sp.Rational(3, 2) + sp.atan2(y, x) + sp.tanh(x) + sp.log(x**2 + 2),
    -x,
]


@pytest.mark.parametrize("expr", CASES, ids=range(len(CASES)))
def test_translation_matches_sympy(expr):
    f = ca.Function("f", [X, Y], [SympyToCasadi({x: X, y: Y}).scalar(expr)])
    rng = np.random.default_rng(0)
    for a, b in rng.uniform(-2, 2, (50, 2)):
        if abs(a) < 1e-3:
            continue
        expected = float(expr.subs({x: a, y: b}).evalf(20))
        got = float(f(a, b))
        assert np.isfinite(got)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_shared_subexpressions_are_shared():
    common = sp.sin(x) * sp.cos(y) + x * y
    expr = common**2 + 3 * common + sp.exp(common)
    f = ca.Function("f", [X, Y], [SympyToCasadi({x: X, y: Y}).scalar(expr)])
    g = ca.Function("g", [X, Y], [SympyToCasadi({x: X, y: Y}).scalar(common)])
    assert f.n_instructions() < 3 * g.n_instructions()


def test_unsupported_and_free_symbols_are_errors():
    z = sp.Symbol("z")
    with pytest.raises(UnsupportedExpressionError, match="free symbol z"):
        SympyToCasadi({x: X}).scalar(x + z)
    with pytest.raises(UnsupportedExpressionError, match="no CasADi mapping"):
        SympyToCasadi({x: X}).scalar(sp.gamma(x))
