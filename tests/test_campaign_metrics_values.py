"""Every metric of a campaign's dataset computed a second way: by hand, from the trajectories the
dataset stores (``--keep-trajectories``), and the true parameters from the vehicle file's own
numbers (primed coefficients made dimensional by hand, scaled by the run's factors)."""

from __future__ import annotations

import math
import tomllib

import pytest

from auvrac.core.vehicle import vehicle_path
from auvrac.runtime.scenario import scenario_path

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]

CAMPAIGN = """
name = "by-hand"
description = "Case II, three runs with trajectories, for metrics computed by hand"
base = "case2"
runs = 3
seed = 5

[[factors]]
key = "uncertainty.scale.Z_wdot"
design = "uniform"
low = 0.8
high = 1.2

[[factors]]
key = "uncertainty.scale.N_ur"
design = "uniform"
low = 0.5
high = 1.5
"""

#: The power of L in each adapted coefficient's (rho/2) L^k (Fossen's prime system, SNAME 1950).
L_POWER = {"X_udot": 3, "Y_vdot": 3, "Z_wdot": 3, "K_pdot": 5, "M_qdot": 5, "N_rdot": 5,
           "X_u|u|": 2, "Y_uv": 2, "Z_uw": 2, "K_up": 4, "M_uq": 4, "N_ur": 4}


def _integral(y: list[float], t: list[float]) -> float:
    """The trapezoidal rule, written out."""
    total = 0.0
    for k in range(1, len(t)):
        total += (y[k] + y[k - 1]) / 2 * (t[k] - t[k - 1])
    return total


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, cache_dir, ensured_module):
    from auvrac.app.campaign import run_campaign
    from auvrac.runtime.scenario import load_scenario

    ensured_module(load_scenario("case2"))
    folder = tmp_path_factory.mktemp("by-hand")
    path = folder / "by-hand.toml"
    path.write_text(CAMPAIGN)
    return run_campaign(path, out=folder / "out", workers=2, cache=cache_dir, keep_every=1, lyapunov=False)


def test_force_moment_and_energy_metrics_by_hand(dataset):
    t = dataset["time"].values.tolist()
    for run in range(dataset.sizes["run"]):
        tau = dataset["tau"].values[run].T                # (time, dof) in the file
        force = [math.sqrt(sum(tau[i, k] ** 2 for i in range(3))) for k in range(len(t))]
        moment = [math.sqrt(sum(tau[i, k] ** 2 for i in range(3, 6))) for k in range(len(t))]
        T = t[-1] - t[0]
        want = {"peak_force": max(force), "peak_moment": max(moment),
                "rms_force": math.sqrt(_integral([f * f for f in force], t) / T),
                "rms_moment": math.sqrt(_integral([m * m for m in moment], t) / T),
                "control_energy_force": _integral([f * f for f in force], t),
                "control_energy_moment": _integral([m * m for m in moment], t)}
        for name, value in want.items():
            assert float(dataset[name].values[run]) == pytest.approx(value, rel=1e-12), (run, name)


def test_error_metrics_by_hand(dataset):
    t = dataset["time"].values.tolist()
    settle = 20.0                                         # the campaign's settling time (runs of 100 s)
    for run in range(dataset.sizes["run"]):
        e = dataset["e"].values[run].T
        for axis in range(6):
            row = e[axis].tolist()
            late = [v for v, tk in zip(row, t, strict=True) if tk >= settle]
            want = {"iae": _integral([abs(v) for v in row], t), "ise": _integral([v * v for v in row], t),
                    "max_error_after_settling": max(abs(v) for v in late),
                    "rms_error_after_settling": math.sqrt(sum(v * v for v in late) / len(late))}
            for name, value in want.items():
                got = float(dataset[name].values[run, axis])
                assert got == pytest.approx(value, rel=1e-12, abs=1e-300), (run, axis, name)


def test_relative_estimate_errors_against_the_vehicle_files_numbers(dataset):
    vehicle = tomllib.loads(vehicle_path("nps-auv2").read_text())
    base = tomllib.loads(scenario_path("case2").read_text())["uncertainty"]["scale"]
    hydro = vehicle["hydrodynamics"]
    half_rho, L = vehicle["environment"]["rho"] / 2, hydro["length"]
    primed = {**hydro["added_mass"], **hydro["damping"]}
    names = dataset["parameter"].values.tolist()
    assert names == list(L_POWER)
    for run in range(dataset.sizes["run"]):
        scale = {**base, "Z_wdot": float(dataset["factor_uncertainty_scale_Z_wdot"].values[run]),
                 "N_ur": float(dataset["factor_uncertainty_scale_N_ur"].values[run])}
        for j, name in enumerate(names):
            true = primed[name] * half_rho * L ** L_POWER[name] * scale.get(name, 1.0)
            final = float(dataset["theta_hat_final"].values[run, j])
            want = abs(final - true) / abs(true)
            assert float(dataset["theta_relative_error"].values[run, j]) == pytest.approx(want, rel=1e-9), \
                (run, name)
