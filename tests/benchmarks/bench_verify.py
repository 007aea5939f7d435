"""Benchmark: `auvrac verify` of all shipped controllers (target <= 60 s), fresh process.

    .venv/bin/python tests/benchmarks/bench_verify.py
"""

import subprocess
import sys
import time

if __name__ == "__main__":
    for extra in ([], ["--as-printed"]):
        t = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "auvrac.cli", "verify", *extra], capture_output=True, text=True)
        print(f"auvrac verify {' '.join(extra)}: {time.perf_counter() - t:.1f} s, exit {proc.returncode}; "
              + proc.stdout.strip().splitlines()[-1][:160])
