"""Benchmarks of code generation (run on demand, not in the test suite).

    .venv/bin/python tests/benchmarks/bench_codegen.py

- `auvrac generate nps-auv2` from an empty cache, derivation included
  (target <= 10 s, aim < 5 s), in a fresh process each time;
- each generated function's instruction count;
- one forward-dynamics evaluation in C over a batch of 1e5 states
  (Function.map, so Python call overhead is excluded; target <= 2 us);
- the translation units (derive/generate.py UNITS): the BlueROV2 Heavy thruster
  loop and Case II's compiled as auvrac builds them (jacF and the rest at once)
  against the same units one after the other.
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
            subprocess.run([sys.executable, "-m", "auvrac.app.cli", "generate", "nps-auv2", "--force",
                            "--cache", cache, "--out", out], check=True, capture_output=True)
            times.append(time.perf_counter() - t)
    return times


def forward_dynamics_batch(n: int = 100_000) -> float:
    from auvrac.app.pipeline import ensure_model
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.loader import load_model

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


def compile_units(bundle: str) -> dict:
    """A shipped bundle's compile: its units at once (as auvrac builds it), and one after the other."""
    import json
    import subprocess

    from auvrac.runtime.build import _unit_command, compile_library, find_compiler
    from auvrac.runtime.cache import package_generated_dir

    folder = package_generated_dir() / bundle
    manifest = json.loads((folder / "manifest.json").read_text())
    cc, source = find_compiler(), folder / manifest["c_source"]
    with tempfile.TemporaryDirectory() as root:
        t = time.perf_counter()
        compile_library(folder, manifest, root)
        together = time.perf_counter() - t
        units = []
        for k, unit in enumerate(manifest["units"]):
            t = time.perf_counter()
            subprocess.run(_unit_command(cc, source, manifest, unit, f"{root}/{k}.o"), check=True)
            units.append(time.perf_counter() - t)
    return {"at once (library and load check)": together, "units one after the other": sum(units),
            "each unit": units}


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
    for bundle in ("bluerov2_heavy_theorem2_actuated", "nps_auv2_remark5"):
        figures = compile_units(bundle)
        print(f"{bundle}: " + "; ".join(f"{k} {v:.1f} s" if isinstance(v, float)
                                        else f"{k} {', '.join(f'{x:.1f}' for x in v)} s" for k, v in figures.items()))
