"""The compute-bound Dask settings: their environment form is what Dask reads back, and docs/campaigns.md shows it."""

import doctest
import json
import os
import re
import subprocess
import sys
from pathlib import Path

from auvrac.runtime import dask_settings
from auvrac.runtime.dask_settings import COMPUTE_BOUND, environment

README = Path(__file__).resolve().parents[1] / "docs" / "campaigns.md"


def test_examples_run():
    failures, tests = doctest.testmod(dask_settings)
    assert tests >= 1 and failures == 0


def test_dask_reads_the_environment_back_as_the_settings():
    env = {k: v for k, v in os.environ.items() if not k.startswith("DASK_")}
    env.update(line.split("=", 1) for line in environment())
    probe = ("import json, dask.config, distributed; "
             f"print(json.dumps({{k: dask.config.get(k) for k in {list(COMPUTE_BOUND)!r}}}))")
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == COMPUTE_BOUND


def test_the_readme_lists_the_same_variables():
    shown = re.findall(r"^\s*export (DASK_\S+)", README.read_text(), flags=re.M)
    assert shown == environment()
