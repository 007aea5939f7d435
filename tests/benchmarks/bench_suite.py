"""Benchmark: the whole test suite as `.ci/run` runs it, with its slowest tests.

    .venv/bin/python tests/benchmarks/bench_suite.py

Target (issue 13): <= 3 minutes on a 2-core machine.
"""

import subprocess
import sys
import time
from pathlib import Path

if __name__ == "__main__":
    root = Path(__file__).resolve().parents[2]
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "2", "--dist", "loadgroup", "-p",
                           "no:cacheprovider", "--durations=15"], cwd=root, capture_output=True, text=True)
    seconds = time.perf_counter() - t
    lines = proc.stdout.splitlines()
    start = next((i for i, s in enumerate(lines) if "slowest" in s), len(lines))
    print("\n".join(lines[start:start + 17]))
    print(lines[-1] if lines else proc.stderr[-2000:])
    print(f"test suite: {seconds:.0f} s wall ({seconds / 60:.1f} min), exit {proc.returncode}")
