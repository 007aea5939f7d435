"""Actuators in the loop: the allocation against a QP solver, limits in closed loop, windup, bad input.

The allocation (runtime/allocation.py) is checked against an independent
two-stage constrained least-squares solved by OSQP through qpsolvers: first the
closest attainable force in the scaled norm, then the least-effort forces that
produce it. Where the command is attainable both must give it exactly.
"""

import dataclasses
import re
import textwrap

import casadi as ca
import numpy as np
import pytest
import qpsolvers  # in the test extras: the independent reference for the allocation

from auvrac.core.errors import VehicleFileError
from auvrac.core.vehicle import load_vehicle, parse_vehicle, vehicle_path
from auvrac.derive.actuators import allocation_matrix
from auvrac.runtime.allocation import Allocator
from auvrac.runtime.closed_loop import allocator_for, build_closed_loop
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate


def _qp_allocation(al: Allocator, tau: np.ndarray) -> np.ndarray:
    """Two-stage QP: min ||C^-1 (B f - tau)||^2 on the box, then min ||F^-1 f||^2 with B f fixed."""
    B, m = al.B, al.B.shape[1]
    Bs = B / al.capacity[:, None]
    opts = {"solver": "osqp", "eps_abs": 1e-11, "eps_rel": 1e-11, "max_iter": 400000, "polish": True,
            "verbose": False}
    f1 = qpsolvers.solve_qp(Bs.T @ Bs + 1e-12 * np.eye(m), -Bs.T @ (tau / al.capacity), lb=al.lo, ub=al.hi,
                            **opts)
    target = B @ f1
    f2 = qpsolvers.solve_qp(np.diag(1 / al.scale**2), np.zeros(m), A=B, b=target, lb=al.lo, ub=al.hi, **opts)
    return f1 if f2 is None else f2


@pytest.mark.filterwarnings("ignore::Warning")
@pytest.mark.parametrize("size", [0.2, 0.6, 1.5, 3.0])
def test_allocation_agrees_with_a_qp_solver(size):
    al = allocator_for(load_vehicle("bluerov2-heavy"))
    rng = np.random.default_rng(int(size * 10))
    cap = np.abs(al.B).max()
    for _ in range(15):
        tau = rng.standard_normal(6) * al.capacity * size / 2
        a = al(tau)
        f = _qp_allocation(al, tau)
        assert np.all(a.force <= al.hi + 1e-9) and np.all(a.force >= al.lo - 1e-9)
        # closest: the achieved forces agree (unique); least effort: the forces agree too
        np.testing.assert_allclose(a.achieved, al.B @ f, atol=1e-5 * cap * al.scale.max())
        np.testing.assert_allclose(a.force, f, atol=1e-4 * al.scale.max())
        if a.attainable:
            np.testing.assert_allclose(a.achieved, tau, rtol=0, atol=1e-9 * np.abs(tau).max())
        else:
            assert np.any(a.saturated)


def test_small_commands_are_attainable_and_exact():
    al = allocator_for(load_vehicle("bluerov2-heavy"))
    for tau in np.eye(6):                       # 1 N or 1 N m along each axis
        a = al(tau)
        assert a.attainable and not a.saturated.any()
        np.testing.assert_allclose(a.achieved, tau, atol=1e-12)


def test_per_axis_allocation_is_the_clip():
    al = allocator_for(load_vehicle("nps-auv2"))
    limits = load_vehicle("nps-auv2").actuators.forward
    tau = np.array([1e4, -100.0, -2e4, 10.0, 500.0, -9e3])
    a = al(tau)
    np.testing.assert_allclose(a.force, np.clip(tau, -limits, limits), atol=1e-9 * limits.max())
    assert list(a.saturated) == [True, False, True, False, False, True]
    assert not a.attainable


