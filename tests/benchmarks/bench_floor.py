"""Benchmark: what CasADi's CVODES costs on this machine before any arithmetic of the closed loop.

    .venv/bin/python tests/benchmarks/bench_floor.py [--runs 15]

Issue 13 asks for Case II's integration in <= 5 ms. This separates the run's
time into what the integrator costs whatever the right-hand side computes
and what the generated code computes:

- ``per step``: a 44-state problem (the size of Case II's nps-auv2 loop) whose
  RHS is a cheap linear map and whose Jacobian is constant, integrated with
  Case II's method and options (BDF, Newton, dense LAPACK LU, rtol = atol =
  1e-6) over a run that takes thousands of steps, about one RHS call per
  step: its time divided by its steps is CVODES's and CasADi's fixed cost of
  a step (the RHS call through CasADi, the Newton solve, the error test, the
  occasional Jacobian and LU).
- ``per RHS call``: CasADi's own timer on that cheap RHS (``t_proc_daeF``
  over its calls). It times every call with two ``std::clock()`` calls; the
  cost of one is measured here as ``time.process_time()`` (the same
  ``clock_gettime(CLOCK_PROCESS_CPUTIME_ID)`` system call).
- ``per output``: the same problem with a zero RHS over 1 and over 2,000
  output times (CVODES interpolates them).

Then Case II itself: its counts (steps, RHS calls, Jacobians, outputs), the
integrator's floor for those counts with an RHS that costs nothing, and the
time CasADi's timers give the generated RHS and Jacobian. What is left of the
measured integration is the work of the iterations the floor does not count
(RHS calls beyond one per step, LU factorisations of the 44 x 44 matrix).
"""

from __future__ import annotations

import argparse
import statistics
import time

import casadi as ca
import numpy as np

from auvrac.app.pipeline import ensure_for
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.integration import METHODS, Integration, integrate
from auvrac.runtime.interrupt import InterruptFlag
from auvrac.runtime.scenario import load_scenario

N_STATES = 44


def median_time(f, runs: int) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def cheap_problem(ode_of, t_end: float, n_out: int, runs: int) -> tuple[float, dict]:
    """Median time and stats of CVODES (Case II's options) on ``x' = ode_of(x)``, 44 states."""
    x = ca.SX.sym("x", N_STATES)
    F = ca.integrator("floor", "cvodes", {"x": x, "ode": ode_of(x)}, 0.0, np.linspace(0, t_end, n_out + 1)[1:],
                      {"abstol": 1e-6, "reltol": 1e-6, "max_num_steps": 10**6, "disable_internal_warnings": True,
                       **METHODS["bdf"]})
    x0 = np.ones(N_STATES)
    seconds = median_time(lambda: F(x0=x0), runs)
    return seconds, F.stats()


def oscillators(x: ca.SX) -> ca.SX:
    """22 lightly damped oscillators, 1 to 7.3 rad/s: many steps, one RHS call each, a constant Jacobian."""
    A = np.zeros((N_STATES, N_STATES))
    for i in range(0, N_STATES, 2):
        w = 1.0 + 0.3 * i
        A[i, i + 1], A[i + 1, i], A[i, i], A[i + 1, i + 1] = w, -w, -0.01, -0.01
    return ca.mtimes(ca.DM(A), x)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=15)
    args = parser.parse_args()

    clock = median_time(lambda: [time.process_time() for _ in range(1000)], 20) / 1000
    t_osc, s_osc = cheap_problem(oscillators, 100.0, 1, max(3, args.runs // 3))
    per_step = t_osc / s_osc["nsteps"]
    per_call = s_osc["t_proc_daeF"] / s_osc["n_call_daeF"]
    t_one, _ = cheap_problem(lambda x: 0 * x, 100.0, 1, args.runs)
    t_many, _ = cheap_problem(lambda x: 0 * x, 100.0, 2000, args.runs)
    per_output = (t_many - t_one) / 1999
    print(f"this machine: one clock() (process CPU time, a system call) {clock * 1e6:.2f} us; CasADi times "
          "every RHS and Jacobian call with two")
    print(f"CVODES in CasADi, 44 states, cheap RHS: {per_step * 1e6:.2f} us per step "
          f"({s_osc['nsteps']} steps, {s_osc['nfevals']} RHS, {s_osc['nlinsetups']} Jacobian setups in "
          f"{t_osc * 1e3:.1f} ms); {per_call * 1e6:.2f} us per RHS call by CasADi's timer; "
          f"{per_output * 1e6:.2f} us per output")

    scenario = load_scenario("case2")
    ensure_for(load_vehicle(scenario.vehicle), scenario.controller.law)
    loop = build_closed_loop(scenario)

    def run():
        r = Integration(loop, InterruptFlag())
        integrate(r)
        return r

    run()                                            # builds the integrators
    t_case2 = median_time(run, args.runs)

    def timers() -> float:
        """CasADi's timers of the generated RHS and Jacobian, summed over the run's integrators (cumulative)."""
        return sum(entry[0].stats().get(f"t_proc_{f}", 0.0) for key, entry in loop.functions.items()
                   if key[0] == "integrator" for f in ("daeF", "jacF"))

    before = timers()
    r = run()
    steps, rhs, jac = r.stats["nsteps"], r.stats["nfevals"], r.stats["njevals"]
    outputs = r.grid.size - 1
    generated = timers() - before - (rhs + jac) * per_call   # what the timers give the generated code itself
    floor = steps * per_step + (rhs - steps) * per_call + outputs * per_output
    print(f"Case II integration: median {t_case2 * 1e3:.2f} ms over {args.runs} runs; {steps} steps, {rhs} RHS, "
          f"{jac} Jacobians, {outputs} outputs")
    print(f"   the integrator's floor for these counts with an RHS that costs nothing: {floor * 1e3:.2f} ms")
    print(f"   the generated RHS and Jacobian (CasADi's timers, less the cheap call's time): "
          f"{generated * 1e3:.2f} ms")
    print(f"   the rest (LU factorisations and solves beyond the floor's, Python): "
          f"{(t_case2 - floor - generated) * 1e3:.2f} ms")
    print("   target (issue 13): 5 ms")


if __name__ == "__main__":
    main()
