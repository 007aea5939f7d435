"""Every output of the exported package against a second computation: its reference filter
against the closed form of Fossen's third-order filter (eq. 12.12) and against the simulated
loop's filter; its estimates' rates against the simulated law's; its allocation against the
simulated loop's actuator commands."""

import numpy as np
import pytest
from scipy.linalg import expm

from auvrac.app.cli import main
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.controller import Controller
from auvrac.runtime.scenario import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]


@pytest.fixture(scope="module")
def package(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("export") / "nps_remark5"
    assert main(["export", "nps-auv2", "--law", "remark5", "--out", str(out), "--cache", str(cache_dir)]) == 0
    return out


def _filter_closed_form(x0: np.ndarray, r: float, w: float, z: float, t: float) -> np.ndarray:
    """[x, x_dot, x_ddot](t) of x''' = w^3 (r - x) - (2z + 1) w x'' - (2z + 1) w^2 x' (Fossen 2021 eq. 12.12)."""
    A = np.array([[0, 1, 0], [0, 0, 1], [-w**3, -(2 * z + 1) * w**2, -(2 * z + 1) * w]])
    steady = np.array([r, 0.0, 0.0])
    return steady + expm(A * t) @ (x0 - steady)


def test_the_packages_reference_filter_is_fossens_third_order_filter(package):
    ctl = Controller(package)
    rng = np.random.default_rng(11)
    omega, zeta = rng.uniform(0.2, 2.0, 6), rng.uniform(0.5, 1.5, 6)   # every axis its own: a swap shows
    eta0 = rng.uniform(-1, 1, 6) * [5, 5, 5, 0.3, 0.3, 1.0]
    setpoint = eta0 + rng.uniform(-1, 1, 6) * [3, 3, 3, 0.2, 0.2, 1.5]  # heading within pi: no wrap
    ctl.reference_start(eta0, setpoint, omega, zeta)
    dt = 0.01
    for k in range(1500):
        out = ctl.reference_step(dt)
        assert out["status"] == 0
        if k % 100:
            continue
        got = np.array([out["eta_des"], out["eta_des_dot"], out["eta_des_ddot"]])       # (3, 6)
        want = np.array([_filter_closed_form(np.array([eta0[i], 0, 0]), setpoint[i], omega[i], zeta[i], k * dt)
                         for i in range(6)]).T
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-7 * (1 + np.abs(setpoint - eta0).max()))


def test_the_packages_reference_filter_is_the_simulated_loops_at_random_states(package, cache_dir):
    loop = build_closed_loop(load_scenario("case2"), cache_dir)
    x_layout = loop.bundle.layout("x")
    dae = loop.bundle.function("dae")
    ctl = Controller(package)
    rng = np.random.default_rng(5)
    omega = loop.p[loop.bundle.layout("p").slice("ref.omega")]
    zeta = loop.p[loop.bundle.layout("p").slice("ref.zeta")]
    for _ in range(10):
        x = loop.x0.copy()
        setpoint = rng.uniform(-1, 1, 6) * [10, 10, 10, 0.3, 0.3, np.pi]
        for name, scale in (("filter", [5, 5, 5, 0.3, 0.3, 3.0]), ("filter_dot", 0.5), ("filter_ddot", 0.1)):
            x[x_layout.slice(name)] = rng.uniform(-1, 1, 6) * scale
        s = loop.segment_vector(0.0, 0.0, 0.0, setpoint)
        u = np.zeros(loop.bundle.layout("u").size)
        ode = np.array(dae.call({"t": 1.0, "x": x, "p": np.r_[loop.p, s], "u": u})["ode"]).ravel()
        ctl.reference_start(np.zeros(6), setpoint, omega, zeta)
        state = np.r_[x[x_layout.slice("filter")], x[x_layout.slice("filter_dot")], x[x_layout.slice("filter_ddot")]]
        ctl.filter.x[:] = state.tolist()
        dt = 1e-7
        out = ctl.reference_step(dt)
        np.testing.assert_array_equal(np.r_[out["eta_des"], out["eta_des_dot"], out["eta_des_ddot"]], state)
        rate = (np.array(ctl.filter.x[:]) - state) / dt
        want = np.r_[ode[x_layout.slice("filter")], ode[x_layout.slice("filter_dot")],
                     ode[x_layout.slice("filter_ddot")]]
        np.testing.assert_allclose(rate, want, rtol=1e-5, atol=1e-6 * np.abs(want).max())


