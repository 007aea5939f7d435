"""derive/numeric.numpy_function against sympy.lambdify on the functions the verifier's expressions use."""

import doctest

import numpy as np
import sympy as sp

from auvrac.derive import numeric
from auvrac.derive.numeric import numpy_function


def test_examples_run():
    failures, tests = doctest.testmod(numeric)
    assert tests >= 1 and failures == 0


def test_agrees_with_lambdify_to_rounding():
    x, y, z = sp.symbols("x y z", real=True)
    w = sp.Symbol("w", positive=True)
    common = sp.sqrt(x**2 + y**2 + 1)
    exprs = [x * common / (w + common) - sp.exp(-w * z) * sp.Abs(y) + common**3,
             sp.Piecewise((x * y, x > 0), (z, True)) + sp.Max(x, y) + sp.tanh(z) * common,
             sp.Rational(1, 3) * x - 2 * y**2 * z + 7]
    rng = np.random.default_rng(3)
    args = [rng.standard_normal(500), rng.standard_normal(500), rng.standard_normal(500), rng.lognormal(0, 1, 500)]
    ours = numpy_function([x, y, z, w], exprs)(*args)
    theirs = sp.lambdify([x, y, z, w], exprs, "numpy")(*args)
    for a, b in zip(ours, theirs, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
