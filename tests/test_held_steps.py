"""The Dormand-Prince stepper of held intervals (runtime/held_steps.py), on problems with known solutions.

- its order: one step of a smooth nonlinear ODE errs O(h^6) locally, and its error
  estimate is O(h^5) (the difference of the 5th- and 4th-order solutions);
- an interval: the solution of a linear ODE with a constant input agrees with the
  matrix exponential to the tolerance asked, and the state at the interval's end is
  where it must be whatever step the interval began with;
- the step size carries over: the second interval of the same problem rejects no step;
- a stiff problem exhausts the step budget and is given back (None), never a wrong state;
- in a run, an interval left by the stepper is integrated by BDF, and the run says so.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from auvrac.runtime import held_steps
from auvrac.runtime.held_steps import STEPS_PER_INTERVAL, HeldStepper, stepper


def dae_of(rhs, nx: int, np_: int = 1, nu: int = 1) -> ca.Function:
    """A DAE function of the closed loop's signature, (t, x, z, p, u) -> (ode, alg, quad, zero)."""
    t, x, z = ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("z", 0)
    p, u = ca.SX.sym("p", np_), ca.SX.sym("u", nu)
    empty = ca.SX(0, 1)
    return ca.Function("dae", [t, x, z, p, u], [rhs(t, x, p, u), empty, empty, empty],
                       ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"])


def pendulum(t, x, p, u):
    """A forced pendulum: x'' = -p sin x + u + 0.3 cos t (smooth, nonlinear, time-varying)."""
    return ca.vertcat(x[1], -p[0] * ca.sin(x[0]) + u[0] + 0.3 * ca.cos(t))


def one_step(f: ca.Function, dae: ca.Function, h: float, x0: np.ndarray) -> tuple[np.ndarray, float]:
    k1 = dae(0.0, x0, [], 2.0, 0.1)[0]
    x, _, err = f(0.0, h, x0, k1, 2.0, 0.1, 1e-300, 1.0)       # weights 1: the error is the RMS estimate
    return np.asarray(x).ravel(), float(err)


def test_one_step_is_fifth_order_and_its_estimate_fourth():
    dae = dae_of(pendulum, 2)
    f = stepper(dae)
    x0 = np.array([0.7, -0.2])
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    exact = ca.integrator("exact", "cvodes", {"t": t, "x": x, "ode": pendulum(t, x, [2.0], [0.1])}, 0.0,
                          [0.05, 0.1], {"abstol": 1e-14, "reltol": 1e-14})
    reference = np.asarray(exact(x0=x0)["xf"]).T[::-1]         # at 0.1 s, then at 0.05 s
    errors, estimates = [], []
    for h, ref in zip((0.1, 0.05), reference, strict=True):
        x, estimate = one_step(f, dae, h, x0)
        errors.append(np.abs(x - ref).max())
        estimates.append(estimate)
    # halving h: the local error falls by 2^6 = 64 (5th order), the estimate by 2^5 = 32 (its 4th-order part)
    assert 40 < errors[0] / errors[1] < 100, errors
    assert 20 < estimates[0] / estimates[1] < 45, estimates


def test_an_interval_of_a_linear_ode_matches_the_matrix_exponential():
    A = np.array([[0.0, 1.0, 0.0], [-4.0, -0.4, 1.0], [0.0, 0.0, -2.0]])
    b = np.array([0.0, 1.0, 0.5])
    dae = dae_of(lambda t, x, p, u: ca.mtimes(ca.DM(A), x) + ca.DM(b) * u[0] * p[0], 3)
    x0, u, dt = np.array([1.0, 0.0, -1.0]), 0.8, 0.37
    # x(dt) = e^{A dt} x0 + A^-1 (e^{A dt} - I) b u (A is invertible)
    E = expm(A * dt)
    exact = E @ x0 + np.linalg.solve(A, (E - np.eye(3)) @ b * u)
    for rtol in (1e-4, 1e-7, 1e-10):
        held = HeldStepper(dae, rtol, rtol)
        x, stats = held.interval(x0, np.array([1.0]), np.array([u]), dt)
        assert stats["nsteps"] >= 1 and stats["nfevals"] == 1 + 6 * (stats["nsteps"] + stats["netfails"])
        # global error of one interval within a few local tolerances
        assert np.abs(x - exact).max() <= 10 * rtol * (np.abs(exact).max() + 1), (rtol, x - exact)


def test_the_step_size_carries_over_and_the_interval_ends_on_its_end():
    dae = dae_of(pendulum, 2)
    held = HeldStepper(dae, 1e-9, 1e-9)
    x0, p, u = np.array([0.7, -0.2]), np.array([2.0]), np.array([0.1])
    x1, first = held.interval(x0, p, u, 0.5)
    assert first["netfails"] >= 1                  # began with the whole interval as its step: too long
    carried = held.h
    assert 0 < carried < 0.5
    x2, second = held.interval(x1, p, u, 0.5)
    assert second["netfails"] == 0 and second["nsteps"] <= first["nsteps"]
    # the state at 0.5 s is where it is whatever step began: a fresh stepper over the second interval agrees
    again, _ = HeldStepper(dae, 1e-9, 1e-9).interval(x1, p, u, 0.5)
    np.testing.assert_allclose(x2, again, atol=1e-8)


def test_a_stiff_interval_is_given_back_not_integrated_wrong():
    dae = dae_of(lambda t, x, p, u: ca.vertcat(-p[0] * (x[0] - ca.cos(t)), -x[1]), 2)
    held = HeldStepper(dae, 1e-6, 1e-6)
    x, stats = held.interval(np.array([0.0, 1.0]), np.array([1e7]), np.array([0.0]), 1.0)
    assert x is None
    assert stats["nsteps"] + stats["netfails"] == STEPS_PER_INTERVAL
    # a state gone non-finite is never accepted either
    x, _ = HeldStepper(dae, 1e-6, 1e-6).interval(np.array([np.nan, 1.0]), np.array([1.0]), np.array([0.0]), 1.0)
    assert x is None


@pytest.mark.slow
def test_a_held_run_falls_back_to_bdf_where_the_stepper_gives_up(monkeypatch, ensured):
    from auvrac.runtime import integration
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.simulate import simulate

    sc = ensured(load_scenario("case2-saturated")).replace_run(duration=3.0)
    dopri = simulate(sc)
    assert [c["method"] for c in dopri.metadata["integrator"]["choices"]] == ["dopri"]
    assert dopri.metadata["integrator"]["options"]["dopri"]["pair"] == "Dormand-Prince 5(4)"
    monkeypatch.setattr(held_steps, "STEPS_PER_INTERVAL", 0)        # the stepper gives every interval up
    monkeypatch.setattr(integration, "STEPS_PER_INTERVAL", 0)
    fallen = simulate(sc)
    choices = fallen.metadata["integrator"]["choices"]
    assert [c["method"] for c in choices] == ["dopri", "bdf"] and "turned stiff" in choices[1]["reason"]
    assert fallen.status == 0 and fallen.stats["njevals"] > 0
    bdf = simulate(sc.replace_run(method="bdf"))
    np.testing.assert_allclose(fallen.y, bdf.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fallen.y, dopri.y, rtol=0, atol=1e-3 * np.abs(dopri.y).max())
