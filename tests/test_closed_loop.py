"""The compiled closed loop: an analytic case, convergence on nps-auv2, guards, files."""

import dataclasses
import json

import casadi as ca
import numpy as np
import pytest

from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.result import NPZ_ARRAYS
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate

from conftest import DATA

pytestmark = pytest.mark.slow


def analytic_error(t, e0, a):
    # m S_dot = -(k + 1/(2 rho)) S, e_dot = -e + S, S(0) = e0, e_dot(0) = 0.
    a, e0 = a[:, None], e0[:, None]
    return e0 * (a * np.exp(-t)[None, :] - np.exp(-a * t[None, :])) / (a - 1)


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_analytic_case_error_scales_with_tolerance(rtol, ensured):
    scenario = ensured(load_scenario(DATA / "pointmass-theorem1.toml"))
    scenario = scenario.replace_run(rtol=rtol, atol=rtol * 1e-3)
    loop = build_closed_loop(scenario)
    setpoint = scenario.reference.setpoints[0]
    x = loop.bundle.layout("x")
    loop.x0[x.slice("filter")] = setpoint      # reference filter at rest on the set-point
    loop.x0[x.slice("theta_hat")] = loop.theta_true   # exact model
    result = simulate(scenario, closed_loop=loop)
    assert result.success
    m = 110.0
    a = (np.diag(scenario.controller.K)[:3] + 1 / (2 * scenario.controller.rho)) / m
    expected = analytic_error(result.t, setpoint[:3], a)
    err = np.abs(result["e"][:3] - expected).max() / np.abs(setpoint).max()
    assert err <= 100 * rtol, err
    assert np.abs(result["e"][3:]).max() < 1e-12  # no rotation is excited


def test_norms_at_zero_give_finite_rhs_and_jacobian(ensured):
    # A regulation run starts with S = S_r = 0: norm_2's derivative there is 0/0.
    for name in ("case2", "case1-rho1"):
        scenario = ensured(load_scenario(name))
        loop = build_closed_loop(scenario)
        dae = loop.bundle.function("dae")
        s = loop.segment_vector(0.0, 0.0, 0.0, loop.x0[:6])  # set-point at the current position: e = 0
        args = [0.0, loop.x0, ca.DM(0, 1), np.r_[loop.p, s], np.zeros(6)]
        out = dae(*args)
        jac = ca.external("jacF", str(loop.bundle.library))(*args)
        for value in (*out, *jac):
            assert np.all(np.isfinite(np.array(value))), name


def test_theorem2_remark5_converges_and_dead_zone_stops_beta(ensured):
    scenario = ensured(load_scenario("case2")).replace_run(duration=60.0)
    result = simulate(scenario)
    assert result.success, result.message
    e = result["e"]
    # Bounds: the dead zone radius epsilon = 0.02 (m and rad together) after settling,
    # plus the boundary layer of the robust term; generous factor 3.
    after = result.t > 30
    assert np.linalg.norm(e[:, after], axis=0).max() < 3 * scenario.controller.epsilon
    theta = result["theta_hat"]
    assert np.all(np.isfinite(theta)) and np.abs(theta).max() < 10 * np.abs(result["theta_true"]).max()
    beta = result["beta_hat"]
    inside = np.linalg.norm(e, axis=0) <= scenario.controller.epsilon
    assert inside.sum() > 100
    # The law: beta_hat_dot = gamma_b w(||e||) ||S|| is exactly 0 wherever ||e|| <= epsilon.
    loop = build_closed_loop(scenario)
    dae = loop.bundle.function("dae")
    k = np.flatnonzero(inside)
    gate = (result.t[k] >= scenario.disturbance.onset).astype(float)
    s = np.column_stack([loop.segment_vector(0.0, g, 0.0, scenario.reference.setpoints[0]) for g in gate])
    ps = np.vstack([np.tile(loop.p[:, None], (1, k.size)), s])
    rates = np.array(dae.map(k.size)(result.t[k][None, :], result.y[:, k], ca.DM(0, k.size), ps,
                                     np.zeros((6, k.size)))[0])[loop.bundle.layout("x").slice("beta_hat")]
    assert np.all(rates == 0.0)
    # Sampled: between two samples well inside, beta_hat stays put (the error may still leave
    # the zone between samples, so allow 1 % of the intervals).
    deep = np.linalg.norm(e, axis=0) <= 0.8 * scenario.controller.epsilon
    both = deep[:-1] & deep[1:]
    # Frozen up to the integration error allowed by rtol (beta_hat ~ 1e3).
    frozen = np.abs(np.diff(beta)[both]) <= 10 * scenario.simulation.rtol * beta.max()
    assert frozen.mean() >= 0.99
    assert np.diff(beta)[~both].max() > 0  # it does grow outside


