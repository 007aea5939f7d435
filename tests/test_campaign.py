"""Campaigns: local pool and a real Dask cluster give identical rows; resume, failures, metrics, bad input."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.core.errors import ScenarioError
from auvrac.runtime.campaign import load_runs, run_campaign
from auvrac.runtime.campaign_file import apply_overrides, load_campaign, parse_campaign
from auvrac.runtime.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]

SMALL = """
name = "small"
description = "8 runs of Case II, for the tests"
base = "case2"
runs = 4
seed = 5

[[factors]]
key = "uncertainty.scale.Z_wdot"
design = "lhs"
low = 0.8
high = 1.2

[[factors]]
key = "disturbance.sinusoid.amplitude[2]"
design = "lhs"
low = 1500.0
high = 2500.0

[[factors]]
key = "controller.gamma_beta"
design = "list"
values = [1e3, 1e4]
"""

COMPARED = ("iae", "ise", "max_error_after_settling", "peak_force", "rms_moment", "theta_hat_final",
            "lyapunov_margin", "status")


@pytest.fixture(scope="module")
def small_file(tmp_path_factory, ensured_module):
    from auvrac.runtime.scenario import load_scenario

    ensured_module(load_scenario("case2"))
    path = tmp_path_factory.mktemp("campaign") / "small.toml"
    path.write_text(SMALL)
    return path


@pytest.fixture(scope="module")
def local_result(small_file, cache_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    return run_campaign(load_campaign(small_file), out, workers=2, cache=cache_dir), out


def test_design_and_local_pool(local_result):
    ds, out = local_result
    assert ds.sizes["run"] == 8 and (out / "small.nc").is_file() and len(list((out / "runs").glob("*.json"))) == 8
    assert set(np.unique(ds["factor_controller_gamma_beta"].values)) == {1e3, 1e4}
    z = ds["factor_uncertainty_scale_Z_wdot"].values
    assert z.min() >= 0.8 and z.max() <= 1.2 and np.unique(z).size == 4     # LHS: 4 draws, each grid value
    assert np.all(ds["status"].values == 0)


def test_metrics_match_a_hand_computation(local_result, small_file, cache_dir):
    ds, _ = local_result
    c = load_campaign(small_file)
    k = 5
    r = simulate(apply_overrides(c.base, c.overrides(k)), cache=cache_dir)
    e, t = r["e"], r.t
    iae = [sum((abs(e[i, j]) + abs(e[i, j + 1])) / 2 * (t[j + 1] - t[j]) for j in range(t.size - 1)) for i in range(6)]
    np.testing.assert_allclose(ds["iae"].values[k], iae, rtol=1e-9)
    late = t >= 20.0
    np.testing.assert_allclose(ds["max_error_after_settling"].values[k], np.abs(e[:, late]).max(axis=1), rtol=1e-9)
    peak = max(np.sqrt(r["tau"][0, j] ** 2 + r["tau"][1, j] ** 2 + r["tau"][2, j] ** 2) for j in range(t.size))
    np.testing.assert_allclose(ds["peak_force"].values[k], peak, rtol=1e-12)
    np.testing.assert_allclose(ds["theta_hat_final"].values[k], r["theta_hat"][:, -1], rtol=1e-9)
    # the run used the factor values: the plant's Z_wdot is scaled
    j = r.metadata["adapted"].index("Z_wdot")
    np.testing.assert_allclose(r["theta_true"][j] / r["theta_nominal"][j], c.overrides(k)["uncertainty.scale.Z_wdot"])


def _start(cmd, **kw):
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, **kw)


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def test_dask_cluster_from_the_command_line_gives_identical_rows(local_result, small_file, cache_dir, tmp_path):
    from distributed import Client

    dask = Path(sys.executable).parent / "dask"
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = _start([str(dask), "scheduler", "--port", "0", "--no-dashboard", "--scheduler-file",
                        str(scheduler_file)])
    worker = None
    try:
        for _ in range(300):
            if scheduler_file.exists() and scheduler_file.stat().st_size:
                break
            time.sleep(0.1)
        worker = _start([str(dask), "worker", "--scheduler-file", str(scheduler_file), "--nworkers", "2",
                         "--nthreads", "1", "--no-dashboard"])
        with Client(scheduler_file=str(scheduler_file), timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            ds = run_campaign(load_campaign(small_file), tmp_path / "dask", client=client, cache=cache_dir)
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                _stop(proc)
    local, _ = local_result
    for name in COMPARED:
        np.testing.assert_array_equal(ds[name].values, local[name].values, err_msg=name)


def test_resume_after_a_killed_campaign(small_file, cache_dir, tmp_path):
    out = tmp_path / "killed"
    env = {**os.environ, "AUVRAC_CACHE": str(cache_dir)}
    proc = subprocess.Popen([sys.executable, "-m", "auvrac", "campaign", str(small_file), "--out", str(out),
                             "--workers", "1"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    for _ in range(600):
        if len(list((out / "runs").glob("*.json"))) >= 2 or proc.poll() is not None:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert 0 < len(before) < 8, "the campaign should have been killed part-way"
    assert main(["campaign", str(small_file), "--out", str(out)]) == 2        # refuses without --resume
    assert main(["campaign", str(small_file), "--out", str(out), "--resume", "--cache", str(cache_dir)]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert len(after) == 8 and all(after[n] == m for n, m in before.items())   # done runs not redone
    assert (out / "small.nc").is_file()


def test_a_failing_run_is_a_row(small_file, cache_dir, tmp_path):
    text = SMALL.replace('name = "small"', 'name = "failing"') + """