def test_forward_and_reverse_limits_bound_their_own_directions():
    # An independent box, not the allocator's own lo/hi: forward 10 N, reverse 4 N.
    al = Allocator(np.eye(6), np.full(6, 10.0), np.full(6, 4.0))
    tau = np.array([8.0, -3.0, 0.0, 9.9, -3.9, 1.0])       # inside: attainable, exact
    a = al(tau)
    assert a.attainable and not a.saturated.any()
    np.testing.assert_allclose(a.force, tau, atol=1e-9)
    a = al(np.array([12.0, -5.0, 0.0, 0.0, 0.0, 0.0]))     # each past its own limit
    np.testing.assert_allclose(a.force, [10.0, -4.0, 0.0, 0.0, 0.0, 0.0], atol=1e-9)
    assert list(a.saturated) == [True, True, False, False, False, False]
    # the shipped T200 figures: 45 N forward is within reach of one thruster, 45 N reverse is not
    v = load_vehicle("bluerov2-heavy")
    al = allocator_for(v)
    f = al(v.thrusters.allocation()[:, 0] * 45.0).force
    assert f.max() <= 51.5 + 1e-9 and f.min() >= -40.2 - 1e-9


def test_per_axis_limits_are_the_general_allocation_in_closed_form():
    # B diagonal up to a permutation (one actuator per axis, gains 2 and -0.5): the allocator's closed
    # form must equal its own general two stages (BVLS, dual Newton) on the same problem.
    perm = np.array([2, 0, 1, 5, 3, 4])
    B = np.zeros((6, 6))
    B[perm, np.arange(6)] = [2.0, -0.5, 1.0, 3.0, -1.0, 0.25]
    fast = Allocator(B, np.full(6, 10.0), np.full(6, 4.0))
    general = Allocator(B, np.full(6, 10.0), np.full(6, 4.0))
    general.axis_of = None                      # the general path, for comparison
    assert fast.axis_of is not None and np.array_equal(fast.axis_of, perm)
    rng = np.random.default_rng(3)
    for tau in rng.normal(0.0, 15.0, (200, 6)):
        a, g = fast(tau), general(tau)
        np.testing.assert_allclose(a.force, g.force, atol=1e-7)
        assert a.attainable == g.attainable and np.array_equal(a.saturated, g.saturated)
    assert Allocator(np.eye(6)[:, [0, 0, 1, 2, 3, 4]] + np.eye(6), np.ones(6), np.ones(6)).axis_of is None


def test_deadband_zeroes_small_commands():
    B = np.eye(6)
    al = Allocator(B, np.full(6, 10.0), np.full(6, 10.0), deadband=np.full(6, 0.5))
    a = al(np.array([0.3, -0.4, 2.0, 0.0, 0.6, -0.2]))
    np.testing.assert_allclose(a.force, [0.0, 0.0, 2.0, 0.0, 0.6, 0.0])


def test_symbolic_allocation_matrix_is_the_vehicles():
    import sympy as sp

    v = load_vehicle("bluerov2-heavy")
    B = allocation_matrix(sp.Matrix(v.thrusters.positions), sp.Matrix(v.thrusters.directions))
    np.testing.assert_allclose(np.array(B, dtype=float), v.thrusters.allocation(), atol=1e-15)
    # Fossen eq. 11.4 by hand for T1: e = (1/sqrt2, -1/sqrt2, 0) at r = (x1, y1, z1)
    r, e = v.thrusters.positions[0], v.thrusters.directions[0]
    np.testing.assert_allclose(v.thrusters.allocation()[3:, 0],
                               [r[1] * e[2] - r[2] * e[1], r[2] * e[0] - r[0] * e[2], r[0] * e[1] - r[1] * e[0]])


@pytest.fixture(scope="module")
def saturated_runs(ensured_module):
    runs = {}
    for name in ("case2-saturated", "case2-saturated-aw"):
        runs[name] = simulate(ensured_module(load_scenario(name)).replace_run(duration=40.0))
    return runs


pytestmark = pytest.mark.xdist_group("compiled-loops")


@pytest.mark.slow
def test_limits_hold_and_the_plant_gets_B_f(saturated_runs):
    limits = load_vehicle("nps-auv2").actuators.forward
    for name, r in saturated_runs.items():
        assert r.success, r.message
        thrust = r["thrust"]
        assert np.all(np.abs(thrust) <= limits[:, None] * (1 + 1e-12)), name
        assert np.all(np.abs(r["command"]) <= limits[:, None] * (1 + 1e-12)), name
        np.testing.assert_allclose(r["tau"], thrust, atol=1e-9)        # B = I for per-axis actuators
        # The lag: T f_dot = f_cmd - f, so the force trails its command; the dive saturates heave.
        assert np.abs(r["tau_cmd"][2]).max() > 2 * limits[2]
        assert r["saturated"][2].mean() > 0.05 and 0 < r["attainable"].mean() < 1


