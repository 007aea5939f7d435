"""The compiled closed loop against a hand-written NumPy loop built from the raw files alone.

tests/reference/closed_loop.py reads the vehicle and scenario files with tomllib,
converts every unit itself (degrees, primed coefficients), writes the plant from
Fossen's formulas and the corrected laws from the paper, and handles the current,
the set-point switches and the biased sine as functions of time. Both are
integrated to tight tolerances (CVODES 1e-10, DOP853 1e-9), so they agree to
about 1e-8 relative; 1e-6 is the stated tolerance (a wrong unit, sign, rotation,
switch time or coefficient is off by far more).
"""

import numpy as np
import pytest
from closed_loop import ReferenceClosedLoop

from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate

from conftest import DATA

pytestmark = pytest.mark.slow
TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def runs(ensured_module):
    path = DATA / "current-schedule.toml"
    scenario = ensured_module(load_scenario(path))
    result = simulate(scenario)
    assert result.success, result.message
    reference = ReferenceClosedLoop(path).simulate(result.t, rtol=1e-9, atol=1e-9)
    return scenario, result, reference


@pytest.mark.parametrize("block", ["eta", "nu", "theta_hat", "alpha_hat", "beta_hat", "filter", "filter_dot",
                                   "filter_ddot"])
def test_state_matches_the_hand_written_loop(runs, block):
    scenario, result, reference = runs
    layout = result_layout(result)
    got, want = result.y[layout[block]], reference[layout[block]]
    scale = np.abs(want).max(axis=-1, keepdims=True) + 1e-12
    err = (np.abs(got - want) / scale).max()
    assert err < TOLERANCE, f"{block}: {err:.2e}"


def result_layout(result):
    names = result.state_names
    blocks = {"eta": range(0, 6), "nu": range(6, 12)}
    idx = [i for i, n in enumerate(names) if n.startswith("theta_hat[")]
    blocks["theta_hat"] = idx
    blocks["alpha_hat"] = [names.index("alpha_hat")]
    blocks["beta_hat"] = [names.index("beta_hat")]
    for b in ("filter", "filter_dot", "filter_ddot"):
        blocks[b] = [i for i, n in enumerate(names) if n.split("[")[0] == b]
    return {k: list(v) for k, v in blocks.items()}


def test_the_disturbance_and_current_acting_match(runs):
    scenario, result, _ = runs
    ref = ReferenceClosedLoop(scenario.path)
    # Right-continuous at the switches (the input in force just after each output time).
    expected = np.column_stack([ref.d_eta(t + 1e-12) for t in result.t])
    np.testing.assert_allclose(result["d"], expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(result["v_c"], np.tile(ref.v_c[:, None], (1, result.t.size)), rtol=0, atol=0)


def test_set_points_switch_at_their_times(runs):
    # The filter's acceleration is continuous, its jerk jumps at each switch: the desired
    # trajectory's third derivative changes sign where the set-point jumps, not an interval later.
    scenario, result, _ = runs
    layout = result_layout(result)
    t = result.t
    ddot = result.y[layout["filter_ddot"]]
    jerk = np.diff(ddot, axis=1) / np.diff(t)
    for k, t_switch in enumerate(scenario.reference.times[1:], start=1):
        i = int(round(t_switch / scenario.simulation.output_step))
        step = scenario.reference.setpoints[k] - scenario.reference.setpoints[k - 1]
        axis = int(np.argmax(np.abs(step)))
        # W^3 (r - x_f) jumps by W^3 step at the switch: the largest change of the mean jerk of
        # neighbouring intervals lies between interval i - 1 (before t_switch) and i (after).
        window = np.abs(np.diff(jerk[axis, i - 5:i + 5]))
        assert int(np.argmax(window)) + i - 5 == i - 1
        omega = scenario.reference.omega[axis]
        assert window.max() == pytest.approx(omega**3 * abs(step[axis]), rel=0.15)


def test_a_ramped_onset_matches_the_hand_written_loop(ensured_module, tmp_path_factory):
    # The disturbance ramps in linearly over 0.5 s: states and the recorded d (outputs at
    # the output times, in the middle of the ramp too) against the NumPy loop.
    path = tmp_path_factory.mktemp("ramp") / "ramp.toml"
    path.write_text((DATA / "current-schedule.toml").read_text().replace("onset = 0.3", "onset = 0.3\nramp = 0.5"))
    scenario = ensured_module(load_scenario(path))
    result = simulate(scenario)
    ref = ReferenceClosedLoop(path)
    reference = ref.simulate(result.t, rtol=1e-9, atol=1e-9)
    expected = np.column_stack([ref.d_eta(t + 1e-12) for t in result.t])
    # 1e-6 N: the 1e-12 s shift that takes the right-hand value, times a ramp of ~1e4 N/s, is 1e-8 N
    np.testing.assert_allclose(result["d"], expected, rtol=1e-10, atol=1e-6)
    ramp = (result.t > 0.3) & (result.t < 0.8)
    assert np.all(np.abs(result["d"][:, ramp]).max(axis=1)[[0, 2]] > 0)          # acting, partly
    layout = result_layout(result)
    for block in ("eta", "nu"):
        got, want = result.y[layout[block]], reference[layout[block]]
        scale = np.abs(want).max(axis=-1, keepdims=True) + 1e-12
        assert (np.abs(got - want) / scale).max() < TOLERANCE, block
