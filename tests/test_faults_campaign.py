"""Campaign faults, injected for real: resume into the wrong folder, two writers, killed parents,
silent or empty clusters, a scheduler killed mid-campaign, caps, every run failing.

Each class is one test (or a parametrized family); the campaign is Case II cut to a few
runs. Processes are real (``python -m auvrac``, ``dask scheduler``, ``dask worker``), and
so are the signals.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from fault_tools import cli, scenario

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]

CAMPAIGN = """
name = "{name}"
description = "Case II, a few runs, for the fault tests"
base = "{base}"
runs = {runs}
seed = 3

[[factors]]
key = "uncertainty.scale.Z_wdot"
design = "uniform"
low = {low}
high = 1.2
"""


def campaign_file(folder: Path, name="faulty", runs=4, low=0.8, base="case2", extra="") -> Path:
    path = folder / f"{name}.toml"
    path.write_text(CAMPAIGN.format(name=name, runs=runs, low=low, base=base) + extra)
    return path


@pytest.fixture(scope="module")
def warm(cache_dir, ensured_module):
    from auvrac.runtime.scenario import load_scenario

    ensured_module(load_scenario("case2"))
    return cache_dir


@pytest.fixture(scope="module")
def finished(warm, tmp_path_factory):
    """A finished 4-run campaign's folder and its file."""
    folder = tmp_path_factory.mktemp("finished")
    path = campaign_file(folder)
    done = cli("campaign", path, "--out", folder / "out", "--workers", "2", cache=warm)
    assert done.returncode == 0, done.stderr
    return folder


def _copy(finished: Path, tmp_path: Path) -> Path:
    import shutil

    shutil.copytree(finished / "out", tmp_path / "out")
    return tmp_path / "out"


def _rows(out: Path) -> dict[str, dict]:
    return {p.name: json.loads(p.read_text()) for p in sorted((out / "runs").glob("*.json"))}


# -- 1. resume checks what the rows belong to ------------------------------------------------------------------

@pytest.mark.parametrize("change, words", [
    ({"low": 0.5}, "the factors' values"),
    ({"name": "other"}, "the campaign file"),
    ({"base": "base.toml"}, "the base scenario"),
])
def test_resume_refuses_another_campaigns_folder(finished, warm, tmp_path, change, words):
    out = _copy(finished, tmp_path)
    before = _rows(out)
    scenario(tmp_path, file_name="base", onset="12.0")           # Case II, its disturbance 2 s later
    path = campaign_file(tmp_path, **{"name": "faulty", **change})
    done = cli("campaign", path, "--out", out, "--resume", cache=warm)
    assert done.returncode == 2, done.stderr
    assert "holds another campaign" in done.stderr and words in done.stderr and "nothing was run" in done.stderr
    assert _rows(out) == before


@pytest.mark.parametrize("options", [["--no-lyapunov"], ["--keep-trajectories", "5"]])
def test_resume_refuses_other_options(finished, warm, tmp_path, options):
    out = _copy(finished, tmp_path)
    done = cli("campaign", finished / "faulty.toml", "--out", out, "--resume", *options, cache=warm)
    assert done.returncode == 2 and "the options" in done.stderr


def test_resume_runs_again_foreign_damaged_and_lost_rows(finished, warm, tmp_path):
    out = _copy(finished, tmp_path)
    rows = _rows(out)
    names = sorted(rows)
    good = rows[names[0]]
    (out / "runs" / names[1]).write_text(json.dumps({**rows[names[1]], "identity": "0" * 64, "iae": [9.0] * 6}))
    (out / "runs" / names[2]).write_text(json.dumps({"index": 2, "status": 0}))          # keys missing
    (out / "runs" / names[3]).write_text(json.dumps({**rows[names[3]], "status": -11}))  # lost with a worker
    done = cli("campaign", finished / "faulty.toml", "--out", out, "--resume", cache=warm)
    assert done.returncode == 0, done.stderr
    assert "running 3 earlier runs again (1 lost with their worker, 2 damaged or not of this campaign)" in done.stderr
    assert "faulty: 4 runs, 0 failed or stopped early" in done.stdout          # the counts after the resume
    after = _rows(out)
    assert after[names[0]] == good
    for name in names[1:]:
        assert after[name]["identity"] == good["identity"] and after[name]["status"] == 0
        np.testing.assert_allclose(after[name]["iae"], rows[name]["iae"], rtol=1e-9)
    with xr.open_dataset(out / "faulty.nc", engine="h5netcdf") as ds:
        assert ds.attrs["identity"] == good["identity"]
        np.testing.assert_allclose(ds["iae"].values[1], rows[names[1]]["iae"], rtol=1e-9)


def test_runs_without_a_manifest_are_not_taken_for_this_campaign(finished, warm, tmp_path):
    out = _copy(finished, tmp_path)
    (out / "campaign.json").unlink()
    done = cli("campaign", finished / "faulty.toml", "--out", out, "--resume", cache=warm)
    assert done.returncode == 2 and "no campaign.json" in done.stderr


# -- 2. one writer per folder --------------------------------------------------------------------------------