@pytest.mark.slow
def test_anti_windup_stops_beta_hat_winding_up(saturated_runs):
    plain, aw = saturated_runs["case2-saturated"], saturated_runs["case2-saturated-aw"]
    assert plain["beta_hat"].max() > 100 * aw["beta_hat"].max()
    # frozen while the command is unattainable: beta_hat does not move over those intervals
    frozen = aw["attainable"][:-1] == 0
    d_beta = np.diff(aw["beta_hat"])
    assert np.abs(d_beta[frozen]).max() <= 1e-9 * max(1.0, aw["beta_hat"].max())
    late = aw.t >= 35.0
    assert np.abs(aw["e"][2, late]).max() < 0.1 < np.abs(plain["e"][2, late]).max()


@pytest.fixture(scope="module")
def bluerov2_runs(ensured_module):
    return {name: simulate(ensured_module(load_scenario(name)))
            for name in ("bluerov2-saturated", "bluerov2-saturated-aw")}


def _estimate_rates(r) -> dict:
    """alpha_hat_dot and beta_hat_dot from the generated right-hand side at each output of run ``r``."""
    from auvrac.runtime.simulate import _segment_matrix  # the segment parameters of the outputs

    loop = build_closed_loop(load_scenario(r.metadata["scenario"]["name"]))
    dae, x_layout = loop.bundle.function("dae"), loop.bundle.layout("x")
    S = _segment_matrix(loop, r.t, r.t.size)                # for the run's own time (offset 0)
    u = np.zeros(loop.bundle.layout("u").size)
    ode = np.column_stack([np.array(dae(r.t[k], r.y[:, k], ca.DM(0, 1), np.r_[loop.p, S[:, k]], u)[0]).ravel()
                           for k in range(r.t.size)])
    return {key: x_layout.get(ode, key) for key in ("alpha_hat", "beta_hat")}


# Surge capacity of the four horizontal T200s along body x, by hand: two push forward (51.5 N) and two
# reverse (40.2 N), each at 45 deg: 2 cos45 (51.5 + 40.2) = 129.7 N. The plant's drag 211.5 u|u| + 13.7 u
# (X_u|u| scaled by 1.5) equals it at u = 0.75 m/s; the current reaches 1.0 m/s.
SURGE_CAPACITY = 2 * np.sqrt(0.5) * (51.5 + 40.2)


@pytest.mark.slow
def test_bluerov2_thrusters_stay_within_their_limits(bluerov2_runs):
    B = load_vehicle("bluerov2-heavy").thrusters.allocation()
    for name, r in bluerov2_runs.items():
        assert r.success, r.message
        for key in ("thrust", "command"):
            assert r[key].max() <= 51.5 * (1 + 1e-12) and r[key].min() >= -40.2 * (1 + 1e-12), (name, key)
        np.testing.assert_allclose(r["tau"], B @ r["thrust"], atol=1e-9)       # the plant gets B f
        assert np.abs(r["tau"][0]).max() <= SURGE_CAPACITY * (1 + 1e-9)
        assert 0.3 < 1 - r["attainable"].mean() < 1, name                       # saturated for a good part
        assert r["saturated"].any(axis=0).mean() > 0.3, name
    plain = bluerov2_runs["bluerov2-saturated"]
    # the allocation cannot meet the command: the achieved force misses it by tens of N (surge and
    # heave compete for the vertical and horizontal thrusters' room)
    assert np.abs(plain["tau_cmd"] - plain["tau"]).max() > 20.0


