"""What the result files and the figure set cost beyond a run: Case II (100 s, 2001 outputs).

    .venv/bin/python tests/benchmarks/bench_results.py [--repeat 3]

Prints the time to write the files (NAME.nc, .npz, .json, .csv), to draw the six figures
on two processes, and to load the run back, each the best of the repeats.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    from auvrac.runtime.result_files import load_result
    from auvrac.runtime.run_figures import run_figures
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.simulate import simulate

    r = simulate(load_scenario("case2"))
    r.compute_all()
    best = {"save": float("inf"), "figures": float("inf"), "load": float("inf")}
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            paths = r.save(folder, overwrite=True)
            best["save"] = min(best["save"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_figures(r, folder, "case2")
            best["figures"] = min(best["figures"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            load_result(paths["nc"])
            best["load"] = min(best["load"], time.perf_counter() - t0)
        sizes = {k: Path(p).stat().st_size for k, p in paths.items()}
    for name, seconds in best.items():
        print(f"{name:8s} {seconds:6.2f} s")
    print("sizes: " + ", ".join(f"{k} {v / 1e6:.2f} MB" for k, v in sizes.items()))


if __name__ == "__main__":
    main()
