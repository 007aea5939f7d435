"""Benchmark: `auvrac identify` on 120 s of REMUS 100's identification experiment, in a fresh process.

    .venv/bin/python tests/benchmarks/bench_identify.py

Target (issue 36): <= 10 s for 120 s of data. The log (examples/remus100-excite.toml with sensor
noise, tools/noisy_log.py) is made first and not timed.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "auvrac", "simulate", str(ROOT / "examples" / "remus100-excite.toml"),
                        "--out", tmp, "--no-figures"], check=True, capture_output=True)
        log = Path(tmp) / "log.csv"
        subprocess.run([sys.executable, str(ROOT / "tools" / "noisy_log.py"), str(Path(tmp) / "remus100-excite.nc"),
                        "--out", str(log)], check=True, capture_output=True)
        times = []
        for _ in range(3):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "auvrac", "identify", str(log), "--vehicle", "remus100", "--out",
                            str(Path(tmp) / "identified.toml")], check=True, capture_output=True)
            times.append(time.perf_counter() - t)
    print(f"auvrac identify, REMUS 100, 120 s at 50 Hz, 10 coefficients: {min(times):.1f}-{max(times):.1f} s "
          "(report, figure and the two replays included)")