def test_theorem1_converges_with_mismatched_parameters(ensured):
    scenario = ensured(load_scenario("case1-rho1")).replace_run(duration=30.0)
    scenario = dataclasses.replace(scenario, disturbance=dataclasses.replace(
        scenario.disturbance, noise_intensity=np.zeros(6)))
    result = simulate(scenario)
    assert result.success
    # No disturbance: the error goes to zero (Barbalat), here below 1 mm / 0.01 deg by 30 s.
    assert np.abs(result["e"][:3, -1]).max() < 1e-3
    assert np.rad2deg(np.abs(result["e"][3:, -1])).max() < 1e-2
    alpha = result["alpha_hat"]
    assert np.all(np.diff(alpha) >= -10 * scenario.simulation.rtol * alpha.max())  # monotone up to rtol
    assert np.all(np.isfinite(result["theta_hat"]))


def test_pitch_limit_ends_the_run_and_keeps_the_data(ensured, tmp_path):
    text = (load_scenario("case2").path and open(load_scenario("case2").path).read())
    text = text.replace("attitude_deg = [0.0, 0.0, 20.0]", "attitude_deg = [0.0, 88.0, 0.0]")
    path = tmp_path / "steep.toml"
    path.write_text(text)
    scenario = ensured(load_scenario(path)).replace_run(duration=40.0)
    result = simulate(scenario)
    assert result.status == 1 and not result.success
    assert "pitch" in result.message and "85.0 deg" in result.message
    assert np.rad2deg(abs(result["eta"][4, -1])) > 85 and np.rad2deg(abs(result["eta"][4, -2])) <= 85
    assert result.failure["t"] == pytest.approx(result.t[-1])
    assert result.t.size > 10


def test_integrator_failure_is_reported_with_time(ensured):
    scenario = ensured(load_scenario("case2")).replace_run(duration=20.0, max_num_steps=3)
    result = simulate(scenario)
    assert result.status == -1
    assert "CVODES failed after t =" in result.message
    assert result.failure is not None and result.t.size >= 1


def test_results_on_disk(ensured, tmp_path):
    scenario = ensured(load_scenario("case2")).replace_run(duration=5.0)
    result = simulate(scenario)
    paths = result.save(tmp_path)
    data = np.load(paths["npz"])
    assert set(NPZ_ARRAYS) <= set(data.files)
    assert data["eta"].shape == (6, result.t.size) and data["theta_true"].shape == (12,)
    meta = json.loads(paths["json"].read_text())
    assert meta["scenario"]["name"] == "case2" and meta["success"]
    assert "nps_auv2_remark5" in meta["code"] and meta["versions"]["casadi"] == ca.__version__
    header = paths["csv"].read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "eta.theta_deg" in header and "tau.Z" in header
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_same_result_twice_and_loop_reuse(ensured):
    scenario = ensured(load_scenario("case2")).replace_run(duration=5.0)
    loop = build_closed_loop(scenario)
    a = simulate(scenario, closed_loop=loop)
    b = simulate(scenario, closed_loop=loop)
    np.testing.assert_array_equal(a.y, b.y)


