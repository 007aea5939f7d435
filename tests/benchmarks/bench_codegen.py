"""Benchmarks of code generation (run on demand, not in the test suite).

    .venv/bin/python tests/benchmarks/bench_codegen.py

- `auvrac generate nps-auv2` from an empty cache, derivation included
  (target <= 10 s, aim < 5 s), in a fresh process each time;
- each generated function's instruction count;
- one forward-dynamics evaluation in C over a batch of 1e5 states
  (Function.map, so Python call overhead is excluded; target <= 2 us);
- the translation units (derive/generate.py UNITS): each shipped thruster and
  Case II closed loop compiled as its manifest says (right-hand side at -O1, the
  rest at -O0, both units at once) against everything at -O1, and the wall time
  of a run of its scenario with each library (median of 3).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time

import casadi as ca
import numpy as np


def generate_from_empty_cache(runs: int = 3) -> list[float]:
    times = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "auvrac.cli", "generate", "nps-auv2", "--force",
                            "--cache", cache, "--out", out], check=True, capture_output=True)
            times.append(time.perf_counter() - t)
    return times


def forward_dynamics_batch(n: int = 100_000) -> float:
    from auvrac.pipeline import ensure_model
    from auvrac.runtime.loader import load_model
    from auvrac.vehicle import load_vehicle

    vehicle = load_vehicle("nps-auv2")
    ensure_model(vehicle)
    model = load_model(vehicle)
    f = model["nps_auv2_forward_dynamics"].map(n)
    rng = np.random.default_rng(0)
    eta = np.vstack([rng.normal(0, 5, (3, n)), rng.uniform(-1.3, 1.3, (3, n))])
    nu = np.vstack([rng.normal(0, 1.5, (3, n)), rng.normal(0, 0.3, (3, n))])
    tau = rng.normal(0, 1e3, (6, n))
    p = np.tile(model.parameter_vector("p", vehicle.nominal_values())[:, None], (1, n))
    # Convert once: NumPy -> DM conversion of 3.9e6 numbers costs ~6 us per state by itself.
    args = [ca.DM(a) for a in (eta, nu, tau, p)]
    f(*args)
    best = min(_timed(lambda: f(*args)) for _ in range(5))
    best_np = min(_timed(lambda: f(eta, nu, tau, p)) for _ in range(3))
    print(f"  with NumPy inputs converted on each call: {best_np / n * 1e6:.2f} us per state")
    for entry in model.manifest["functions"]:
        print(f"  {entry['name']:<32} n_instructions {entry['n_instructions']:>6}")
    return best / n


def compile_units(bundle: str, scenario: str, runs: int = 3) -> dict:
    """Compile time and a run's wall time: the manifest's units against every unit at -O1."""
    import copy
    import json

    from auvrac.runtime.build import compile_library
    from auvrac.runtime.cache import package_generated_dir
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.simulate import simulate

    folder = package_generated_dir() / bundle
    shipped = json.loads((folder / "manifest.json").read_text())
    all_o1 = copy.deepcopy(shipped)
    for unit in all_o1["units"]:
        unit["flags"] = ["-O1"]
    figures = {}
    with tempfile.TemporaryDirectory() as root:
        for label, manifest in (("as shipped", shipped), ("all at -O1", all_o1)):
            cache = f"{root}/{label.replace(' ', '_')}"
            t = time.perf_counter()
            compile_library(folder, manifest, cache)  # the library's name is the bundle's: the runs load it
            compiled = time.perf_counter() - t
            walls = [simulate(load_scenario(scenario), cache=cache).stats["wall_time"] for _ in range(runs)]
            figures[label] = (compiled, statistics.median(walls))
    return figures


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    times = generate_from_empty_cache()
    print(f"auvrac generate nps-auv2 from an empty cache (fresh process, derivation included): "
          f"median {statistics.median(times):.2f} s, runs {', '.join(f'{t:.2f}' for t in times)}")
    per_eval = forward_dynamics_batch()
    print(f"forward dynamics in C, batch of 1e5 via map: {per_eval * 1e6:.3f} us per state")
    for bundle, scenario in (("bluerov2_heavy_theorem2_actuated", "bluerov2-saturated"),
                             ("nps_auv2_remark5_actuated", "case2-saturated"), ("nps_auv2_remark5", "case2")):
        for label, (compiled, wall) in compile_units(bundle, scenario).items():
            print(f"{bundle} {label}: compile {compiled:.1f} s (library and load check); "
                  f"{scenario} {wall * 1e3:.0f} ms (median of 3)")