@pytest.mark.slow
def test_bluerov2_anti_windup_freezes_the_estimates_and_recovers(bluerov2_runs):
    plain, aw = bluerov2_runs["bluerov2-saturated"], bluerov2_runs["bluerov2-saturated-aw"]
    # The allocation is in the loop, so the indicator switches between output times: the freeze is
    # checked where it acts, on the right-hand side, at every output where the command is unattainable.
    rates = _estimate_rates(aw)
    frozen = aw["attainable"] == 0
    assert frozen.mean() > 0.3
    for key in ("alpha_hat", "beta_hat"):
        assert np.all(rates[key][frozen] == 0.0), key
        assert np.abs(rates[key][~frozen]).max() > 0, key
        assert plain[key].max() > 2 * aw[key].max(), key                   # measured 3.6x and 3.4x
    # after the current's peak (1.0 m/s at t = 7.9 s; 0.75 m/s again at 13.8 s) both laws bring the
    # vehicle back with the allocation in the loop (measured 0.17 m and 0.34 m from t = 25 s); the
    # plain law's wound-up estimates do not cost it the recovery here (README, "Actuators")
    late = aw.t >= 25.0
    assert np.abs(aw["e"][:3, late]).max() < 0.5 and np.abs(plain["e"][:3, late]).max() < 0.5
    # Honest about the bound: with the plant getting the achieved, not the commanded, force the
    # law's Lyapunov inequality fails along both runs
    assert plain["bound_left"].min() < 0 and aw["bound_left"].min() < 0


@pytest.mark.slow
def test_saturation_figure_shows_command_force_error_share_and_estimates(bluerov2_runs):
    from auvrac.runtime import plots

    fig = plots.fig_saturation({"plain": bluerov2_runs["bluerov2-saturated"]}, 0, "t")
    r = bluerov2_runs["bluerov2-saturated"]
    ax = fig.axes
    lines = {ln.get_label(): ln.get_ydata() for a in ax for ln in a.get_lines()}
    np.testing.assert_allclose(lines["plain: commanded"], r["tau_cmd"][0])       # N: the peak is below 1 kN
    np.testing.assert_allclose(lines["plain: achieved"], r["tau"][0])
    np.testing.assert_allclose(ax[1].get_lines()[0].get_ydata(), r["e"][0])      # m
    np.testing.assert_allclose(ax[2].get_lines()[0].get_ydata(), 100 * r["saturated"].mean(axis=0))
    np.testing.assert_allclose(lines["plain: beta_hat, N"], np.maximum(r["beta_hat"], 1e-3))
    assert ax[0].get_ylabel() == "tau X, N"
    plots.plt.close(fig)


@pytest.mark.slow
def test_lag_follows_the_first_order_law(ensured):
    sc = ensured(load_scenario("case2-saturated")).replace_run(duration=2.0)
    loop = build_closed_loop(sc)
    r = simulate(sc, closed_loop=loop)
    T = load_vehicle("nps-auv2").actuators.time_constant
    f, cmd, dt = r["thrust"], r["command"], sc.simulation.output_step
    # over (t_k, t_k+1] the command is constant: f_{k+1} = cmd_k + (f_k - cmd_k) exp(-dt/T)
    predicted = cmd[:, :-1] + (f[:, :-1] - cmd[:, :-1]) * np.exp(-dt / T)
    np.testing.assert_allclose(f[:, 1:], predicted, atol=1e-4 * np.abs(f).max())


def test_scenario_with_actuators_needs_them_in_the_vehicle(tmp_path):
    text = vehicle_path("remus100").read_text()
    assert "[actuators]" not in text
    scenario = dataclasses.replace(load_scenario("case2-saturated"), vehicle="remus100")
    with pytest.raises(VehicleFileError, match=r"\[actuators\].*(missing|no \[actuators\])"):
        build_closed_loop(scenario, cache=tmp_path)


def _with_actuators(block: str):
    import tomllib

    text = vehicle_path("bluerov2-heavy").read_text()
    text = re.sub(r"\n\[actuators\].*", "\n", text, flags=re.S) + textwrap.dedent(block)
    return parse_vehicle(tomllib.loads(text), "edited.toml")


@pytest.mark.parametrize("block, key, words", [
    ('[actuators]\nsource = "x"\nforward = -5.0\nreverse = 4.0\n', "forward", "must be > 0"),
    ('[actuators]\nsource = "x"\nforward = 5.0\nreverse = 40.0\n', "reverse", "reverse_above_forward"),
    ('[actuators]\nsource = "x"\nforward = [5.0, 5.0]\nreverse = 4.0\n', "forward", "8"),
    ('[actuators]\nsource = "x"\naxis_limits = [1, 1, 1, 1, 1, 1]\n', "axis_limits", "[thrusters]"),
    ('[actuators]\nsource = "x"\nforward = 5.0\nreverse = 4.0\ndeadband = 4.5\n', "deadband", "limit"),
    ('[actuators]\nsource = "x"\nforward = 5.0\nreverse = 4.0\ntime_constant = 0.0\n', "time_constant", ">"),
    ('[actuators]\nforward = 5.0\nreverse = 4.0\n', "source", "source"),
])
def test_bad_actuator_blocks_name_key_and_fix(block, key, words):
    with pytest.raises(VehicleFileError) as info:
        _with_actuators(block)
    assert info.value.key.endswith(key), info.value
    assert words in str(info.value)


