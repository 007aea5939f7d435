"""Software in the loop: the exported C law, sampled, in the deployed loop, against the continuous closed loop.

Convergence (no noise, no delay, the same actuators in both loops): the hold
delays the force by dt/2 on average, and the closed loop turns a delay into a
lag of the trajectory; we allow the trajectory to trail the continuous one by
at most TRAIL sampling periods of its fastest motion, max |eta_sil - eta| <=
TRAIL dt max |eta_dot| (over the axes, in SI), and the difference must shrink
with dt (first order: to 3/4 at least for twice the rate).

The deployed loop (sensors on): the laws with a floor on c(t), Theorem 2 and
Remark 5 on both vehicles, at 50 and 200 Hz, never diverge and track within
twice the continuous run's largest error after settling. Measured (seconds of
integration aside): ratios 0.65-1.50.
"""

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from auvrac.app.cli import main
from auvrac.app.pipeline import ensure_for
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.controller import Controller
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.sensors import NO_SENSORS
from auvrac.runtime.sil import simulate_sil
from auvrac.runtime.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]
TRAIL = 10.0


def _difference(ref, sil, rate) -> np.ndarray:
    """max over the run of |eta_sil - eta|, per axis, at the common times (every 0.1 s)."""
    common = np.arange(0, min(ref.t[-1], sil.t[-1]) + 1e-9, 0.1)
    a = np.round(common / (ref.t[1] - ref.t[0])).astype(int)
    b = np.round(common * rate).astype(int)
    return np.abs(ref["eta"][:, a] - sil["eta"][:, b]).max(axis=1)


def _export(sc, law, out, cache_dir, rate):
    """The scenario under ``law``, written next to the package, and the package exported from it."""
    doc = dict(sc.document)
    doc["controller"] = {**doc["controller"], "law": law}
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{sc.name}.toml"
    path.write_text(tomli_w.dumps(doc))
    vehicle = load_vehicle(sc.vehicle)
    ensure_for(vehicle, law, cache=cache_dir, actuated=True)
    ensure_for(vehicle, law, cache=cache_dir)
    assert main(["export", str(vehicle.path), "--law", law, "--out", str(out / "pkg"), "--cache", str(cache_dir),
                 "--scenario", str(path), "--rate", str(rate)]) == 0
    return load_scenario(path), Controller(out / "pkg")


@pytest.mark.parametrize("scenario_name, law, rates", [
    ("case2-sampled", "remark5-floor", (50.0, 100.0)),
    ("bluerov2-sampled", "theorem2-floor", (100.0, 200.0)),
])
def test_sil_converges_to_the_continuous_loop(scenario_name, law, rates, tmp_path, cache_dir):
    sc, ctl = _export(load_scenario(scenario_name), law, tmp_path, cache_dir, rates[0])
    sc = dataclasses.replace(sc, sensors=NO_SENSORS)
    ref = simulate(dataclasses.replace(sc, actuated=True), cache=cache_dir)   # the same actuators, continuous
    speed = np.abs(np.gradient(ref["eta"], ref.t, axis=1)).max()
    diffs = []
    for rate in rates:
        r = simulate_sil(sc, ctl, rate, cache=cache_dir)
        assert r.success, f"{rate} Hz: {r.message}"
        # the plant gets the actuators' force B f, f the lagged response to the package's held thrust
        through = np.einsum("kij,jk->ik", r["B"], r["thrust"])
        np.testing.assert_allclose(r["tau"], through, atol=1e-9 * np.abs(r["tau"]).max())
        # ... and that thrust is the package's own allocation of the tau it commanded at the sample
        m = len(ctl.actuator_names)
        P = np.array(ctl.params.allocation[:]).reshape(m, 6)
        lo, hi = -np.array(ctl.params.reverse[:]), np.array(ctl.params.forward[:])
        expected = np.clip(P @ r["tau_exported"], lo[:, None], hi[:, None])
        # (the last column is the record of one more step, at the end time)
        np.testing.assert_allclose(r["command"][:, :-1], expected[:, :-1], atol=1e-9 * np.abs(expected).max())
        diffs.append(_difference(ref, r, rate))
        bound = TRAIL / rate * speed
        assert np.max(diffs[-1]) <= bound, (rate, diffs[-1], bound)
    assert np.max(diffs[1]) <= 0.75 * np.max(diffs[0]), diffs


