"""Benchmark: the full `auvrac reproduce`, in a fresh process, cold and warm.

    .venv/bin/python tests/benchmarks/bench_reproduce.py [--only paper]

Once with an empty cache (the committed sources are compiled, the three laws
are verified: both at once, on the cores), once warm (the libraries and the
certificates are in the cache). Targets (issue 13): <= 15 s cold, <= 8 s warm.
They were set when the study was the paper's part alone (16 runs, the verifier,
the along-run checks: 31 s and 23 s then); ``--only paper`` measures that part,
the default the whole study as it is now.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(cache: str, out: Path, only: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "auvrac", "reproduce", "--out", str(out), "--cache", cache, *only],
                   check=True, capture_output=True)
    return time.perf_counter() - t


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--only", help="parts of the study, as `auvrac reproduce --only`")
    args = parser.parse_args()
    only = ["--only", args.only] if args.only else []
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        cold = run(cache, Path(out) / "cold", only)
        warm = run(cache, Path(out) / "warm", only)
    print(f"auvrac reproduce {' '.join(only)}: {cold:.1f} s with an empty cache (compiles the committed sources "
          f"and verifies the laws), {warm:.1f} s warm")
