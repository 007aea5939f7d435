"""Benchmark: building the FMUs (`auvrac export --fmu`), in a fresh process each.

    .venv/bin/python tests/benchmarks/bench_fmu.py

Target (issue 34): the law FMU of nps-auv2 under Theorem 2 in <= 15 s. Measured with an empty
cache (the closed loop of the sampled-gain check is compiled first) and warm.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(args: list[str], cache: str) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "auvrac", "export", *args, "--cache", cache], check=True,
                   capture_output=True)
    return time.perf_counter() - t


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        law = ["nps-auv2", "--law", "theorem2", "--scenario", "case2", "--fmu"]
        cold = run([*law, str(Path(out) / "cold.fmu")], cache)
        warm = run([*law, str(Path(out) / "warm.fmu")], cache)
        plant = run(["nps-auv2", "--plant", "--fmu", str(Path(out) / "plant.fmu")], cache)
        size = (Path(out) / "warm.fmu").stat().st_size / 1e3
    print(f"law FMU, nps-auv2 Theorem 2: {cold:.1f} s with an empty cache, {warm:.1f} s warm ({size:.0f} kB); "
          f"plant FMU: {plant:.1f} s")