def test_the_packages_estimates_move_as_the_simulated_laws(package, cache_dir):
    # alpha_hat and beta_hat with their dead zone (Remark 5), at random states inside and outside it
    loop = build_closed_loop(load_scenario("case2"), cache_dir)
    ctl = Controller(package)
    x_layout = loop.bundle.layout("x")
    outputs, dae = loop.bundle.function("outputs"), loop.bundle.function("dae")
    rng = np.random.default_rng(3)
    moved = 0
    for k in range(12):
        x = loop.x0.copy()
        spread = 0.01 if k % 2 else 1.0                 # inside the dead zone (||e|| < epsilon) and outside
        x[x_layout.slice("eta")] = rng.uniform(-1, 1, 6) * spread * [1, 1, 1, 0.1, 0.1, 0.3]
        x[x_layout.slice("nu")] = rng.uniform(-1, 1, 6) * spread * [0.3, 0.3, 0.3, 0.05, 0.05, 0.05]
        x[x_layout.slice("alpha_hat")] = rng.uniform(0, 50)
        x[x_layout.slice("beta_hat")] = rng.uniform(0, 500)
        t = rng.uniform(0, 50)
        s = loop.segment_vector(0.0, 0.0, 0.0, np.zeros(6))
        u = np.zeros(loop.bundle.layout("u").size)
        out = outputs.call({"t": t, "x": x, "p": loop.p, "s": s, "u": u, "p_true": loop.p_true})
        ode = np.array(dae.call({"t": t, "x": x, "p": np.r_[loop.p, s], "u": u})["ode"]).ravel()
        alpha, beta = float(x[x_layout.slice("alpha_hat")][0]), float(x[x_layout.slice("beta_hat")][0])
        ctl.set_state(t, x[x_layout.slice("theta_hat")], alpha, beta)
        dt = 1e-6
        res = ctl.step(x[x_layout.slice("eta")], x[x_layout.slice("nu")], *(np.array(out[k]).ravel() for k in
                       ("eta_des", "eta_des_dot", "eta_des_ddot")), dt)
        assert res["status"] == 0
        tau_eta = np.array(out["tau_eta"]).ravel()
        np.testing.assert_allclose(res["tau_eta"], tau_eta, rtol=1e-12, atol=1e-12 * np.abs(tau_eta).max())
        for name, before in (("alpha_hat", alpha), ("beta_hat", beta)):
            rate = (getattr(ctl.state, name) - before) / dt
            want = ode[x_layout.slice(name)][0]
            assert rate == pytest.approx(want, rel=1e-6, abs=1e-9 * (1 + abs(want))), name
            moved += want != 0
    assert moved >= 4                                   # the updates were on somewhere, not zero everywhere


def test_the_packages_allocation_is_the_simulated_loops(tmp_path, cache_dir):
    scenario = load_scenario("bluerov2-saturated")
    assert main(["export", "bluerov2-heavy", "--law", scenario.controller.law, "--scenario", str(scenario.path),
                 "--out", str(tmp_path / "pkg"), "--cache", str(cache_dir)]) == 0
    ctl = Controller(tmp_path / "pkg")
    vehicle = load_vehicle("bluerov2-heavy")
    B, fwd, rev = vehicle.thrusters.allocation(), vehicle.actuators.forward, vehicle.actuators.reverse
    loop = build_closed_loop(scenario, cache_dir)
    x_layout = loop.bundle.layout("x")
    outputs = loop.bundle.function("outputs")
    rng = np.random.default_rng(9)
    for _ in range(8):
        x = loop.x0.copy()
        x[x_layout.slice("eta")] = rng.uniform(-1, 1, 6) * [0.05, 0.05, 0.05, 0.01, 0.01, 0.05]
        x[x_layout.slice("nu")] = rng.uniform(-1, 1, 6) * 0.01
        s = loop.segment_vector(0.0, 0.0, 0.0, np.zeros(6))
        u = np.zeros(loop.bundle.layout("u").size)
        out = outputs.call({"t": 0.0, "x": x, "p": loop.p, "s": s, "u": u, "p_true": loop.p_true})
        ctl.set_state(0.0, x[x_layout.slice("theta_hat")], float(x[x_layout.slice("alpha_hat")][0]),
                      float(x[x_layout.slice("beta_hat")][0]))
        res = ctl.step(x[x_layout.slice("eta")], x[x_layout.slice("nu")], *(np.array(out[k]).ravel() for k in
                       ("eta_des", "eta_des_dot", "eta_des_ddot")), 1e-3)
        command = np.array(out["command"]).ravel()
        assert not res["saturated"] and not np.array(out["saturated"]).any()
        # the package: the weighted pseudo-inverse P = W B^T (B W B^T)^-1, W = diag(fmax^2), exactly
        W = np.diag(np.maximum(fwd, rev) ** 2)
        tau = res["tau"]
        np.testing.assert_allclose(res["thrust"], W @ B.T @ np.linalg.solve(B @ W @ B.T, tau), rtol=1e-10,
                                   atol=1e-10 * np.abs(res["thrust"]).max())
        # the simulated loop: the same least-effort force, regularised by EPS = 1e-6 (docs/actuators.md)
        np.testing.assert_allclose(res["thrust"], command, rtol=1e-4, atol=1e-4 * np.abs(command).max())
