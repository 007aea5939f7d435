"""The Dask worker's malloc thresholds (runtime/malloc.py), each case in a fresh interpreter (the tuning is once per
process)."""

import json
import os
import platform
import subprocess
import sys

import pytest

PROBE = ("import json; from auvrac.runtime.malloc import relax_trimming; "
         "print(json.dumps([relax_trimming(), relax_trimming()]))")


def _probe(env: dict) -> list:
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt thresholds are glibc's")
def test_a_fixed_trim_threshold_is_raised_once():
    from auvrac.runtime.malloc import MMAP_THRESHOLD, TRIM_THRESHOLD

    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    first, second = _probe(env)
    assert first == {"M_MMAP_THRESHOLD": MMAP_THRESHOLD, "M_TRIM_THRESHOLD": TRIM_THRESHOLD}
    assert second == first                        # the second call reports, it does not set again
    assert MMAP_THRESHOLD > 65536 and TRIM_THRESHOLD == 2 * MMAP_THRESHOLD


def test_without_the_variable_nothing_changes():
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    assert _probe(env) == [None, None]
