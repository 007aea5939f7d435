"""Regenerate every committed bundle in generated/ from the current derive code, without compiling.

What ``auvrac generate --all --out generated --force`` does, minus the
compilation (the test session compiles into its own cache anyway) and on
every core: the mutation harnesses call it after each derive mutant, so that a
mutant is judged by the tests that use its code, not by the staleness tests.

    python tools/mutation/regenerate.py [--workers N]

Exit status 1, with the error on stderr, when a bundle cannot be derived.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def git(*argv: str) -> str:
    """``git argv...`` in the project's root; its standard output."""
    return subprocess.run(["git", *argv], cwd=ROOT, check=True, capture_output=True, text=True).stdout


def restore(*files: str) -> None:
    """``files`` and the whole of ``generated/`` back to HEAD (what a mutant or a regeneration changed)."""
    git("checkout", "HEAD", "--", *files, "generated")
    git("clean", "-fdq", "--", "generated")


def regenerate(env: dict) -> subprocess.CompletedProcess:
    """This script, in a subprocess (so the mutated derive code is imported afresh)."""
    return subprocess.run([sys.executable, str(Path(__file__))], cwd=ROOT, env=env, capture_output=True, text=True)


def _one(job: tuple) -> str:
    from auvrac.core.vehicle import load_vehicle
    from auvrac.derive.closed_loop import closed_loop_bundle
    from auvrac.derive.generate import generate
    from auvrac.derive.model_functions import model_bundle
    from auvrac.runtime.build import write_bundle
    from auvrac.runtime.cache import package_generated_dir

    name, law, actuated, sea = (*job, False)[:4]
    vehicle = load_vehicle(name)
    spec = model_bundle(vehicle) if law is None else closed_loop_bundle(vehicle, law, actuated, sea)
    code = generate(spec)
    write_bundle(package_generated_dir(), code.manifest, code.c_source, code.serialized)
    return code.name


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    from auvrac.app.pipeline import shipped_closed_loops
    from auvrac.core.vehicle import shipped_vehicles

    jobs = [(name, None, False) for name in shipped_vehicles()] + list(shipped_closed_loops())
    # the slowest (closed loops) first
    jobs.sort(key=lambda j: j[1] is None)
    try:
        with ProcessPoolExecutor(args.workers) as pool:
            for name in pool.map(_one, jobs):
                print(name, flush=True)
    except Exception as exc:  # a mutant that breaks the derivation: reported, the harness counts it killed
        print(f"regeneration failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
