"""The slack recogniser's cheap pre-check (derive/slack.homogeneous_quadratic): it may only ever reject what the
exact check would reject, so every homogeneous quadratic (the only residuals a slack can be) passes it."""

import sympy as sp

from auvrac.derive.controllers import declare
from auvrac.derive.slack import homogeneous_quadratic

S0, S1, e0, th0 = sp.symbols("S0 S1 e0 th0", real=True)
k, c = sp.symbols("k c", positive=True)
a = sp.Symbol("a", real=True)
STATE = {S0, S1, e0, th0}


def test_homogeneous_quadratics_pass():
    for expr in (-k * S0**2 - c * e0**2, -(k + a**2) * (S0 - S1) ** 2 - sp.exp(a) * th0**2,
                 S0**4 / (S0**2 + S1**2),                      # homogeneous of degree 2, not a polynomial
                 -sp.sqrt(k) * sp.Abs(a) * S0 * e0 * c, sp.S.Zero,
                 (k * S0**2 + c * S0**2 - (k + c) * S0**2) + 2 * a * S1**2):
        assert homogeneous_quadratic(expr, STATE), expr


def test_the_point_respects_declared_signs():
    import random

    from auvrac.derive.slack import random_value

    rng = random.Random(0)
    signs = {"p": sp.Symbol("p", positive=True), "q": sp.Symbol("q", nonnegative=True),
             "m": sp.Symbol("m", negative=True), "w": sp.Symbol("w", nonpositive=True)}
    for _ in range(200):
        assert random_value(signs["p"], rng) > 0 and random_value(signs["q"], rng) > 0
        assert random_value(signs["m"], rng) < 0 and random_value(signs["w"], rng) < 0
    free = [random_value(a, rng) for _ in range(200)]
    assert min(free) < 0 < max(free)


def test_other_degrees_are_caught():
    for expr in (S0**3, S0 + S0**2, k, -k * S0**2 + 1e-3 * e0, sp.Abs(S0) * S0**2, sp.sqrt(S0**2 + 1) * S1**2):
        assert not homogeneous_quadratic(expr, STATE), expr


def test_a_larger_gain_is_still_a_slack():
    """2 K S instead of K S: the residual -S^T K S must reach the exact recogniser (the verifier accepts it)."""
    from auvrac.derive.verifier import verify_declaration

    def double_gain(sig):
        law = declare("theorem1", sig)
        return law.__class__(**{**law.__dict__, "tau_eta": law.tau_eta + sig.K * (sig.e_dot + sig.e)})

    cert = verify_declaration(double_gain, points=500, sizes=((1, 1), (2, 2)))
    identity = [s for s in cert.steps if s.step.startswith("decomposition")]
    assert cert.passed and identity and "slack" in identity[0].step, [str(s) for s in cert.steps]
