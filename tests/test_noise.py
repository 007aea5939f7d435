"""Case I's noise response against a prediction derived here, and a value of rho that matters.

Per axis the closed loop is, to first order, M S_dot = -K' S - k e + d and e_dot = -e + S
with K' = K + 1/(2 rho) (tau_s = S/(2 rho) adds to K S; the adaptive terms add a little
more damping) and k the hydrostatic stiffness the controller leaves in d (z_g W in roll and
pitch, 0 elsewhere). For white noise of two-sided intensity q the stationary covariance P
of (e, S) solves A P + P A^T + B q B^T = 0 (scipy's Lyapunov solver): RMS(e) = sqrt(P[0, 0]).
"""

import dataclasses

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from auvrac.app.study import SETTLE_TIME, noise_rms_prediction
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate

pytestmark = pytest.mark.slow
ATTITUDE = (3, 4, 5)


def predicted_rms(K, M, q, k=0.0):
    A = np.array([[-1.0, 1.0], [-k / M, -K / M]])
    B = np.array([[0.0], [1.0 / M]])
    P = solve_continuous_lyapunov(A, -q * B @ B.T)
    return float(np.sqrt(P[0, 0]))


def test_the_studys_closed_form_is_the_lyapunov_solution():
    sc = load_scenario("case1-rho1")
    M = np.array([6020.3, 9548.7, 23319.8, 4129.0, 49133.6, 20696.3])
    ours = noise_rms_prediction(sc, M)
    K, q = np.diag(sc.controller.K), sc.disturbance.noise_intensity
    expected = [predicted_rms(K[i], M[i], q[i]) for i in range(6)]
    np.testing.assert_allclose(ours, expected, rtol=1e-10)


def stiffness(scenario):
    """Hydrostatic stiffness per axis (N m/rad in roll and pitch): z_g W - z_b B, from the raw file."""
    from auvrac.core.vehicle import vehicle_path

    from raw_vehicle import read_raw_vehicle

    v = read_raw_vehicle(vehicle_path(scenario.vehicle))
    k = v.r_g[2] * v.W - v.r_b[2] * v.B
    return np.array([0, 0, 0, k, k, 0.0])


def _run(scenario):
    r = simulate(scenario)
    assert r.success, r.message
    after = r.t >= SETTLE_TIME
    M = np.array([np.diag(m) for m in r["M_eta"][after]]).mean(axis=0)
    return r, np.sqrt((r["e"][:, after] ** 2).mean(axis=1)), M


def test_measured_noise_response_matches_the_prediction(ensured):
    # 80 s after settling, correlation times ~1 s: the RMS estimate's spread is ~15 %;
    # the adaptive terms only add damping, so the measurement lies a little below.
    scenario = ensured(load_scenario("case1-rho1"))
    _, rms, M = _run(scenario)
    K, q, rho = np.diag(scenario.controller.K), scenario.disturbance.noise_intensity, scenario.controller.rho
    k = stiffness(scenario)
    for i in ATTITUDE:
        expected = predicted_rms(K[i] + 1 / (2 * rho), M[i], q[i], k[i])
        assert 0.6 * expected < rms[i] < 1.3 * expected, (i, rms[i], expected)


def test_a_small_rho_attenuates_by_the_predicted_factor(ensured):
    # rho = 1e-4: tau_s adds 1/(2 rho) = 5000 N m/rad to gains of 8300-98000, a change the
    # noise response shows. Same noise both times: the measured ratio follows the predicted one.
    base = ensured(load_scenario("case1-rho1"))
    small = dataclasses.replace(base, controller=dataclasses.replace(base.controller, rho=1e-4))
    _, rms_1, M = _run(base)
    _, rms_small, _ = _run(small)
    K, q = np.diag(base.controller.K), base.disturbance.noise_intensity
    k = stiffness(base)
    for i in ATTITUDE:
        predicted = (predicted_rms(K[i] + 5000.0, M[i], q[i], k[i])
                     / predicted_rms(K[i] + 0.5, M[i], q[i], k[i]))
        measured = rms_small[i] / rms_1[i]
        assert measured == pytest.approx(predicted, rel=0.05), (i, measured, predicted)
        assert predicted < 0.97  # the effect is real, not round-off


def test_the_noise_seed_selects_the_realisation():
    # Same seed, same samples (a run is reproducible from its file); another seed, another
    # realisation with the same statistics: mean ~ 0 and variance q / dt per axis.
    from auvrac.runtime.inputs import noise_inputs

    dist = load_scenario("case1-rho1").disturbance
    grid = np.arange(0.0, 200.0 + 1e-9, 0.05)
    a = noise_inputs(dist, grid)
    np.testing.assert_array_equal(a, noise_inputs(dist, grid))
    other = noise_inputs(dataclasses.replace(dist, noise_seed=dist.noise_seed + 1), grid)
    live = dist.noise_intensity > 0
    assert np.all(np.abs(a - other)[live, 1:].max(axis=1) > 0)
    on = grid[1:] > dist.noise_onset
    for x in (a, other):
        z = x[live, 1:][:, on] / np.sqrt(dist.noise_intensity[live, None] / 0.05)
        assert np.all(np.abs(z.mean(axis=1)) < 5 / np.sqrt(z.shape[1]))          # 5 standard errors
        assert np.all(np.abs(z.var(axis=1) - 1) < 5 * np.sqrt(2 / z.shape[1]))
