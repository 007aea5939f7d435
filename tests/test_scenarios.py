"""Scenario files: shipped ones load; bad ones fail naming the key."""

from pathlib import Path

import numpy as np
import pytest

from auvrac.runtime.inputs import noise_inputs, segments, time_grid
from auvrac.runtime.scenario import ScenarioError, load_scenario, shipped_scenarios

BASE = Path(load_scenario("case2").path).read_text()


def test_shipped_scenarios_load():
    assert {"case1-rho1", "case1-rho0.3", "case2"} <= set(shipped_scenarios())
    for name in shipped_scenarios():
        load_scenario(name)


@pytest.mark.parametrize("old, new, key, words", [
    ("[controller]\n", "[controller]\ncolour = 1\n", "controller.colour", "not a known key"),
    ('law = "remark5"', 'law = "theorem3"', "controller.law", "must be one of"),
    ("inertia = 0.2", "inertia = 1.5", "uncertainty.inertia", "must be < 1"),
    ("rtol = 1e-6", "rtol = 0.5", "simulation.rtol", "too loose"),
    ("onset = 10.0", "onset = 10.01", "disturbance.sinusoid.onset", "not on the output grid"),
    ("duration = 100.0", "duration = 100.01", "simulation.output_step", "does not divide"),
    ("gamma_beta = 10000.0", "gamma_beta = -1.0", "controller.gamma_beta", "must be > 0"),
    ("K = [12000.0,", "K = [-12000.0,", "controller.K", "positive definite"),
    ("Gamma = 1000.0", "Gamma = [1000.0, 1000.0, 0.0]", "controller.Gamma", "must be positive"),
    ("Gamma = 1000.0", "Gamma = [1000.0, -1.0]", "controller.Gamma", "must be positive"),
    ("Gamma = 1000.0", "Gamma = []", "controller.Gamma", "empty list"),
])
def test_bad_scenarios_name_the_key(tmp_path, old, new, key, words):
    assert old in BASE
    path = tmp_path / "bad.toml"
    path.write_text(BASE.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == key, str(info.value)
    assert words in str(info.value) and "Fix:" in str(info.value)


def test_unknown_scenario_name():
    with pytest.raises(ScenarioError, match="shipped scenario"):
        load_scenario("case3")


def test_white_noise_intensity_means_the_same_at_any_step():
    from dataclasses import replace

    dist = replace(load_scenario("case1-rho1").disturbance, noise_intensity=np.full(6, 4.0))
    for dt in (0.01, 0.1):
        d = noise_inputs(dist, time_grid(2000.0, dt))[:, 1:]
        # Variance q/dt per sample: the integral over one second has variance q.
        per_second = d.reshape(6, -1, int(round(1 / dt))).sum(axis=2) * dt
        assert per_second.var() == pytest.approx(4.0, rel=0.05)


def test_sinusoid_onset_splits_the_run_on_the_grid():
    # The periodic disturbance is evaluated in the generated code; the run is split at its onset,
    # the gate 0 before it and 1 after.
    sc = load_scenario("case2")
    grid = time_grid(20.0, 0.05)
    segs = segments(sc, grid)
    k_on = int(round(10.0 / 0.05))
    assert [(s.k0, s.k1, s.gate, s.gate_rate) for s in segs] == [(0, k_on, 0.0, 0.0), (k_on, grid.size - 1, 1.0, 0.0)]


def test_singular_initial_attitude_is_refused(tmp_path):
    path = tmp_path / "singular.toml"
    path.write_text(BASE.replace("[simulation]", "[initial]\nattitude_deg = [0.0, 90.0, 0.0]\n\n[simulation]", 1))
    with pytest.raises(ScenarioError, match="singular") as info:
        load_scenario(path)
    assert info.value.key == "initial.attitude_deg"


def test_a_scenario_and_its_parts_are_immutable_values():
    # Campaigns derive runs from one base scenario and the loop cache keys on it: no run may
    # change the base in place.
    import dataclasses

    scenario = load_scenario("case2")
    parts = [scenario] + [getattr(scenario, f.name) for f in dataclasses.fields(scenario)
                          if dataclasses.is_dataclass(getattr(scenario, f.name))]
    assert len(parts) >= 5
    for part in parts:
        name = dataclasses.fields(part)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(part, name, getattr(part, name))


def test_initial_estimates_of_the_wrong_size_are_refused(cache_dir):
    import dataclasses

    from auvrac.runtime.closed_loop import build_closed_loop

    s = load_scenario("case2")
    wrong = dataclasses.replace(s, controller=dataclasses.replace(s.controller, theta_hat0=[1.0, 2.0]))
    with pytest.raises(ScenarioError, match=r"theta_hat0.*has 2 values, nps-auv2 adapts 12"):
        build_closed_loop(wrong, cache_dir)