@pytest.mark.parametrize("scenario_name", ["case2-sampled", "bluerov2-sampled"])
@pytest.mark.parametrize("law", ["theorem2-floor", "remark5-floor"])
def test_sampled_laws_track_within_twice_the_continuous_error(scenario_name, law, tmp_path, cache_dir):
    sc, ctl = _export(load_scenario(scenario_name), law, tmp_path, cache_dir, 50.0)
    after = lambda r: np.abs(r["e"][:, r.t >= 20.0]).max(axis=1)  # noqa: E731
    continuous = after(simulate(sc, cache=cache_dir)).max()
    for rate in (50.0, 200.0):
        r = simulate_sil(sc, ctl, rate, cache=cache_dir)
        assert r.success, f"{law} on {scenario_name} at {rate} Hz: {r.message}"
        assert after(r).max() <= 2 * continuous, (rate, after(r), continuous)
        assert r.metadata["sil"]["sensors"]["delay_s"] == pytest.approx(0.02, abs=0.5 / rate)


def test_cli_software_in_the_loop(tmp_path, cache_dir, capsys):
    out = tmp_path / "res"
    scenario = tmp_path / "short.toml"
    scenario.write_text(Path(load_scenario("case2").path).read_text().replace("duration = 100.0", "duration = 5.0"))
    assert main(["simulate", "--no-figures", str(scenario), "--controller-rate", "100", "--out", str(out),
                 "--cache", str(cache_dir)]) == 0
    assert "software in the loop" in capsys.readouterr().err
    assert (out / "case2.npz").is_file()


def test_simulate_exported_refuses_stale_foreign_and_rateless_packages(tmp_path, cache_dir, capsys):
    pkg = tmp_path / "pkg"
    assert main(["export", "bluerov2-heavy", "--law", "theorem2", "--out", str(pkg), "--cache", str(cache_dir)]) == 0
    out = ["--out", str(tmp_path / "res"), "--cache", str(cache_dir)]
    capsys.readouterr()
    # a BlueROV2 package against nps-auv2
    assert main(["simulate", "--no-figures", "case2", "--controller-rate", "100", "--exported", str(pkg), *out]) == 2
    assert "is theorem2 for bluerov2-heavy" in capsys.readouterr().err
    # --exported without a rate is an error, not silently ignored
    assert main(["simulate", "--no-figures", "bluerov2-theorem2", "--exported", str(pkg), *out]) == 2
    assert "--exported needs --controller-rate" in capsys.readouterr().err
    # an edited source: refused with the command that refreshes it
    shutil.copytree(pkg, tmp_path / "edited")
    (tmp_path / "edited" / "bluerov2_heavy_theorem2.c").write_text("/* edited */\n")
    assert main(["simulate", "--no-figures", "bluerov2-theorem2", "--controller-rate", "100",
                 "--exported", str(tmp_path / "edited"),
                 *out]) == 2
    err = capsys.readouterr().err
    assert "differs from what was exported" in err and "--overwrite" in err


def test_export_check_sampled_reports_the_deployed_loop(tmp_path, cache_dir, capsys):
    scenario = tmp_path / "bluerov2-sampled.toml"
    scenario.write_text(Path(load_scenario("bluerov2-sampled").path).read_text().replace("duration = 30.0",
                                                                                         "duration = 10.0"))
    assert main(["export", "bluerov2-heavy", "--law", "theorem2-floor", "--scenario", str(scenario), "--rate", "50",
                 "--out", str(tmp_path / "pkg"), "--cache", str(cache_dir), "--check-sampled"]) == 0
    out = capsys.readouterr().out
    assert "sampled check at 50 Hz" in out and "largest |eta_sampled - eta_continuous|" in out


def test_held_intervals_are_integrated_to_the_tolerance_asked(tmp_path, cache_dir):
    # Each sampling interval by Dormand-Prince, its step carried over (runtime/held_steps.py): against a run
    # at rtol = atol = 1e-10, within one local tolerance (rtol max|x| + atol) per state. Measured: 0.03 at
    # 200 Hz, where BDF restarted at every sample errs up to 112 local tolerances.
    sc, ctl = _export(load_scenario("case2-sampled"), "remark5-floor", tmp_path, cache_dir, 100.0)
    sc = dataclasses.replace(sc, sensors=NO_SENSORS).replace_run(duration=10.0)
    run = simulate_sil(sc, ctl, 100.0, cache=cache_dir)
    assert [c["method"] for c in run.metadata["integrator"]["choices"]] == ["dopri"]
    tight = simulate_sil(sc.replace_run(method="bdf", rtol=1e-10, atol=1e-10), ctl, 100.0, cache=cache_dir)
    local = sc.simulation.rtol * np.abs(tight.y).max(axis=1) + sc.simulation.atol
    assert (np.abs(run.y - tight.y).max(axis=1) <= local).all()
