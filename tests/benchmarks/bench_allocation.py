"""Benchmark: the in-loop thrust allocation, its passes, and in-loop against held allocation.

    .venv/bin/python tests/benchmarks/bench_allocation.py [--commands 20000] [--runs 3]

1. Passes: how many active-set passes (derive/projected_newton.py) the shipped
   eight-thruster layout needs, over random commands from 1 % to 30 times the
   capacity per axis (a NumPy replay of the generated algorithm, counting the
   passes that change something), and the largest distance of the generated
   solution from SciPy's BVLS on the same problem.
2. Runs: each actuated shipped scenario with the allocation in the loop and
   held at the output rate (a digital allocator, ``ClosedLoop.hold``): wall time
   of ``simulate()`` (median of ``--runs`` after a warm-up), steps, RHS and
   Jacobian evaluations.
"""

from __future__ import annotations

import argparse
import statistics
import time

import casadi as ca
import numpy as np

from auvrac.derive.functions import _bvls_allocation
from auvrac.derive.projected_newton import EPS, allocate, passes_for
from auvrac.pipeline import ensure_for
from auvrac.runtime.closed_loop import allocator_for, build_closed_loop
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate
from auvrac.vehicle import load_vehicle

SCENARIOS = ("bluerov2-saturated", "bluerov2-saturated-aw", "case2-saturated", "case2-saturated-aw")


def _free_minimiser(Bs, t, bound, free):
    Bf = Bs * free[None, :]
    return Bf.T @ np.linalg.solve(Bf @ Bf.T + EPS * np.eye(6), t - Bs @ bound)


def passes_needed(Bs, lo, hi, t, most=100) -> int:
    """The passes of the generated active-set method that change the iterate (NumPy replay)."""
    m = Bs.shape[1]
    f = np.clip(_free_minimiser(Bs, t, np.zeros(m), np.ones(m)), lo, hi)
    held = (f <= lo) | (f >= hi)
    for k in range(most):
        free = ~held
        d = np.where(free, _free_minimiser(Bs, t, held * f, free.astype(float)) - f, 0.0)
        if np.abs(d).max() <= 1e-9:
            g = Bs.T @ (Bs @ f - t) + EPS * f
            pull = np.where(held, np.where(f <= lo, -g, g), -np.inf)
            if pull.max() <= 0:
                return k
            held = held.copy()
            held[int(np.argmax(pull))] = False
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(free & (d < 0), (lo - f) / d, np.where(free & (d > 0), (hi - f) / d, np.inf))
        alpha = min(1.0, ratio.min())
        f = np.clip(f + alpha * d, lo, hi)
        if alpha < 1.0:
            i = int(np.argmin(ratio))
            f[i] = lo[i] if d[i] < 0 else hi[i]
            held = held.copy()
            held[i] = True
    return most


def bench_passes(n: int) -> None:
    A = allocator_for(load_vehicle("bluerov2-heavy"))
    m = A.B.shape[1]
    Bs, t = ca.SX.sym("Bs", 6, m), ca.SX.sym("t", 6)
    lo, hi = ca.SX.sym("lo", m), ca.SX.sym("hi", m)
    F = ca.Function("F", [Bs, t, lo, hi], [allocate(Bs, t, lo, hi, passes_for(m))])
    rng = np.random.default_rng(7)
    counts, worst = [], 0.0
    for _ in range(n):
        t_s = rng.standard_normal(6)
        t_s *= 10 ** rng.uniform(-2, 1.5) / np.abs(t_s).max()
        counts.append(passes_needed(A.Bs, A.lo_s, A.hi_s, t_s))
        f = np.array(F(A.Bs, t_s, A.lo_s, A.hi_s)).ravel()
        worst = max(worst, float(np.abs(f - _bvls_allocation(A.Bs, t_s, A.lo_s, A.hi_s)).max()))
    counts = np.array(counts)
    print(f"bluerov2-heavy, {n} commands: passes needed max {counts.max()}, 99 % <= "
          f"{int(np.percentile(counts, 99))}, generated with {passes_for(m)} passes "
          f"({F.n_instructions()} instructions); largest |f - f_BVLS| {worst:.2e} (scaled)")


def bench_runs(runs: int) -> None:
    for name in SCENARIOS:
        scenario = load_scenario(name)
        ensure_for(load_vehicle(scenario.vehicle), scenario.controller.law, actuated=True)
        for mode in ("in-loop", "held"):
            loop = build_closed_loop(scenario)
            if mode == "held" and not loop.held:
                loop.hold()
            elif mode == "in-loop" and loop.held:
                loop.held, loop.commander = False, None
                loop.p[loop.loop.layout("p").slice("act.held")] = 0.0
            simulate(scenario, closed_loop=loop)
            walls = []
            for _ in range(runs):
                start = time.perf_counter()
                r = simulate(scenario, closed_loop=loop)
                walls.append(time.perf_counter() - start)
            s = r.stats
            print(f"{name:22s} {mode:8s} {statistics.median(walls):8.3f} s  steps {s['nsteps']:7d}  "
                  f"RHS {s['nfevals']:7d}  Jacobians {s['njevals']:6d}  shipped: {scenario.allocation}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=int, default=20000)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    bench_passes(args.commands)
    bench_runs(args.runs)


if __name__ == "__main__":
    main()
