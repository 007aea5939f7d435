"""Store the shipped scenarios' trajectories as regression references (tests/data/regression/).

    .venv/bin/python tools/make_regression_reference.py [SCENARIO ...]
    .venv/bin/python tools/make_regression_reference.py --baselines

A name CASE+LAW is the reproduction's baseline LAW on the shipped scenario CASE
(``auvrac.app.study.baseline_scenario``); ``--baselines`` stores every baseline on
BASELINE_REGRESSION_CASES (tests/test_regression.py's BASELINE_RUNS, which must agree).

For each shipped scenario: the state every second from a run at the scenario's
own tolerances and from a run at tight tolerances (rtol = atol = 1e-8), with the
commit they were computed at. tests/test_regression.py compares today's runs
with them. Rerun this only when the physics is meant to change, and say why in
the commit.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from auvrac.app.pipeline import ensure_for
from auvrac.app.study import BASELINES, baseline_name, baseline_run
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.scenario import shipped_scenarios
from auvrac.runtime.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "data" / "regression"
TIGHT = 1e-8
#: Runs with actuators are stored over their first seconds only: their allocation switches between
#: limits at 20 Hz and runs at two tolerances part later (measured: 1e5 local tolerances by 30 s).
ACTUATED_WINDOW = 20.0
#: ... and over no more than the whole seconds in which the two runs stay this many local tolerances
#: apart (bluerov2-saturated parts from its tight run after 6 s: 1e3 local tolerances at 8 s, 1e6 at 12 s).
REPRODUCIBLE = 100.0


#: The cases whose baseline runs are stored (the PE reference's computed torque diverges by design).
BASELINE_REGRESSION_CASES = ("case1-rho0.3", "case2")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    names = sys.argv[1:] or shipped_scenarios()
    if names == ["--baselines"]:
        names = [baseline_name(case, law) for case in BASELINE_REGRESSION_CASES for law in BASELINES]
    for name in names:
        scenario = baseline_run(name)
        if scenario.actuated:       # reproducible over its first seconds only (tests/test_regression.py)
            scenario = scenario.replace_run(duration=min(scenario.simulation.duration, ACTUATED_WINDOW))
        ensure_for(load_vehicle(scenario.vehicle), scenario.controller.law, actuated=scenario.actuated,
                   sea=scenario.sea is not None)
        loop = build_closed_loop(scenario)
        run = simulate(scenario, closed_loop=loop)
        tight = simulate(scenario.replace_run(rtol=TIGHT, atol=TIGHT), closed_loop=loop)
        if not (run.success and tight.success):
            raise RuntimeError(f"{name}: {run.message} / {tight.message}")
        local = scenario.simulation.rtol * np.abs(tight.y).max(axis=1) + scenario.simulation.atol
        apart = (np.abs(run.y - tight.y) / local[:, None]).max(axis=0)      # per output
        keep = len(run.t)
        if scenario.actuated and np.any(apart > REPRODUCIBLE):
            keep = int(np.argmax(apart > REPRODUCIBLE))          # the whole seconds before they part are stored
        every = int(round(1.0 / scenario.simulation.output_step))
        np.savez_compressed(OUT / f"{name}.npz", t=run.t[:keep:every], x_run=run.y[:, :keep:every],
                            x_tight=tight.y[:, :keep:every], rtol=scenario.simulation.rtol,
                            atol=scenario.simulation.atol, tight=TIGHT, state_names=np.array(run.state_names),
                            commit=commit)
        err = apart[:keep:every]
        print(f"{name}: {run.stats['nsteps']} steps; stored to t = {run.t[:keep:every][-1]:g} s; "
              f"|run - tight| <= {err.max():.1f} (rtol |x|max + atol)")


if __name__ == "__main__":
    main()
