"""Linearisation of the generated model and the LQR baseline's gain.

A and B come from CasADi's algorithmic derivatives of the serialised model;
they are checked against central finite differences of the compiled C
forward dynamics (an independent evaluation path), and the LQR gain against
the Riccati equation's defining property (a stable closed loop) and its
mapping onto the laws' signals [e; e_dot].
"""

import re

import numpy as np
import pytest

from auvrac.core.errors import BadInputError
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.linearize import frequency_response, linearize, lqr_feedback

from conftest import VEHICLES


def _fd(model, p, eta, nu, v, compensated, h=1e-6):
    f, J, g = (model.function(q) for q in ("forward_dynamics", "J", "g_eta"))

    def rhs(x, u):
        e, n = x[:6], x[6:]
        tau = np.array(J(e)).T @ (np.array(g(e, p)).ravel() + u) if compensated else u
        a, b = f(e, n, tau, p)
        return np.r_[np.array(a).ravel(), np.array(b).ravel()]

    x0 = np.r_[eta, nu]
    A = np.column_stack([(rhs(x0 + h * d, v) - rhs(x0 - h * d, v)) / (2 * h) for d in np.eye(12)])
    B = np.column_stack([(rhs(x0, v + h * d) - rhs(x0, v - h * d)) / (2 * h) for d in np.eye(6)])
    return A, B


@pytest.mark.parametrize("name", VEHICLES)
@pytest.mark.parametrize("compensated", [False, True])
def test_jacobians_match_finite_differences_of_the_compiled_model(loaded_model, name, compensated):
    vehicle = load_vehicle(name)
    model = loaded_model(name)
    p = model.parameter_vector("p", vehicle.nominal_values())
    rng = np.random.default_rng(3)
    eta = np.r_[rng.normal(0, 5, 3), rng.uniform(-0.4, 0.4, 3)]
    nu = np.r_[rng.normal(0, 0.5, 3), rng.normal(0, 0.1, 3)]
    tau = rng.normal(0, 100, 6)
    A, B, C, D = linearize(model, p, eta, nu, tau, gravity_compensated=compensated, trim=False)   # any point
    A_fd, B_fd = _fd(model, p, eta, nu, np.zeros(6) if compensated else tau, compensated)
    # central differences: error ~ h^2 f''' + eps f / h, about 1e-7 of the entries' scale here
    np.testing.assert_allclose(A, A_fd, atol=1e-6 * max(np.abs(A).max(), 1.0))
    np.testing.assert_allclose(B, B_fd, atol=1e-6 * max(np.abs(B).max(), 1e-3))
    np.testing.assert_array_equal(C, np.eye(12))
    np.testing.assert_array_equal(D, np.zeros((12, 6)))
    # kinematics by hand: d eta_dot / d nu = J(eta)
    np.testing.assert_allclose(A[:6, 6:], np.array(model.function("J")(eta)), atol=1e-14)


def test_hover_is_a_trim_and_gravity_compensation_removes_the_restoring_stiffness(loaded_model):
    vehicle = load_vehicle("nps-auv2")
    model = loaded_model("nps-auv2")
    p = model.parameter_vector("p", vehicle.nominal_values())
    eta = np.array([0.0, 0.0, 5.0, 0.05, -0.1, 0.3])
    A, _, _, _ = linearize(model, p, eta)
    Ac, _, _, _ = linearize(model, p, eta, gravity_compensated=True)
    # at rest the damping and Coriolis terms vanish to first order in eta: d nu_dot / d eta is
    # the restoring stiffness -M^-1 dg/deta (nonzero in roll and pitch: BG > 0), which the
    # compensation removes
    assert np.abs(A[6:, 3:5]).max() > 1e-3
    np.testing.assert_allclose(Ac[6:, :6], 0.0, atol=1e-12)


def test_lqr_gain_stabilises_and_maps_onto_e_and_e_dot(loaded_model):
    vehicle = load_vehicle("nps-auv2")
    model = loaded_model("nps-auv2")
    p = model.parameter_vector("p", vehicle.nominal_values())
    sp_ = np.array([1.0, -2.0, 8.0, 0.0, 0.1, 0.5])
    Q, R = np.r_[np.full(6, 1e6), np.full(6, 1e4)], np.ones(6)
    K_lin = lqr_feedback(model, p, sp_, Q, R)
    A, B, _, _ = linearize(model, p, sp_, gravity_compensated=True)
    # v = K_lin [e; e_dot] with e = sp - eta, e_dot = -J nu equals -K [eta - sp; nu]
    J = np.array(model.function("J")(sp_))
    rng = np.random.default_rng(0)
    dx = rng.normal(size=12) * 1e-2
    e, e_dot = -dx[:6], -J @ dx[6:]
    v = K_lin @ np.r_[e, e_dot]
    K = np.hstack([K_lin[:, :6], K_lin[:, 6:] @ J])
    np.testing.assert_allclose(v, -K @ dx, rtol=1e-12)
    assert np.linalg.eigvals(A - B @ K).real.max() < 0
    # and it is the Riccati solution: K = R^-1 B^T P with P from A^T P + P A - P B R^-1 B^T P + Q = 0
    from scipy.linalg import solve_continuous_are

    P = solve_continuous_are(A, B, np.diag(Q), np.diag(R))
    np.testing.assert_allclose(K, B.T @ P, rtol=1e-9, atol=1e-9 * np.abs(K).max())


