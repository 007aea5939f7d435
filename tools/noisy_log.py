"""A synthetic log for `auvrac identify`: an auvrac result with sensor noise added, as CSV.

    .venv/bin/python tools/noisy_log.py results/remus100-excite.nc --out results/remus100-excite.csv [--seed 1]

The noise is that of a small AUV's navigation filter (INS and DVL), as tests/test_identify.py
uses it: 2 cm and 0.1 deg on the pose, 1 cm/s and 0.05 deg/s on the velocities, white.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_identify import noisy_csv  # noqa: E402

if __name__ == "__main__":
    import auvrac

    parser = argparse.ArgumentParser()
    parser.add_argument("result")
    parser.add_argument("--out", required=True)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print(noisy_csv(auvrac.load_result(args.result), Path(args.out), args.seed))
