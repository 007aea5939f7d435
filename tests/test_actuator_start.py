"""The thrusters' lag state starts at the first command, in the loop and with held commands: a run
that starts with the actuators away from zero has no start-up transient, and then follows the
first-order lag T f_dot = command - f (derive/actuators.py)."""

import numpy as np
import pytest

from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.scenario import load_scenario, scenario_path
from auvrac.runtime.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]


def test_the_lag_starts_at_the_first_command_and_then_lags(ensured, tmp_path):
    # bluerov2-saturated, moving at t = 0: the law commands at once (e_dot = -eta_dot)
    text = scenario_path("bluerov2-saturated").read_text()
    assert "[initial]" not in text
    path = tmp_path / "bluerov2-moving.toml"
    path.write_text(text.replace('name = "bluerov2-saturated"', 'name = "bluerov2-moving"', 1)
                    + "\n[initial]\nnu = [0.3, 0.0, 0.2, 0.0, 0.0, 0.2]\n")
    scenario = ensured(load_scenario(path)).replace_run(duration=2.0)
    r = simulate(scenario)
    thrust, command = r["thrust"], r["command"]
    assert np.abs(command[:, 0]).max() > 1.0           # away from zero: the buoyancy is held from t = 0
    np.testing.assert_allclose(thrust[:, 0], command[:, 0], rtol=1e-12, atol=1e-12)
    # between outputs, f(t) of the lag: the recorded thrust against a hand integration of the lag
    # (trapezoidal on the recorded command, output step apart)
    T = float(load_vehicle("bluerov2-heavy").actuators.time_constant)
    t = r.t
    f = thrust[:, 0].copy()
    for k in range(1, 6):
        h = t[k] - t[k - 1]
        f = (f * (1 - h / (2 * T)) + h / (2 * T) * (command[:, k - 1] + command[:, k])) / (1 + h / (2 * T))
    scale = np.abs(command[:, :6]).max()
    np.testing.assert_allclose(thrust[:, 5], f, atol=2e-2 * scale)
