"""Benchmark: the full `auvrac reproduce`, in a fresh process, cold and warm.

    .venv/bin/python tests/benchmarks/bench_reproduce.py

Once with an empty cache (the committed sources are compiled, the three laws
are verified: both at once, on the cores), once warm (the libraries and the
certificates are in the cache). Targets (issue 13): <= 15 s cold, <= 8 s warm.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(cache: str, out: Path) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "auvrac", "reproduce", "--out", str(out), "--cache", cache],
                   check=True, capture_output=True)
    return time.perf_counter() - t


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        cold = run(cache, Path(out) / "cold")
        warm = run(cache, Path(out) / "warm")
    print(f"auvrac reproduce: {cold:.1f} s with an empty cache (compiles the committed sources and verifies "
          f"the laws), {warm:.1f} s warm")
