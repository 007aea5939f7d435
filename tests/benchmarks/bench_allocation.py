"""Benchmark: the in-loop thrust allocation, its passes, and in-loop against held allocation.

    .venv/bin/python tests/benchmarks/bench_allocation.py [--commands 20000] [--runs 3]

1. Passes: how many active-set passes (derive/active_set.py) the shipped
   eight-thruster layout needs, over random commands from 1 % to 30 times the
   capacity per axis (the generated algorithm's own count of the passes that
   change something, ``active_set.passes_taken``), and the largest distance of
   the generated solution from SciPy's BVLS on the same problem.
2. Runs: each actuated shipped scenario with the allocation in the loop and
   held at the output rate (a digital allocator, ``ClosedLoop.hold``): wall time
   of ``simulate()`` (median of ``--runs`` after a warm-up), steps, RHS and
   Jacobian evaluations.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import casadi as ca
import numpy as np

from auvrac.app.pipeline import ensure_for
from auvrac.core.vehicle import load_vehicle
from auvrac.derive.active_set import allocate, passes_for, passes_taken
from auvrac.derive.functions import _bvls_allocation
from auvrac.runtime.closed_loop import allocator_for, build_closed_loop
from auvrac.runtime.scenario import ALLOCATIONS, load_scenario
from auvrac.runtime.simulate import simulate

SCENARIOS = ("bluerov2-saturated", "bluerov2-saturated-aw", "case2-saturated", "case2-saturated-aw")


#: Passes the counting function runs: far more than any command of the shipped layout needs.
COUNTING_PASSES = 40


def bench_passes(n: int) -> None:
    A = allocator_for(load_vehicle("bluerov2-heavy"))
    m = A.B.shape[1]
    Bs, t = ca.SX.sym("Bs", 6, m), ca.SX.sym("t", 6)
    lo, hi = ca.SX.sym("lo", m), ca.SX.sym("hi", m)
    F = ca.Function("F", [Bs, t, lo, hi], [allocate(Bs, t, lo, hi, passes_for(m))])
    count = ca.Function("count", [Bs, t, lo, hi], [passes_taken(Bs, t, lo, hi, COUNTING_PASSES)])
    rng = np.random.default_rng(7)
    counts, worst = [], 0.0
    for _ in range(n):
        t_s = rng.standard_normal(6)
        t_s *= 10 ** rng.uniform(-2, 1.5) / np.abs(t_s).max()
        counts.append(int(count(A.Bs, t_s, A.lo_s, A.hi_s)))
        f = np.array(F(A.Bs, t_s, A.lo_s, A.hi_s)).ravel()
        worst = max(worst, float(np.abs(f - _bvls_allocation(A.Bs, t_s, A.lo_s, A.hi_s)).max()))
    counts = np.array(counts)
    print(f"bluerov2-heavy, {n} commands: passes needed max {counts.max()} (of {COUNTING_PASSES} run), 99 % <= "
          f"{int(np.percentile(counts, 99))}, generated with {passes_for(m)} passes "
          f"({F.n_instructions()} instructions); largest |f - f_BVLS| {worst:.2e} (scaled)")


def bench_runs(runs: int) -> None:
    for name in SCENARIOS:
        scenario = load_scenario(name)
        shipped = scenario.allocation
        ensure_for(load_vehicle(scenario.vehicle), scenario.controller.law, actuated=True)
        for mode in ALLOCATIONS:
            scenario = dataclasses.replace(scenario, allocation=mode)
            loop = build_closed_loop(scenario)
            simulate(scenario, closed_loop=loop)
            walls = []
            for _ in range(runs):
                start = time.perf_counter()
                r = simulate(scenario, closed_loop=loop)
                walls.append(time.perf_counter() - start)
            s = r.stats
            print(f"{name:22s} {mode:8s} {statistics.median(walls):8.3f} s  steps {s['nsteps']:7d}  "
                  f"RHS {s['nfevals']:7d}  Jacobians {s['njevals']:6d}  shipped: {shipped}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=int, default=20000)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    bench_passes(args.commands)
    bench_runs(args.runs)


if __name__ == "__main__":
    main()