[[factors]]
key = "simulation.max_num_steps"
design = "list"
values = [100000, 3]
"""
    path = tmp_path / "failing.toml"
    path.write_text(text)
    ds = run_campaign(load_campaign(path), tmp_path / "out", workers=2, cache=cache_dir, lyapunov=False)
    steps = ds["factor_simulation_max_num_steps"].values
    assert ds.sizes["run"] == 16
    assert np.all(ds["status"].values[steps == 3] != 0) and np.all(ds["status"].values[steps == 100000] == 0)
    assert all("CVODES" in m for m in ds["message"].values[steps == 3])
    assert len(load_runs(tmp_path / "out" / "runs")) == 16


@pytest.mark.parametrize("factor, words", [
    ('key = "controller.no_such_gain"\ndesign = "list"\nvalues = [1.0]', "not a known key"),
    ('key = "uncertainty.inertia"\ndesign = "uniform"\nlow = -0.5\nhigh = 0.5', "uncertainty.inertia"),
    ('key = "controller.rho"\ndesign = "list"\nvalues = []', "non-empty"),
    ('key = "controller.rho"\ndesign = "spiral"', "unknown design"),
    ('key = "vehicle.rigid_body.mass"\ndesign = "list"\nvalues = [-5.0]', "mass"),
])
def test_bad_campaigns_fail_before_any_run(factor, words):
    import tomllib

    doc = tomllib.loads(f'name = "bad"\ndescription = "x"\nbase = "case1-rho1"\n[[factors]]\n{factor}\n')
    with pytest.raises(ValueError) as info:
        parse_campaign(doc, "bad.toml")
    assert words in str(info.value)
    assert isinstance(info.value, ScenarioError) or "vehicle" in str(info.value).lower()


def test_unreachable_scheduler_is_bad_input(small_file, cache_dir, tmp_path, capsys):
    code = main(["campaign", str(small_file), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9",
                 "--connect-timeout", "1", "--cache", str(cache_dir)])
    assert code == 2 and "no Dask scheduler answered at tcp://127.0.0.1:9" in capsys.readouterr().err
    assert not (tmp_path / "o" / "runs").exists() or not list((tmp_path / "o" / "runs").iterdir())


def test_summary_table_and_figures(local_result, capsys):
    _, out = local_result
    assert main(["campaign", "--summary", str(out)]) == 0
    text = capsys.readouterr().out
    assert "8 runs" in text and "| peak force, kN |" in text
    assert (out / "figures" / "ecdf.png").stat().st_size > 10_000


@pytest.mark.parametrize("n, workers", [(0, 2), (1, 2), (7, 1), (60, 2), (200, 2), (201, 8)])
def test_guided_chunks_cover_every_run_once_and_end_in_single_runs(n, workers):
    from auvrac.runtime.campaign_pool import CHUNK, guided_chunks

    chunks = guided_chunks(list(range(n)), workers)
    assert [t for c in chunks for t in c] == list(range(n))            # each run once, in order
    assert all(1 <= len(c) <= CHUNK for c in chunks)
    assert [len(c) for c in chunks] == sorted((len(c) for c in chunks), reverse=True)
    if n >= 2 * workers:
        assert all(len(c) == 1 for c in chunks[-workers:])              # the tail: single runs


def test_a_vehicle_key_is_varied_through_a_written_vehicle_file(tmp_path):
    # Primed value in the file: the written copy carries the new primed number, and the scenario
    # runs that copy; without a workdir the value is validated and the shipped vehicle kept.
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.scenario import load_scenario

    base = load_scenario("case2")
    key = "vehicle.hydrodynamics.damping.X_u|u|"
    varied = apply_overrides(base, {key: -7.7e-3}, workdir=tmp_path)
    assert Path(varied.vehicle).parent == tmp_path
    shipped, written = load_vehicle(base.vehicle), load_vehicle(varied.vehicle)
    np.testing.assert_allclose(written.damping["X_u|u|"], 2 * shipped.damping["X_u|u|"], rtol=1e-12)
    kept = apply_overrides(base, {key: -7.7e-3})
    assert kept.vehicle == base.vehicle


def test_a_run_that_raises_is_a_row_with_its_message_and_time(cache_dir, ensured):
    # An override the plant rejects only when its loop is built (a scale factor for a coefficient
    # nps-auv2 lacks): the worker returns an ERROR row, never the exception.
    import time as _time

    from auvrac.runtime.campaign import ERROR, run_one
    from auvrac.runtime.scenario import load_scenario

    base = ensured(load_scenario("case2"))
    task = {"index": 7, "base": base, "overrides": {"uncertainty.scale.N_pdot": 1.1}, "cache": cache_dir,
            "settle_time": 20.0, "lyapunov": False, "n_parameters": 12, "keep_every": 0}
    started = _time.perf_counter()
    row = run_one(task)
    elapsed = _time.perf_counter() - started
    assert row["index"] == 7 and row["status"] == ERROR
    assert row["message"].startswith("ScenarioError") and "N_pdot" in row["message"]
    # the row's time is the run's own: all of run_one but the call (a few ms of overhead)
    assert 0 <= row["wall_time"] <= elapsed and elapsed - row["wall_time"] < 0.05 + 0.05 * elapsed


def test_run_metrics_measure_the_lyapunov_margin_from_two_outputs_on(ensured):
    # In-process (the campaign computes it in worker processes): the along-run margin needs two
    # outputs at least, and is then the integrated inequality's smallest value.
    from auvrac.runtime.campaign_metrics import run_metrics
    from auvrac.runtime.lyapunov import integrated_inequality
    from auvrac.runtime.scenario import load_scenario

    base = ensured(load_scenario("case2"))
    r = simulate(base.replace_run(duration=base.simulation.output_step))          # t = [0, dt]: two outputs
    assert r.t.size == 2
    m = run_metrics(r)
    check = integrated_inequality(r)
    assert np.isfinite(m["lyapunov_margin"]) and m["lyapunov_margin"] == float(check["smallest"])
    assert np.isnan(run_metrics(r, lyapunov=False)["lyapunov_margin"])


def test_overrides_refuse_a_scenario_changed_in_code():
    # apply_overrides rebuilds from the file's document: a change made to the Scenario object
    # would be lost without a word, so it is refused by field.
    import dataclasses

    from auvrac.runtime.scenario import load_scenario

    base = load_scenario("case2")
    assert apply_overrides(base, {"controller.rho": 2.0}).controller.rho == 2.0
    changed = dataclasses.replace(base, controller=dataclasses.replace(base.controller, law="lqr"))
    with pytest.raises(ScenarioError, match="changed after the scenario was read") as info:
        apply_overrides(changed, {"controller.rho": 2.0})
    assert info.value.key == "controller"


def test_a_campaign_on_a_changed_base_is_refused_before_any_run(tmp_path):
    # its runs skip the check (one base for all); run_campaign makes it once, before the first run
    import dataclasses

    campaign = load_campaign("case2-montecarlo")
    base = campaign.base
    campaign.base = dataclasses.replace(base, controller=dataclasses.replace(base.controller, law="lqr"))
    with pytest.raises(ScenarioError, match="changed after the scenario was read"):
        run_campaign(campaign, tmp_path / "out", workers=1)
    assert not list((tmp_path / "out" / "runs").glob("*.json"))


def test_a_vehicle_key_of_an_extending_vehicle_file_is_varied(tmp_path):
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.scenario import load_scenario

    base = load_scenario("pe-theorem1")                 # its vehicle extends bluerov2-heavy
    sc = apply_overrides(base, {"vehicle.rigid_body.inertia.Iz": 0.4}, workdir=tmp_path)
    v = load_vehicle(sc.vehicle)
    assert v.inertia["I_z"] == 0.4 and v.name == "bluerov2-heavy-pe" and v.mass == 13.5