def test_shipped_limits_are_the_cited_ones():
    act = load_vehicle("bluerov2-heavy").actuators
    assert act.kind == "thrusters" and act.count == 8
    np.testing.assert_array_equal(act.forward, 51.5)     # T200 at 16 V, 5.25 kgf
    np.testing.assert_array_equal(act.reverse, 40.2)     # 4.1 kgf
    assert "T200" in act.source
    nps = load_vehicle("nps-auv2").actuators
    assert nps.kind == "axes" and "assumption" in nps.source


@pytest.mark.slow
def test_projection_keeps_theta_hat_in_its_box(ensured):
    # Adaptation 100 times faster than case2's: the estimates wind far out of a box of +-35 % around
    # the nominal values without projection; with it (remark5-awp) they stay within the box plus its
    # boundary layer (5 % of each half-width), as the verified law promises for a diagonal Gamma.
    # The allocation in the loop (0.1 s a run; held at 20 Hz as case2-saturated ships, 2 s): both
    # laws are anti-windup laws, which do not chatter there (README, "Actuators").
    base = dataclasses.replace(load_scenario("case2-saturated"), allocation="in-loop")
    reach = {}
    for law in ("remark5-aw", "remark5-awp"):
        ctl = dataclasses.replace(base.controller, law=law, projection_radius=0.35, projection_width=0.05,
                                  Gamma_diag=(1e5,))
        sc = ensured(dataclasses.replace(base, controller=ctl).replace_run(duration=60.0))
        r = simulate(sc)
        assert r.success, r.message
        nominal = r["theta_nominal"][:, None]
        reach[law] = (np.abs(r["theta_hat"] - nominal) / (0.35 * np.abs(nominal))).max(axis=1)
    assert reach["remark5-aw"].max() > 5.0
    assert reach["remark5-awp"].max() <= 1.05 + 1e-6
    assert reach["remark5-awp"].max() > 1.0          # the projection acted


def test_plant_outside_the_projection_box_is_refused(ensured):
    from auvrac.core.errors import ScenarioError

    base = load_scenario("case2-saturated")
    ctl = dataclasses.replace(base.controller, law="remark5-awp", projection_radius=0.2, projection_width=0.05)
    sc = ensured(dataclasses.replace(base, controller=ctl))
    with pytest.raises(ScenarioError, match="outside the projection box"):
        build_closed_loop(sc)


def test_the_allocation_dual_is_the_function_whose_gradient_newton_follows():
    # g(lambda) = min over the box of 1/2 ||f||^2 + lambda^T (tau - B_s f) (scaled units); its gradient
    # is tau - B_s clip(B_s^T lambda), the residual the Newton steps drive to zero. Checked by central
    # differences of g, and g against the minimum over f sampled densely inside the box.
    al = allocator_for(load_vehicle("bluerov2-heavy"))
    rng = np.random.default_rng(7)
    for _ in range(5):
        lam, tau = rng.normal(size=6) * 0.7, rng.normal(size=6) * 0.3
        h = 1e-6
        grad = np.array([(al._dual(lam + h * d, tau) - al._dual(lam - h * d, tau)) / (2 * h) for d in np.eye(6)])
        f, _ = al._f(lam)
        np.testing.assert_allclose(grad, tau - al.Bs @ f, atol=1e-7)
        samples = rng.uniform(al.lo_s, al.hi_s, size=(20000, al.Bs.shape[1]))
        values = 0.5 * (samples**2).sum(axis=1) + (tau - samples @ al.Bs.T) @ lam
        assert al._dual(lam, tau) <= values.min() + 1e-12      # the minimum, not above any sample
        assert al._dual(lam, tau) == pytest.approx(0.5 * f @ f + lam @ (tau - al.Bs @ f), abs=1e-12)
