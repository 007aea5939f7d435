"""Benchmark: the full `auvrac reproduce` (target <= 60 s), in a fresh process.

    .venv/bin/python tests/benchmarks/bench_reproduce.py

Once with an empty cache (the committed sources are compiled), once warm.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time


def run(cache: str, out: str) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "auvrac.cli", "reproduce", "--out", out, "--cache", cache],
                   check=True, capture_output=True)
    return time.perf_counter() - t


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        cold = run(cache, out)
        warm = run(cache, out)
    print(f"auvrac reproduce: {cold:.1f} s with an empty cache (compiles the committed sources), "
          f"{warm:.1f} s warm")