def test_a_second_campaign_into_the_same_folder_is_refused(warm, tmp_path):
    path = campaign_file(tmp_path, runs=6)
    out = tmp_path / "out"
    first = subprocess.Popen([sys.executable, "-m", "auvrac", "campaign", str(path), "--out", str(out),
                              "--workers", "1"], env={**os.environ, "AUVRAC_CACHE": str(warm)},
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for _ in range(600):
        if (out / ".auvrac.lock").exists() and (out / ".auvrac.lock").stat().st_size:
            break
        time.sleep(0.05)
    second = cli("campaign", path, "--out", out, "--resume", cache=warm)
    assert second.returncode == 2, second.stderr
    assert "is being written by `auvrac campaign" in second.stderr and f"pid {first.pid}" in second.stderr
    _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    with xr.open_dataset(out / "faulty.nc", engine="h5netcdf") as ds:
        assert ds.sizes["run"] == 6 and np.all(ds["status"].values == 0) and np.all(ds["iae"].values > 0)


# -- 7. every run failing ------------------------------------------------------------------------------------

def test_a_campaign_whose_runs_fail_exits_1_with_every_row_written(warm, tmp_path):
    path = campaign_file(tmp_path, name="failing", extra='\n[[factors]]\nkey = "simulation.max_num_steps"\n'
                         'design = "list"\nvalues = [3]\n')
    done = cli("campaign", path, "--out", tmp_path / "out", cache=warm)
    assert done.returncode == 1, done.stderr
    assert "4 runs, 4 failed" in done.stdout
    with xr.open_dataset(tmp_path / "out" / "failing.nc", engine="h5netcdf") as ds:
        assert np.all(ds["status"].values != 0)
    # resumed: the failed runs are results (the integrator's step limit), kept and counted, not run again
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out" / "runs").glob("*.json")}
    again = cli("campaign", path, "--out", tmp_path / "out", "--resume", cache=warm)
    assert again.returncode == 1 and "4 runs, 4 failed" in again.stdout, again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out" / "runs").glob("*.json")} == stamps
    # two rows removed: only they run, and the counts are of the whole campaign
    for name in sorted(stamps)[:2]:
        (tmp_path / "out" / "runs" / name).unlink()
    again = cli("campaign", path, "--out", tmp_path / "out", "--resume", cache=warm)
    assert again.returncode == 1 and "4 runs, 4 failed" in again.stdout, again.stderr
    after = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out" / "runs").glob("*.json")}
    assert after.keys() == stamps.keys() and [n for n in after if after[n] != stamps[n]] == sorted(stamps)[:2]


# -- 10. workers die with their parent -----------------------------------------------------------------------

def _children(pid: int) -> set[int]:
    found = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        found |= {int(c) for c in text}
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_die_with_a_killed_campaign(warm, tmp_path, sig):
    path = campaign_file(tmp_path, runs=40)
    proc = subprocess.Popen([sys.executable, "-m", "auvrac", "campaign", str(path), "--out", str(tmp_path / "out"),
                             "--workers", "2"], env={**os.environ, "AUVRAC_CACHE": str(warm)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers: set[int] = set()
    for _ in range(1200):
        workers = _children(proc.pid)
        if len(workers) >= 2 and list((tmp_path / "out" / "runs").glob("*.json")):
            break
        time.sleep(0.05)
    assert len(workers) >= 2, "the pool should have started"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGTERM:
        assert proc.returncode == 143 and "terminated" in err
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "orphaned workers"
    runs = list((tmp_path / "out" / "runs").glob("*.json"))
    assert runs and not list((tmp_path / "out" / "runs").glob(".*.tmp"))
    assert all(json.loads(p.read_text())["status"] == 0 for p in runs)


# -- 11, 13. clusters that do not answer, have no workers, or die --------------------------------------------

def _silent_listener():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    accepted = []
    threading.Thread(target=lambda: accepted.append(server.accept()), daemon=True).start()
    return server


def _http_server():
    from http.server import HTTPServer, SimpleHTTPRequestHandler

    server = HTTPServer(("127.0.0.1", 0), SimpleHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


@pytest.mark.parametrize("kind", ["silent", "http"])
def test_an_address_that_is_not_a_scheduler_is_refused_within_the_timeout(warm, tmp_path, kind):
    server = _silent_listener() if kind == "silent" else _http_server()
    port = server.getsockname()[1] if kind == "silent" else server.server_address[1]
    started = time.monotonic()
    done = cli("campaign", campaign_file(tmp_path), "--out", tmp_path / "out", "--scheduler",
               f"tcp://127.0.0.1:{port}", "--connect-timeout", "2", cache=warm, timeout=60)
    assert done.returncode == 2, done.stderr
    assert time.monotonic() - started < 30
    assert "no Dask scheduler answered" in done.stderr or "not a Dask scheduler" in done.stderr
    assert not (tmp_path / "out" / "runs").exists() or not list((tmp_path / "out" / "runs").iterdir())
    server.close() if kind == "silent" else server.shutdown()


@pytest.mark.parametrize("address", ["nonsense", "tcp://", "tcp://host", "tcp://host:0", "tcp://host:99999",
                                     "http://127.0.0.1:8786", "tcp://127.0.0.1:8786/x", " tcp://a:1", "x" * 5000])
def test_malformed_scheduler_addresses_are_bad_input(address, tmp_path):
    done = cli("campaign", "rho-sweep", "--out", tmp_path / "out", "--scheduler", address)
    assert done.returncode == 2 and "is not a Dask scheduler address" in done.stderr
    assert "Traceback" not in done.stderr


def _dask(*args: str) -> subprocess.Popen:
    return subprocess.Popen([str(Path(sys.executable).parent / "dask"), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _scheduler(tmp_path: Path) -> tuple[subprocess.Popen, str]:
    file = tmp_path / "scheduler.json"
    proc = _dask("scheduler", "--port", "0", "--no-dashboard", "--scheduler-file", str(file))
    for _ in range(600):
        if file.exists() and file.stat().st_size:
            return proc, json.loads(file.read_text())["address"]
        time.sleep(0.05)
    raise RuntimeError("the scheduler did not start")


def _stop(*procs: subprocess.Popen) -> None:
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def test_a_scheduler_without_workers_is_refused_within_the_timeout(warm, tmp_path):
    scheduler, address = _scheduler(tmp_path)
    try:
        started = time.monotonic()
        done = cli("campaign", campaign_file(tmp_path), "--out", tmp_path / "out", "--scheduler", address,
                   "--connect-timeout", "2", cache=warm, timeout=60)
        assert done.returncode == 2 and "has no workers" in done.stderr
        assert time.monotonic() - started < 30
    finally:
        _stop(scheduler)


def _campaign_on(address: str, path: Path, out: Path, cache: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "auvrac", "campaign", str(path), "--out", str(out), "--scheduler",
                             address, "--connect-timeout", "20", *extra],
                            env={**os.environ, "AUVRAC_CACHE": str(cache)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_runs(out: Path, n: int, proc: subprocess.Popen) -> None:
    for _ in range(2400):
        if len(list((out / "runs").glob("*.json"))) >= n or proc.poll() is not None:
            return
        time.sleep(0.05)


@pytest.mark.parametrize("killed", ["scheduler", "worker"])
def test_a_cluster_lost_mid_campaign_stops_with_exit_2_and_resume_finishes(warm, tmp_path, killed):
    scheduler, address = _scheduler(tmp_path)
    worker = _dask("worker", address, "--nworkers", "1", "--nthreads", "1", "--no-nanny")
    path, out = campaign_file(tmp_path, runs=60), tmp_path / "out"
    try:
        proc = _campaign_on(address, path, out, warm, "--worker-timeout", "3")
        _wait_for_runs(out, 2, proc)
        _stop(scheduler if killed == "scheduler" else worker)
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 2, err
        assert ("lost the Dask scheduler" if killed == "scheduler" else "has had no workers for 3 s") in err
        assert "--resume" in err and "Traceback" not in err
    finally:
        _stop(worker, scheduler)
    rows = _rows(out)
    assert 0 < len(rows) < 60 and all(r["status"] == 0 for r in rows.values())      # no LOST rows
    done = cli("campaign", path, "--out", out, "--resume", "--workers", "2", cache=warm)
    assert done.returncode == 0, done.stderr
    assert len(_rows(out)) == 60


# -- 12. caps ------------------------------------------------------------------------------------------------

def test_more_workers_than_allowed_is_bad_input(tmp_path):
    done = cli("campaign", "rho-sweep", "--out", tmp_path / "out", "--workers", "100000")
    assert done.returncode == 2 and "outside 1..256" in done.stderr


def test_the_pool_never_has_more_processes_than_runs():
    from auvrac.runtime.campaign_pool import run_locally

    rows = []
    run_locally([{"index": i} for i in range(3)], 200, _pid_row, rows.append, lambda t, m: {})
    assert len({r["pid"] for r in rows}) <= 3 and sorted(r["index"] for r in rows) == [0, 1, 2]


def _pid_row(task: dict) -> dict:
    time.sleep(0.2)
    return {"index": task["index"], "pid": os.getpid()}


@pytest.mark.parametrize("extra, key", [
    ("", "[runs]"),
    ('\n[[factors]]\nkey = "controller.rho"\ndesign = "grid"\nlow = 1.0\nhigh = 2.0\npoints = 10000000\n',
     "points"),
    ('\n[[factors]]\nkey = "controller.rho"\ndesign = "grid"\nlow = 1.0\nhigh = 2.0\npoints = 1000\n'
     '\n[[factors]]\nkey = "controller.K[0]"\ndesign = "grid"\nlow = 1.0\nhigh = 2.0\npoints = 1000\n', "factors"),
])
def test_a_campaign_too_large_is_refused_before_any_run(tmp_path, extra, key):
    path = campaign_file(tmp_path, runs=1_000_000_000 if not extra else 4, extra=extra)
    started = time.monotonic()
    done = cli("campaign", path, "--out", tmp_path / "out", timeout=120)
    assert done.returncode == 2 and "100000" in done.stderr.replace(",", "") and key in done.stderr, done.stderr
    assert time.monotonic() - started < 60 and not (tmp_path / "out").exists()
