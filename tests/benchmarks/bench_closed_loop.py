"""Benchmark: the paper's runs compiled, against the same closed loop by hand in NumPy (a fair baseline).

    .venv/bin/python tests/benchmarks/bench_closed_loop.py [--runs 15] [--numpy-method LSODA] [--skip-numpy]

Case II (Remark 5, nps-auv2, 100 s, rtol 1e-6) and Case I (Theorem 1, white
noise, 100 s): the median and the minimum over ``--runs`` of

- the whole ``simulate()`` (integration, outputs, checks, result);
- the integration alone, its step, RHS and Jacobian counts, the method chosen;
- the batched outputs call;
- the cost per call of the compiled RHS and Jacobian (CasADi's own timers).

The baseline is tests/reference/closed_loop.py: the closed loop written by
hand from the raw files (Fossen's formulas in NumPy), with the inputs handled
as the compiled loop handles them: the biased sine, the current and the
set-points as functions of time, the run split at the same discontinuities
(the onset; for white noise every output time, where CVODES restarts too). It is
integrated by scipy's ``solve_ivp`` at the same tolerances; the benchmark
reports both RHS counts, the cost per RHS of each, the whole-run ratio and how
well the two agree.

Targets (issue 13): Case II whole simulate() <= 15 ms, integration <= 5 ms;
Case I <= 300 ms.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parents[1] / "reference")]

from closed_loop import ReferenceClosedLoop  # noqa: E402

from auvrac.app.pipeline import ensure_for  # noqa: E402
from auvrac.core.vehicle import load_vehicle  # noqa: E402
from auvrac.runtime.closed_loop import build_closed_loop  # noqa: E402
from auvrac.runtime.integration import Integration, integrate  # noqa: E402
from auvrac.runtime.interrupt import InterruptFlag  # noqa: E402
from auvrac.runtime.scenario import load_scenario  # noqa: E402
from auvrac.runtime.simulate import _evaluate, _noise_at_outputs, _segment_matrix, simulate  # noqa: E402


def timed(f, runs: int) -> tuple[float, float, object]:
    times, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times), out


def compiled(name: str, runs: int) -> dict:
    scenario = load_scenario(name)
    ensure_for(load_vehicle(scenario.vehicle), scenario.controller.law)
    loop = build_closed_loop(scenario)
    simulate(scenario, closed_loop=loop)                      # builds and caches the integrators

    def integration():
        run = Integration(loop, InterruptFlag())
        integrate(run)
        return run

    whole = timed(lambda: simulate(scenario, closed_loop=loop), runs)
    integ = timed(integration, runs)
    run = integ[2]
    keep = run.reached + 1
    S = _segment_matrix(loop, run.grid, keep)
    U, _ = _noise_at_outputs(run.U, keep)
    outputs = timed(lambda: _evaluate(loop, "outputs", run.grid, run.X, S, U, loop.p_true), runs)
    # Per-call costs from CasADi's timers on the integrator that ran.
    costs = {}
    for key, entry in loop.functions.items():
        if key[0] == "integrator":
            stats = entry[0].stats()
            for f in ("daeF", "jacF"):
                n = stats.get(f"n_call_{f}", 0)
                if n:
                    costs.setdefault(f, []).append(stats[f"t_proc_{f}"] / n)
    return {"scenario": scenario, "result": whole[2], "whole": whole[:2], "integration": integ[:2],
            "outputs": outputs[:2], "run": run,
            "per_call_us": {f: 1e6 * statistics.median(v) for f, v in costs.items()}}


def baseline(c: dict, method: str) -> dict:
    scenario, result = c["scenario"], c["result"]
    noise = c["run"].U if scenario.disturbance.noise_intensity.any() else None
    ref = ReferenceClosedLoop(scenario.path, noise=noise)
    t = time.perf_counter()
    x = ref.simulate(result.t, rtol=scenario.simulation.rtol, atol=scenario.simulation.atol, method=method)
    seconds = time.perf_counter() - t
    x0 = ref.x0()
    calls = 2000
    t = time.perf_counter()
    for _ in range(calls):
        ref(1.0, x0)
    per_rhs = (time.perf_counter() - t) / calls
    p = len(result.metadata["adapted"])
    e_ref = x[14 + p:20 + p] - x[:6]           # filter (eta_des without a multi-sine) - eta
    e = result["e"]
    agree = float(np.abs(e_ref - e).max() / np.abs(e).max())
    return {"seconds": seconds, "stats": ref.stats, "per_rhs_us": 1e6 * per_rhs, "agree": agree}


def report(name: str, c: dict, b: dict | None, numpy_method: str) -> None:
    r, run = c["result"], c["run"]
    print(f"== {name}: {r.t[-1]:g} s, rtol {c['scenario'].simulation.rtol:g}; method "
          + ", ".join(f"{ch['method']} from t = {ch['t']:g} s ({ch['reason']})" for ch in run.choices))
    print(f"   whole simulate():  median {c['whole'][0] * 1e3:7.1f} ms, min {c['whole'][1] * 1e3:7.1f} ms")
    print(f"   integration alone: median {c['integration'][0] * 1e3:7.1f} ms, min {c['integration'][1] * 1e3:7.1f} ms;"
          f" {run.stats['nsteps']} steps, {run.stats['nfevals']} RHS, {run.stats['njevals']} Jacobians")
    print(f"   outputs (one batched call, {r.t.size} points): median {c['outputs'][0] * 1e3:.1f} ms")
    print("   compiled cost per call: " + ", ".join(f"{f} {v:.2f} us" for f, v in c["per_call_us"].items()))
    if b is None:
        return
    s = b["stats"]
    print(f"   NumPy + solve_ivp ({numpy_method}), same inputs and splits: {b['seconds']:.2f} s, "
          f"{s['nfev']} RHS + {s['njev']} Jacobians in {s['calls']} calls; {b['per_rhs_us']:.0f} us per RHS; "
          f"tracking errors agree to {b['agree']:.1e} of their maximum")
    print(f"   ratio, whole run: {b['seconds'] / c['whole'][0]:.0f} x the whole simulate(), "
          f"{b['seconds'] / c['integration'][0]:.0f} x the integration; per RHS: "
          f"{b['per_rhs_us'] / c['per_call_us'].get('daeF', np.nan):.0f} x")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--numpy-method", default="LSODA")
    parser.add_argument("--skip-numpy", action="store_true")
    args = parser.parse_args()
    for name in ("case2", "case1-rho1"):
        c = compiled(name, args.runs if name == "case2" else max(3, args.runs // 3))
        b = None if args.skip_numpy else baseline(c, args.numpy_method)
        report(name, c, b, args.numpy_method)


if __name__ == "__main__":
    main()
