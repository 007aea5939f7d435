"""Benchmark: `auvrac verify` of the shipped controllers, each in a fresh process with an empty cache.

    .venv/bin/python tests/benchmarks/bench_verify.py

Targets (issue 10): the three laws <= 10 s, `--as-printed` <= 20 s, one `--file` law <= 5 s.
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

if __name__ == "__main__":
    for extra in ([], ["--as-printed"], ["--file", str(ROOT / "examples" / "sigma_modification.py")]):
        with tempfile.TemporaryDirectory() as cache:
            t = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "auvrac", "verify", *extra], capture_output=True, text=True,
                                  env={**os.environ, "AUVRAC_CACHE": cache})
            last = (proc.stdout.strip().splitlines() or [""])[-1]
            print(f"auvrac verify {' '.join(extra)}: {time.perf_counter() - t:.1f} s, exit {proc.returncode}; "
                  + last[:160])
