"""Benchmark: runs with held commands, each interval by Dormand-Prince (the default) against BDF.

    .venv/bin/python tests/benchmarks/bench_held.py [--duration 100] [--rate 200]

Two runs whose input jumps at every output: case2-sampled in the loop with its
exported Remark 5 package with a floor on c(t) (software in the loop, no sensor
noise) and case2-saturated (a digital allocator at 20 Hz, thrusters at their
limits: its trajectory is sensitive to where the saturation switches, so both
methods are as far from the tight run, and the error says little). For each, the wall time of the integration by each
method and its largest error against a run at rtol = atol = 1e-10 over all states,
in local tolerances (rtol max|x| + atol of that state).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from auvrac.app.export import export_law
from auvrac.app.pipeline import ensure_for
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.controller import Controller
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.sensors import NO_SENSORS
from auvrac.runtime.sil import sil_vehicle, simulate_sil
from auvrac.runtime.simulate import simulate


def report(name: str, run) -> None:
    """Time and error of ``run(method, rtol)`` for Dormand-Prince (auto) and BDF, against a tight BDF run."""
    tight = run("bdf", 1e-10)
    for method in ("auto", "bdf"):
        run(method, None)                                  # loads and builds what the run needs
        t = time.perf_counter()
        r = run(method, None)
        seconds = time.perf_counter() - t
        sim = r.metadata["integrator"]
        local = sim["rtol"] * np.abs(tight.y).max(axis=1) + sim["atol"]
        error = (np.abs(r.y - tight.y).max(axis=1) / local).max()
        print(f"{name}, {'dopri' if method == 'auto' else method}: {seconds:.2f} s, {r.stats['nsteps']} steps, "
              f"{r.stats['nfevals']} RHS, {r.stats['njevals']} Jacobians; largest error {error:.3g} local tolerances")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=100.0)
    parser.add_argument("--rate", type=float, default=200.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        sc = dataclasses.replace(load_scenario("case2-sampled"), sensors=NO_SENSORS).replace_run(duration=args.duration)
        export_law("nps-auv2", "remark5-floor", Path(tmp) / "pkg", rate=args.rate, scenario="case2-sampled")
        ensure_for(sil_vehicle(sc), "remark5-floor", actuated=True)
        ctl = Controller(Path(tmp) / "pkg")
        report(f"case2-sampled SIL at {args.rate:g} Hz, {args.duration:g} s",
               lambda m, rtol: simulate_sil(sc.replace_run(method=m, **({"rtol": rtol, "atol": rtol} if rtol else {})),
                                            ctl, args.rate))
    held = load_scenario("case2-saturated").replace_run(duration=args.duration)
    ensure_for(load_vehicle(held.vehicle), held.controller.law, actuated=True)
    report(f"case2-saturated (allocator held at 20 Hz), {args.duration:g} s",
           lambda m, rtol: simulate(held.replace_run(method=m, **({"rtol": rtol, "atol": rtol} if rtol else {}))))


if __name__ == "__main__":
    main()
