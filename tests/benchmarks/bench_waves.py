"""What a sea costs: bluerov2-waves (100 s, Hs = 1 m, 24 components in the generated code) against the
same run in calm water, back to back in one process.

    .venv/bin/python tests/benchmarks/bench_waves.py [--repeat 5]

The calm run is bluerov2-waves without its [sea] table (the loop without the sea's kinematics);
each figure is the best of the repeats, with the integrator's step and RHS counts. The target is a
wave run at most 10x the calm run. Also the compile time of the sea's loop, and its lines of C.
"""

from __future__ import annotations

import argparse
import dataclasses
import time


def _best(scenario, loop, repeat: int) -> tuple[float, dict]:
    from auvrac.runtime.simulate import simulate

    best, stats = float("inf"), {}
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = simulate(scenario, closed_loop=loop)
        elapsed = time.perf_counter() - t0
        if elapsed < best:
            best, stats = elapsed, r.stats
    return best, stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    from auvrac.app.pipeline import ensure_for
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.closed_loop import build_closed_loop
    from auvrac.runtime.scenario import load_scenario

    waves = load_scenario("bluerov2-waves")
    calm = dataclasses.replace(waves, sea=None)
    vehicle = load_vehicle(waves.vehicle)
    for sc in (waves, calm):
        for report in ensure_for(vehicle, sc.controller.law, sea=sc.sea is not None):
            if report.status != "up to date":
                print(f"{report.bundle}: {report.status} {report.seconds}")
    figures = {}
    for label, sc in (("calm", calm), ("waves", waves)):
        loop = build_closed_loop(sc, vehicle=vehicle)
        seconds, stats = _best(sc, loop, args.repeat)
        figures[label] = seconds
        print(f"{label:6s} {seconds * 1e3:8.1f} ms  ({stats['nsteps']} steps, {stats['nfevals']} RHS, "
              f"{stats['njevals']} Jacobians)")
    print(f"ratio  {figures['waves'] / figures['calm']:8.1f} x (target <= 10 x)")


if __name__ == "__main__":
    main()
