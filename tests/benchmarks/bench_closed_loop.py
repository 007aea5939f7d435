"""Benchmark: the paper's Case II (Remark 5 / Theorem 2, nps-auv2), 100 s, rtol 1e-6.

    .venv/bin/python tests/benchmarks/bench_closed_loop.py [--numpy-runs N]

Reports the median wall time of the compiled run (CVODES call alone and the
whole simulate() with post-processing; target <= 50 ms), then integrates the
same closed loop written by hand in NumPy with scipy's solve_ivp at the same
tolerances, checks that the two agree, and reports the speed ratio
(target >= 100, aim 300).
"""

from __future__ import annotations

import argparse
import statistics
import time

import casadi as ca
import numpy as np
from numpy_closed_loop import NumpyClosedLoop
from scipy.integrate import solve_ivp

from auvrac.pipeline import ensure_closed_loop, ensure_model
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.inputs import disturbance_inputs, setpoint_inputs, time_grid
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import INTEGRATOR_OPTIONS, simulate
from auvrac.vehicle import load_vehicle


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--method", default="LSODA")
    args = parser.parse_args()
    scenario = load_scenario("case2")
    vehicle = load_vehicle(scenario.vehicle)
    ensure_model(vehicle)
    ensure_closed_loop(vehicle, scenario.controller.law)
    loop = build_closed_loop(scenario)
    run = scenario.run
    grid = time_grid(run.duration, run.output_step)
    U = np.vstack([disturbance_inputs(scenario.disturbance, grid), setpoint_inputs(scenario.reference, grid)])
    F = ca.integrator("F", "cvodes", loop.loop[f"{loop.loop.manifest['bundle']}_dae"], 0.0, grid,
                      {"abstol": run.atol, "reltol": run.rtol, "max_num_steps": run.max_num_steps,
                       **INTEGRATOR_OPTIONS})
    integrate, total = [], []
    for _ in range(args.runs):
        t = time.perf_counter()
        F(x0=loop.x0, p=loop.p, u=U)
        integrate.append(time.perf_counter() - t)
        total.append(simulate(scenario, closed_loop=loop).stats["wall_time"])
    result = simulate(scenario, closed_loop=loop)
    print(f"compiled, CVODES call alone: median {statistics.median(integrate) * 1e3:.1f} ms "
          f"(min {min(integrate) * 1e3:.1f}) over {args.runs} runs; {result.stats['nsteps']} steps, "
          f"{result.nfev} RHS, {result.njev} Jacobian evaluations")
    print(f"compiled, whole simulate() incl. post-processing: median {statistics.median(total) * 1e3:.1f} ms")

    numpy_loop = NumpyClosedLoop(loop, U, run.output_step)
    t = time.perf_counter()
    ref = solve_ivp(numpy_loop, (0.0, run.duration), loop.x0, method=args.method, t_eval=grid,
                    rtol=run.rtol, atol=run.atol)
    numpy_time = time.perf_counter() - t
    e_np = ref.y[14 + 12:20 + 12] - ref.y[:6]
    e_ca = result["e"]
    diff = np.abs(e_np - e_ca).max() / np.abs(e_ca).max()
    print(f"NumPy + solve_ivp ({args.method}): {numpy_time:.2f} s, {ref.nfev} RHS evaluations, "
          f"status {ref.status}; tracking error agrees to {diff:.2e} of its maximum")
    print(f"speed ratio (NumPy + solve_ivp) / (compiled CVODES call): "
          f"{numpy_time / statistics.median(integrate):.0f}; against whole simulate(): "
          f"{numpy_time / statistics.median(total):.0f}")


if __name__ == "__main__":
    main()
