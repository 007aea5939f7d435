"""Equation-error identification (runtime/identification.py): the inverse dynamics against the
generated forward dynamics, exact recovery of every hydrodynamic coefficient from exact data,
the linearity check, the directions a log does not excite, and the differentiator."""

from __future__ import annotations

import numpy as np
import pytest

from auvrac.core.errors import BadInputError
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.identification import (
    inverse_dynamics,
    least_squares,
    nrmse,
    regressor,
    smooth_derivative,
)


def _motion(t: np.ndarray, seed: int, still: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A made-up log: eta, nu as sums of sines (seeded), nu_dot exact; axes in ``still`` do not move."""
    rng = np.random.default_rng(seed)
    amp = np.r_[0.5, 0.3, 0.3, 0.2, 0.2, 0.3] * rng.uniform(0.5, 1.5, 6)
    w = rng.uniform(0.2, 1.5, (6, 3))
    phase = rng.uniform(0, 2 * np.pi, (6, 3))
    nu = np.stack([amp[i] * np.sin(w[i][:, None] * t + phase[i][:, None]).sum(0) / 3 for i in range(6)])
    nu_dot = np.stack([amp[i] * (w[i][:, None] * np.cos(w[i][:, None] * t + phase[i][:, None])).sum(0) / 3
                       for i in range(6)])
    nu[list(still)] = 0.0
    nu_dot[list(still)] = 0.0
    eta = np.vstack([np.cumsum(nu[:3], axis=1) * (t[1] - t[0]), 0.3 * nu[3:]])       # any attitude < 90 deg
    return eta, nu, nu_dot


@pytest.mark.parametrize("name", ["remus100", "nps-auv2", "bluerov2-heavy"])
def test_inverse_dynamics_inverts_the_generated_forward_dynamics(loaded_model, name):
    model = loaded_model(name)
    v = load_vehicle(name)
    p = model.parameter_vector("p", v.nominal_values())
    t = np.linspace(0, 20, 201)
    eta, nu, nu_dot = _motion(t, 3)
    tau = inverse_dynamics(model, p, eta, nu, nu_dot)
    fd = model.function("forward_dynamics")
    for k in (0, 57, 200):
        _, back = fd(eta[:, k], nu[:, k], tau[:, k], p)
        np.testing.assert_allclose(np.array(back).ravel(), nu_dot[:, k], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["remus100", "nps-auv2", "bluerov2-heavy"])
def test_exact_data_give_back_every_hydrodynamic_coefficient(loaded_model, name):
    """Forces from the true model at exact nu_dot: each coefficient to 1e-7, intervals tight, none unexcited."""
    model = loaded_model(name)
    v = load_vehicle(name)
    values = v.nominal_values()
    names = [*v.added_mass, *v.damping, *(("Cd_y", "Cd_z") if v.cross_flow is not None else ())]
    t = np.linspace(0, 60, 1201)
    eta, nu, nu_dot = _motion(t, 7)
    tau = inverse_dynamics(model, model.parameter_vector("p", values), eta, nu, nu_dot)
    Phi, tau_0 = regressor(model, values, names, eta, nu, nu_dot)
    est = least_squares(Phi, tau.T.ravel() - tau_0, names)
    truth = np.array([values[c] for c in names])
    np.testing.assert_allclose(est.theta, truth, rtol=1e-7, atol=1e-9)
    assert est.samples == t.size and est.unexcited == [] and est.excited.all()
    assert np.all(est.interval[:, 0] <= est.interval[:, 1])


def test_a_log_without_sway_leaves_the_sway_terms_unexcited(loaded_model):
    model = loaded_model("remus100")
    v = load_vehicle("remus100")
    values = v.nominal_values()
    names = [*v.added_mass, *v.damping]
    t = np.linspace(0, 60, 1201)
    eta, nu, nu_dot = _motion(t, 11, still=(1,))              # no sway velocity, no sway acceleration
    tau = inverse_dynamics(model, model.parameter_vector("p", values), eta, nu, nu_dot)
    Phi, tau_0 = regressor(model, values, names, eta, nu, nu_dot)
    for typical in (None, np.array([values[c] for c in names])):       # unit columns, or the base's sizes
        est = least_squares(Phi, tau.T.ravel() - tau_0, names, typical)
        assert est.unexcited, "Y_vdot multiplies v_dot = 0 and the Coriolis terms in v = 0"
        assert not est.excited[names.index("Y_vdot")]
        assert est.excited[names.index("X_udot")] and est.excited[names.index("Z_wdot")]
        others = [k for k, c in enumerate(names) if c != "Y_vdot"]
        np.testing.assert_allclose(est.theta[others], [values[names[k]] for k in others], rtol=1e-7)


def test_a_coefficient_that_is_not_linear_is_refused(loaded_model):
    model = loaded_model("remus100")
    v = load_vehicle("remus100")
    t = np.linspace(0, 10, 101)
    eta, nu, nu_dot = _motion(t, 5)
    with pytest.raises(BadInputError, match="not linear in x_nose"):
        regressor(model, v.nominal_values(), ["x_nose"], eta, nu, nu_dot)


def test_the_differentiator_follows_a_sine_and_refuses_a_short_log():
    t = np.linspace(0, 20, 1001)
    y = np.vstack([np.sin(0.7 * t), np.cos(1.3 * t) + 0.1 * t])
    smooth, dy = smooth_derivative(t, y, 0.5)
    inner = slice(50, -50)
    np.testing.assert_allclose(smooth[:, inner], y[:, inner], atol=1e-4)
    np.testing.assert_allclose(dy[0, inner], 0.7 * np.cos(0.7 * t[inner]), atol=2e-4)
    np.testing.assert_allclose(dy[1, inner], -1.3 * np.sin(1.3 * t[inner]) + 0.1, atol=5e-4)
    with pytest.raises(BadInputError, match="fewer than"):
        smooth_derivative(t[:4], y[:, :4], 0.5)


def test_nrmse_is_rms_over_the_range():
    measured = np.array([[0.0, 1.0, 2.0, 3.0]])
    assert nrmse(measured, measured + 0.3)[0] == pytest.approx(0.1)
    assert nrmse(np.zeros((1, 4)), np.full((1, 4), 0.5))[0] == pytest.approx(0.5)
