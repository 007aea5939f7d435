"""Benchmark: a new vehicle as a new user meets it (run on demand, not in the test suite).

    .venv/bin/python tests/benchmarks/bench_new_vehicle.py [--runs 3]

A copy of nps-auv2 under another name (so nothing is cached or shipped for it) and a copy
of Case II that uses it, then, each in a fresh process with an empty ``AUVRAC_CACHE``:
``auvrac check``, ``auvrac generate``, the first ``auvrac simulate`` (target: the three
<= 15 s in all); then a structural edit (a damping coefficient added, K_vv) and ``simulate`` again
(target <= 10 s).
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _files(folder: Path) -> tuple[Path, Path]:
    vehicle = folder / "my-auv.toml"
    text = (ROOT / "auvrac" / "vehicles" / "nps-auv2.toml").read_text()
    vehicle.write_text(re.sub(r'^name = "nps-auv2"', 'name = "my-auv"', text, count=1, flags=re.M))
    scenario = folder / "my-case2.toml"
    text = (ROOT / "runtime" / "scenarios" / "case2.toml").read_text()
    text = re.sub(r'^name = "case2"', 'name = "my-case2"', text, count=1, flags=re.M)
    scenario.write_text(re.sub(r'^vehicle = "nps-auv2"', f'vehicle = "{vehicle}"', text, count=1, flags=re.M))
    return vehicle, scenario


def _timed(args: list[str], env: dict, cwd: Path) -> float:
    t = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "auvrac.app.cli", *args], capture_output=True, text=True,
                          env=env, cwd=cwd)
    if done.returncode:
        raise RuntimeError(f"auvrac {' '.join(args)} failed:\n{done.stderr}")
    return time.perf_counter() - t


def one_run() -> dict:
    import os

    with tempfile.TemporaryDirectory() as root:
        folder = Path(root)
        vehicle, scenario = _files(folder)
        env = {**os.environ, "AUVRAC_CACHE": str(folder / "cache")}
        out = {"check": _timed(["check", str(vehicle)], env, folder),
               "generate": _timed(["generate", str(vehicle)], env, folder),
               "simulate": _timed(["simulate", str(scenario), "--out", str(folder / "results")], env, folder)}
        text = vehicle.read_text()
        edited = re.sub(r'^("X_u\|u\|"\s*=.*)$', r"\1\nK_vv = -1.0e-3", text, count=1, flags=re.M)
        if edited == text:
            raise RuntimeError("bench_new_vehicle: nps-auv2.toml has no X_u|u| line to add K_vv beside")
        vehicle.write_text(edited)
        edited_out = str(folder / "results-edited")
        out["edit, simulate"] = _timed(["simulate", str(scenario), "--out", edited_out], env, folder)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    runs = [one_run() for _ in range(parser.parse_args().runs)]
    for key in runs[0]:
        values = [r[key] for r in runs]
        print(f"{key:<16} median {statistics.median(values):6.2f} s   runs {', '.join(f'{v:.2f}' for v in values)}")
    totals = [r["check"] + r["generate"] + r["simulate"] for r in runs]
    print(f"{'new vehicle':<16} median {statistics.median(totals):6.2f} s   (check + generate + simulate; target 15 s)")


if __name__ == "__main__":
    main()