def test_singular_trim_is_bad_input(loaded_model):
    model = loaded_model("remus100")
    p = model.parameter_vector("p", load_vehicle("remus100").nominal_values())
    with pytest.raises(BadInputError, match="singularity"):
        linearize(model, p, np.array([0, 0, 0, 0, np.pi / 2, 0]))


def test_lqr_scenario_without_weights_names_the_key(tmp_path):
    from auvrac.core.errors import ScenarioError
    from auvrac.runtime.scenario import load_scenario, scenario_path

    text = scenario_path("case2").read_text().replace('law = "remark5"', 'law = "lqr"')
    path = tmp_path / "lqr.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == "controller.lqr_Q"


def test_as_statespace_wraps_or_says_how_to_install():
    import importlib.util

    from auvrac.runtime.linearize import as_statespace

    A, B, C, D = np.diag([-1.0, -2.0]), np.ones((2, 1)), np.eye(2), np.zeros((2, 1))
    if importlib.util.find_spec("control") is None:
        with pytest.raises(ImportError, match="pip install control"):
            as_statespace(A, B, C, D)
    else:
        ss = as_statespace(A, B, C, D)
        np.testing.assert_array_equal(ss.A, A)


def test_a_moving_trim_needs_the_force_that_holds_it(loaded_model):
    vehicle = load_vehicle("nps-auv2")
    model = loaded_model("nps-auv2")
    p = model.parameter_vector("p", vehicle.nominal_values())
    eta, nu = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]), np.array([1.5, 0, 0, 0, 0, 0])   # 1.5 m/s surge
    with pytest.raises(BadInputError, match="not an equilibrium") as info:
        linearize(model, p, eta, nu)
    hold = np.array([float(v) for v in re.search(r"= \[([^\]]*)\]", info.value.fix).group(1).split(",")])
    # the holding force is the drag at 1.5 m/s plus the restoring forces; with it the trim is one
    A, B, _, _ = linearize(model, p, eta, nu, tau=hold)
    assert hold[0] > 0 and np.isfinite(A).all()
    A2, B2, _, _ = linearize(model, p, eta, nu, tau="hold")            # the same trim, found by the call
    np.testing.assert_allclose(A2, A, rtol=1e-5, atol=1e-9)          # (the message rounds to 6 digits)
    # forward speed puts the surge drag's slope into A: d u_dot / d u = 2 X_u|u| |u| / (m - X_udot), by hand
    # from the file's dimensional values (to 1e-3: M^-1 couples surge weakly to the other axes)
    slope = 2 * vehicle.damping["X_u|u|"] * 1.5 / (vehicle.mass - vehicle.added_mass["X_udot"])
    assert A[6, 6] == pytest.approx(slope, rel=1e-3) and slope < 0
    with pytest.raises(BadInputError, match="not a force"):
        linearize(model, p, eta, nu, tau="hover")
    with pytest.raises(BadInputError, match="attitude turns"):
        linearize(model, p, eta, np.array([0, 0, 0, 0, 0, 0.1]), tau=np.zeros(6))


def test_frequency_response_of_a_damped_mass():
    # x = [z; w], m w_dot = -d w + u: H_z(j w) = 1 / (j w (m j w + d)), by hand
    m, d = 4.0, 3.0
    A, B = np.array([[0.0, 1.0], [0.0, -d / m]]), np.array([[0.0], [1.0 / m]])
    omega = np.array([0.01, 0.75, 10.0])
    H = frequency_response(A, B, np.eye(2), np.zeros((2, 1)), omega)
    np.testing.assert_allclose(H[:, 0, 0], 1 / (1j * omega * (m * 1j * omega + d)), rtol=1e-12)
    np.testing.assert_allclose(H[:, 1, 0], 1 / (m * 1j * omega + d), rtol=1e-12)