def test_cli_simulate_writes_results(ensured, tmp_path, capsys):
    from auvrac.app.cli import main

    text = open(load_scenario("case2").path).read().replace("duration = 100.0", "duration = 4.0")
    path = tmp_path / "short.toml"
    path.write_text(text)
    ensured(load_scenario(path))
    assert main(["simulate", "--no-figures", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr()
    assert "reached the end time" in out.out and "simulating case2" in out.err
    assert {p.suffix for p in (tmp_path / "out").iterdir()} == {".nc", ".npz", ".json", ".csv"}


def test_cli_simulate_bad_scenario_exits_2(tmp_path, capsys):
    from auvrac.app.cli import main

    assert main(["simulate", "--no-figures", "no-such-scenario"]) == 2
    assert "shipped scenario" in capsys.readouterr().err


@pytest.mark.parametrize("name, functions", [("case2", ("dae", "outputs", "diagnostics", "lyapunov")),
                                             ("case1-rho1", ("dae",))])
def test_compiled_closed_loop_equals_its_sympy_declaration(name, functions, ensured):
    from auvrac.derive.closed_loop import closed_loop_bundle

    scenario = ensured(load_scenario(name))
    loop = build_closed_loop(scenario)
    bundle = closed_loop_bundle(loop.vehicle, scenario.controller.law)
    bundle = dataclasses.replace(bundle, functions=tuple(f for f in bundle.functions
                                                         if f.name.rsplit("_", 1)[-1] in functions))
    layout = loop.bundle.layout("x")
    rng = np.random.default_rng(3)
    p_true = loop.with_p_true(1.3e4, 5e3)
    for spec in bundle.functions:
        reference = spec.lambdify()
        compiled = loop.bundle[spec.name]
        for _ in range(10):
            x = loop.x0.copy()
            x[:12] += np.r_[rng.normal(0, 1, 3), rng.uniform(-0.5, 0.5, 3), rng.normal(0, 0.5, 6)]
            for block in ("filter", "filter_dot", "filter_ddot"):
                x[layout.slice(block)] += rng.normal(0, 0.3, 6)
            x[layout.slice("theta_hat")] *= rng.uniform(0.5, 1.5, loop.theta_true.size)
            x[layout.slice("alpha_hat")] = rng.uniform(0, 100)
            x[layout.slice("beta_hat")] = rng.uniform(0, 100)
            s = loop.segment_vector(rng.uniform(0, 20), rng.uniform(0, 1), rng.uniform(0, 1),
                                    x[:6] + rng.normal(0, 0.5, 6))
            u = rng.normal(0, 1e3, 6)
            t = rng.uniform(0, 50)
            args = [np.array([t]), x, np.zeros(0), np.r_[loop.p, s], u] if spec.dae else \
                [np.array([t]), x, loop.p, s, u, p_true]
            expected = reference(*args)
            c_args = list(args)
            if spec.dae:
                c_args[2] = ca.DM(0, 1)
            got = compiled(*c_args)
            got = got if isinstance(got, tuple) else (got,)
            for want, have, port in zip(expected, got, spec.outputs, strict=True):
                if not port.shape[0]:
                    continue
                have = np.array(have).reshape(want.shape)
                err = np.abs(have - want).max() / (np.abs(want).max() + 1e-300)
                assert err <= 1e-9, f"{spec.name}.{port.name}: {err:.2e}"


def test_closed_loop_plant_is_the_model_plant(ensured):
    # Without current and inertia perturbation the closed loop's plant must be exactly the
    # vehicle model's forward dynamics (the same parameter vector, filled by name).
    scenario = ensured(load_scenario("case2"))
    scenario = dataclasses.replace(scenario, uncertainty=dataclasses.replace(scenario.uncertainty,
                                                                             inertia=0.0))
    loop = build_closed_loop(scenario)
    result = simulate(scenario.replace_run(duration=3.0), closed_loop=loop)
    fd, J = loop.model["nps_auv2_forward_dynamics"], loop.model["nps_auv2_J"]
    p_plant = loop.p[loop.bundle.layout("p").slice("plant")]
    for k in (5, 30, 59):
        eta, nu = result["eta"][:, k], result["nu"][:, k]
        force = result["tau"][:, k] + np.array(J(eta)).T @ result["d"][:, k]
        expected = np.array(fd(eta, nu, force, p_plant)[1]).ravel()
        np.testing.assert_allclose(result["nu_dot"][:, k], expected, rtol=1e-10, atol=1e-12)


def test_a_scale_factor_for_a_coefficient_the_plant_lacks_names_it(ensured):
    from auvrac.core.errors import ScenarioError

    scenario = ensured(load_scenario("case2"))
    bad = dataclasses.replace(scenario, uncertainty=dataclasses.replace(
        scenario.uncertainty, scale={**scenario.uncertainty.scale, "N_pdot": 1.1}))
    with pytest.raises(ScenarioError) as info:
        build_closed_loop(bad)
    assert info.value.key == "uncertainty.scale.N_pdot"
    assert "X_udot" in str(info.value)                       # the fix lists the plant's coefficients


def test_measured_alpha_is_the_largest_inertia_mismatch_and_rate(ensured):
    # alpha1 = max ||M_eta - M0||_2 and alpha2 = max ||M_eta_dot||_2 over the run (the constants the
    # proof's bounds need), recomputed here from the recorded M_eta: its rate by central differences
    # of the output (step 0.05 s, the motion's time scale ~ 2 s: a 1e-3 relative error).
    import time

    sc = ensured(load_scenario("case2")).replace_run(duration=20.0)
    started = time.perf_counter()
    r = simulate(sc)
    elapsed = time.perf_counter() - started
    assert 0 < r.stats["wall_time"] <= elapsed                # the run's own wall time, s
    assert "<function" not in repr(r)                         # the lazy groups stay out of its repr
    loop = build_closed_loop(sc)
    M = r["M_eta"]                                             # (k, 6, 6)
    alpha1 = max(np.linalg.norm(Mk - loop.M0, 2) for Mk in M)
    rate = np.gradient(M, r.t, axis=0)
    alpha2 = max(np.linalg.norm((Rk + Rk.T) / 2, 2) for Rk in rate[1:-1])
    measured = r.metadata["alpha_true"] if "alpha_true" in r.metadata else None
    if measured is None:
        r["V"]                                                 # measuring alpha fills the metadata
        measured = r.metadata["alpha_true"]
    assert measured["alpha1"] == pytest.approx(alpha1, rel=1e-9)
    assert measured["alpha2"] == pytest.approx(alpha2, rel=1e-2)
    assert measured["alpha2"] > 1.0 and measured["alpha"] == max(measured["alpha1"], measured["alpha2"])


def test_a_map_is_made_once_per_library_and_length():
    # runtime/evaluate.mapped: runs of one bundle and one length share the map of a function
    import casadi as ca

    from auvrac.runtime.evaluate import mapped

    x = ca.SX.sym("x")
    f = ca.Function("f", [x, ca.SX.sym("p")], [2 * x])
    a = mapped(f, 10, (False, True), "lib-a")
    assert mapped(f, 10, (False, True), "lib-a") is a
    assert mapped(f, 11, (False, True), "lib-a") is not a and mapped(f, 10, (False, True), "lib-b") is not a
    assert mapped(f, 10, (False, True)) is not mapped(f, 10, (False, True))     # no source: not kept
    np.testing.assert_allclose(np.array(a(np.arange(10.0)[None, :], 1.0)).ravel(), 2 * np.arange(10.0))
