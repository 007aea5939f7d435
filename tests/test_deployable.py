"""A law a vehicle can run: the heading wrap, the floor on c(t), the package's types, limits, float and update.

Each test checks a number against one computed another way: the wrapped
heading's command against the same error away from +-180 deg (runtime and
exported C); the estimates the package integrates from a continuous run's
samples against that run's own (Euler first order, Adams-Bashforth 2 second
order); the float build against the double one on the same inputs; the named
gains and the limits against their definitions.
"""

import dataclasses
import shutil
import subprocess

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.controller import Controller
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]
STRICT = "-O2 -std=c99 -Wall -Wextra -Werror -pedantic"
DEG = np.pi / 180


@pytest.fixture(scope="module")
def bluerov2_package(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("export") / "bluerov2"
    assert main(["export", "bluerov2-heavy", "--law", "theorem2", "--out", str(out), "--cache", str(cache_dir),
                 "--scenario", "bluerov2-heading-wrap"]) == 0
    return out


def _outputs(loop, psi, psi_des):
    """The closed loop's outputs at rest, at heading psi, with the reference filter at psi_des (rad)."""
    x = loop.x0.copy()
    xl = loop.bundle.layout("x")
    eta = np.array([0, 0, 1.0, 0, 0, psi])
    ref = np.array([0, 0, 1.0, 0, 0, psi_des])
    x[xl.slice("eta")], x[xl.slice("filter")], x[xl.slice("filter_dot")] = eta, ref, 0.0
    x[xl.slice("nu")] = 0.0
    s = loop.segment_vector(0.0, 0.0, 0.0, ref)
    u = np.zeros(loop.bundle.layout("u").size)
    out = loop.bundle.function("outputs").call({"t": 1.0, "x": x, "p": loop.p, "s": s, "u": u, "p_true": loop.p_true})
    return {k: np.array(v).ravel() for k, v in out.items()}


def test_the_runtime_wraps_the_heading_error(cache_dir):
    # psi = -179.4 deg, psi_des = 179.4 deg: the reference is 1.2 deg clockwise of the heading (e_psi =
    # -1.2 deg). The law must command what it commands for the same 1.2 deg at 0 deg (N within 2x: equal
    # here, since nothing else differs but the wrap), not for +358.8 deg.
    loop = build_closed_loop(load_scenario("bluerov2-heading-wrap"), cache_dir)
    across = _outputs(loop, -179.4 * DEG, 179.4 * DEG)
    away = _outputs(loop, 0.6 * DEG, -0.6 * DEG)
    assert abs(across["e"][5] + 1.2 * DEG) < 1e-9 and abs(away["e"][5] + 1.2 * DEG) < 1e-9
    N_across, N_away = across["tau"][5], away["tau"][5]
    assert 0.5 <= N_across / N_away <= 2.0, (N_across, N_away)
    np.testing.assert_allclose(N_across, N_away, rtol=1e-9)


def test_the_exported_law_wraps_the_heading_error(bluerov2_package):
    ctl = Controller(bluerov2_package)
    zero = np.zeros(6)

    def N(psi, psi_des):
        ctl.reset()
        out = ctl.step([0, 0, 1.0, 0, 0, psi], zero, [0, 0, 1.0, 0, 0, psi_des], zero, zero, 0.01)
        assert out["status"] == 0
        return out["tau"][5]

    across, away = N(-179.4 * DEG, 179.4 * DEG), N(0.6 * DEG, -0.6 * DEG)
    assert 0.5 <= across / away <= 2.0, (across, away)
    np.testing.assert_allclose(across, away, rtol=1e-9)
    # 358.8 deg the other way would be a moment of the opposite sign and 300 times the size
    assert abs(across) < 10 * abs(N(0.0, -1.2 * DEG))


def test_the_heading_wrap_scenario_turns_the_short_way(cache_dir):
    r = simulate(load_scenario("bluerov2-heading-wrap"), cache=cache_dir)
    assert r.success, r.message
    psi, rate, e = r["eta"][5] / DEG, r["nu"][5], r["e"][5] / DEG
    # set-point times and the heading the filter heads for, the short way: +20, -20, then +90 four times
    steps = [(5, 20, 190.0, 1), (20, 35, 170.0, -1), (35, 50, 260.0, 1), (50, 65, 350.0, 1), (65, 80, 440.0, 1),
             (80, 95, 530.0, 1)]
    for t0, t1, end, sign in steps:
        k = (r.t > t0 + 0.5) & (r.t < t1 - 5)
        moving = np.abs(rate[k]) > 1e-3
        assert moving.any() and np.all(np.sign(rate[k][moving]) == sign), (t0, rate[k].min(), rate[k].max())
        assert abs(psi[(r.t >= t1 - 0.05) & (r.t < t1)][0] - end) < 0.5, (t0, psi[r.t < t1][-1], end)
    assert np.abs(e).max() < 5.0            # the filter is tracked within degrees, never 340 away


def test_sampled_floor_law_at_too_slow_a_rate_is_refused(tmp_path, cache_dir, capsys):
    # bluerov2-sampled: the gain on S reaches 19.3 at c_min = 25 W; at 10 Hz the hold allows 6.55.
    assert main(["export", "bluerov2-heavy", "--law", "theorem2-floor", "--scenario", "bluerov2-sampled",
                 "--rate", "10", "--out", str(tmp_path / "o"), "--cache", str(cache_dir)]) == 2
    err = capsys.readouterr().err
    assert "the hold allows a gain on S of at most" in err and "--rate 35 or faster" in err
    assert not (tmp_path / "o" / "manifest.json").exists()


def test_a_law_without_floor_is_flagged_before_any_run(tmp_path, cache_dir, capsys):
    assert main(["export", "nps-auv2", "--law", "remark5", "--out", str(tmp_path / "o"), "--cache",
                 str(cache_dir)]) == 0
    captured = capsys.readouterr()
    assert "decays to 0" in captured.err and "-floor" in captured.err


def test_named_gains_limits_and_slew(bluerov2_package):
    ctl = Controller(bluerov2_package)
    zero = np.zeros(6)
    args = ([0, 0, 0.8, 0, 0, 0.1], zero, [0, 0, 1.0, 0, 0, 0.3], zero, zero, 0.01)
    base = ctl.step(*args)["tau_eta"]
    # K on S: tau_eta_z gains K_zz S_z more when K[2][2] doubles (S_z = e_z here: nothing moves)
    K_zz = ctl.params.gains.K[2][2]
    ctl.params.gains.K[2][2] = 2 * K_zz
    ctl.reset()
    doubled = ctl.step(*args)["tau_eta"]
    np.testing.assert_allclose(doubled[2] - base[2], K_zz * 0.2, rtol=1e-9)
    ctl.params.gains.K[2][2] = K_zz
    # saturation per axis: |tau_i| <= tau_max[i], flagged
    ctl.params.limits.tau_max[2] = 1.0
    ctl.reset()
    out = ctl.step(*args)
    assert abs(out["tau"][2]) <= 1.0 + 1e-12 and out["saturated"]
    # slew: the second step's tau moves by at most tau_rate_max dt from the first's
    ctl.params.limits.tau_max[2] = np.inf
    ctl.params.limits.tau_rate_max[:] = [5.0] * 6
    ctl.reset()
    first = ctl.step([0, 0, 1.0, 0, 0, 0.3], zero, [0, 0, 1.0, 0, 0, 0.3], zero, zero, 0.01)["tau"]
    second = ctl.step(*args)
    assert np.all(np.abs(second["tau"] - first) <= 5.0 * 0.01 + 1e-12) and second["saturated"]


def _estimates_from_samples(package, scenario, rate, precision="double", update=1):
    """The package fed a continuous run's samples (no hold, no noise): its estimates and taus, and the run."""
    ref = simulate(dataclasses.replace(scenario, actuated=True).replace_run(output_step=1 / rate))
    ctl = Controller(package, precision=precision)
    ctl.params.update = update
    ctl.reset()
    th, tau = [], []
    for k in range(ref.t.size - 1):
        out = ctl.step(ref["eta"][:, k], ref["nu"][:, k], ref["eta_des"][:, k], ref["eta_des_dot"][:, k],
                       ref["eta_des_ddot"][:, k], 1 / rate)
        th.append(ctl.theta_hat)
        tau.append(out["tau"])
    return np.array(th).T, np.array(tau).T, ref


@pytest.fixture(scope="module")
def sampled_package(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("export") / "bluerov2_sampled"
    assert main(["export", "bluerov2-heavy", "--law", "theorem2-floor", "--scenario", "bluerov2-sampled",
                 "--rate", "50", "--out", str(out), "--cache", str(cache_dir)]) == 0
    return out


def test_adams_bashforth_integrates_the_estimates_to_second_order(sampled_package):
    # The estimates' rates integrated from samples of the continuous run, against the run's own estimates:
    # Euler's error is O(h), AB2's O(h^2). Measured (bluerov2-sampled): Euler 4.2e-4 and 1.0e-4 at 50 and
    # 200 Hz, AB2 2.4e-5 and 1.5e-6 (of each estimate's range).
    sc = load_scenario("bluerov2-sampled")
    err = {}
    for rate in (50.0, 200.0):
        for update in (0, 1):
            th, _, ref = _estimates_from_samples(sampled_package, sc, rate, update=update)
            scale = np.maximum(np.abs(ref["theta_hat"]).max(axis=1), 1e-12)
            err[rate, update] = (np.abs(th - ref["theta_hat"][:, 1:]).max(axis=1) / scale).max()
    assert err[50, 1] < err[50, 0] / 5 and err[200, 1] < err[200, 0] / 20
    assert 3 < err[50, 0] / err[200, 0] < 5.5                 # first order: 4x for 4x the rate
    assert err[50, 1] / err[200, 1] > 10                     # second order: 16x


def test_float_build_against_double_on_the_same_inputs(sampled_package):
    # Measured: tau within 6e-6 of each axis's peak, estimates within 1.1e-5 of their range, over 100 s.
    sc = load_scenario("bluerov2-sampled")
    th_d, tau_d, ref = _estimates_from_samples(sampled_package, sc, 50.0)
    th_f, tau_f, _ = _estimates_from_samples(sampled_package, sc, 50.0, precision="float")
    rel = np.abs(tau_f - tau_d).max(axis=1) / np.abs(tau_d).max(axis=1)
    assert rel.max() < 5e-5, rel
    scale = np.maximum(np.abs(ref["theta_hat"]).max(axis=1), 1e-12)
    assert (np.abs(th_f - th_d).max(axis=1) / scale).max() < 1e-4


@pytest.mark.parametrize("flags", [STRICT, "-O1 -g -std=c99 -fsanitize=address,undefined -fno-sanitize-recover=all"])
def test_float_package_builds_strict_and_runs_clean_under_sanitizers(sampled_package, tmp_path, flags):
    if shutil.which("make") is None:
        pytest.fail("make is needed to build the exported package's Makefile")
    work = tmp_path / "pkg"
    shutil.copytree(sampled_package, work)
    for precision in (["FLOAT=1"], []):
        subprocess.run(["make", "clean"], cwd=work, capture_output=True)
        proc = subprocess.run(["make", *precision, f"CFLAGS={flags}"], cwd=work, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "warning" not in proc.stderr
        run = subprocess.run(["./bluerov2_heavy_theorem2_floor_example"], cwd=work, capture_output=True, text=True)
        assert run.returncode == 0 and "runtime error" not in run.stderr, run.stderr
        assert run.stdout.startswith("t =  0.00 s")
