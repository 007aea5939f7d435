"""Today's runs against stored references (tests/data/regression, tools/make_regression_reference.py).

Each reference holds, every second of each shipped scenario, the state from a run
at the scenario's tolerances and from a run at rtol = atol = 1e-8, computed when
the physics was last meant to change. A run today must be as close to the tight
reference as the stored run was, up to a factor, plus a few times the local
tolerance: per state, |x - x_tight| <= 3 max|x_stored - x_tight| + 100 (rtol
max|x| + atol). A change of method or of solver options passes; a change of
physics (a coefficient, a unit, a sign) does not, because the stored runs agree
with the tight ones to far less than any such change moves a trajectory.

Why 100 local tolerances: the same code on another CPU takes other steps (glibc's
sin, cos and exp take FMA paths where the CPU has them), and the run's global
error moves with its steps. Measured: case2's yaw rate, stored on one machine,
is 85 local tolerances from its tight run on an Intel Xeon with AVX-512, where
the stored run was 17. A doubled damping or a set-point in radians moves the
states by 1e-2 to 1, far beyond 100 local tolerances (1e-4).
"""

from pathlib import Path

import numpy as np
import pytest

from auvrac.app.study import BASELINES, baseline_name, baseline_run
from auvrac.runtime.scenario import shipped_scenarios
from auvrac.runtime.simulate import simulate

REFERENCES = Path(__file__).parent / "data" / "regression"
pytestmark = pytest.mark.xdist_group("compiled-loops")


#: The reproduction's baselines whose runs are stored too (CASE+LAW, tools/make_regression_reference.py).
BASELINE_RUNS = [baseline_name(case, law) for case in ("case1-rho0.3", "case2") for law in BASELINES]


@pytest.mark.parametrize("name", shipped_scenarios() + BASELINE_RUNS)
def test_runs_agree_with_the_stored_references(ensured, name):
    ref = np.load(REFERENCES / f"{name}.npz")
    scenario = ensured(baseline_run(name))
    # Runs with actuators are stored over their first seconds (tools/make_regression_reference.py)
    scenario = scenario.replace_run(duration=float(ref["t"][-1]))
    result = simulate(scenario)
    assert result.success, result.message
    assert list(ref["state_names"]) == result.state_names
    every = int(round(1.0 / scenario.simulation.output_step))
    x = result.y[:, ::every]
    np.testing.assert_allclose(result.t[::every], ref["t"], rtol=0, atol=1e-12)
    tight, stored = ref["x_tight"], ref["x_run"]
    local = float(ref["rtol"]) * np.abs(tight).max(axis=1) + float(ref["atol"])
    allowed = 3 * np.abs(stored - tight).max(axis=1) + 100 * local
    error = np.abs(x - tight).max(axis=1)
    worst = int(np.argmax(error / allowed))
    assert np.all(error <= allowed), (f"{result.state_names[worst]}: {error[worst]:.3g} > {allowed[worst]:.3g} "
                                      f"(stored run: {np.abs(stored - tight).max(axis=1)[worst]:.3g})")


def test_the_references_separate_right_from_wrong():
    # The stored runs are far closer to the tight ones than the margin a physics change needs:
    # the largest allowed error is a small part of each state's range.
    for path in sorted(REFERENCES.glob("*.npz")):
        ref = np.load(path)
        tight, stored = ref["x_tight"], ref["x_run"]
        span = np.ptp(tight, axis=1)
        local = float(ref["rtol"]) * np.abs(tight).max(axis=1) + float(ref["atol"])
        moving = span > 1e4 * local           # the states that move (not those at rest up to the tolerance)
        allowed = 3 * np.abs(stored - tight).max(axis=1) + 100 * local
        assert moving.sum() >= 12, path.name
        worst = np.max(allowed[moving] / span[moving])
        assert worst < 0.05, f"{path.name}: an allowed error of {worst:.1%} of a state's range"
