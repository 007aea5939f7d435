"""Apply the named mutants of ``named.toml`` one at a time and check that the suite kills each.

Usage (from the project's root, in the project's venv)::

    python tools/mutation/named.py                  # every mutant, its killing tests only
    python tools/mutation/named.py --only damping-doubled --full
    python tools/mutation/named.py --report docs/mutation-named.md

For each mutant the harness

1. replaces ``old`` by ``new`` in ``file`` (``old`` must occur exactly once);
2. when ``regenerate`` is set, regenerates every committed bundle
   (``regenerate.py``: what ``auvrac generate --all --out generated --force``
   does, without compiling), so that the staleness tests cannot be what kills
   a derive mutant;
3. runs pytest on the mutant's ``killed_by`` tests (``--full``: the whole suite);
4. restores the file and ``generated/`` from git, whatever happened.

A mutant is *killed* when pytest fails. Before the first mutant the killing
tests are run on the unmutated tree and must pass. The mutated files and
``generated/`` must be unmodified in git before a run: the harness restores
them with ``git checkout``. If a run is interrupted hard, the next run
restores the file named in ``.mutation-active.json`` first.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

from regenerate import ROOT, git, regenerate, restore  # this folder: shared steps of the harnesses

CATALOGUE = Path(__file__).with_name("named.toml")
MARKER = ROOT / ".mutation-active.json"
PYTEST = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-n", "2", "--dist", "loadgroup"]


@dataclass(frozen=True)
class Mutant:
    id: str
    bug: str
    file: str
    old: str
    new: str
    regenerate: bool
    killed_by: tuple[str, ...]


@dataclass(frozen=True)
class Outcome:
    mutant: Mutant
    killed: bool
    seconds: float
    detail: str


def load(path: Path = CATALOGUE) -> list[Mutant]:
    """The catalogue, each ``old`` checked to occur exactly once in its file."""
    with open(path, "rb") as fh:
        entries = tomllib.load(fh)["mutant"]
    mutants = []
    for e in entries:
        m = Mutant(e["id"], e["bug"], e["file"], e["old"], e["new"], bool(e["regenerate"]), tuple(e["killed_by"]))
        count = (ROOT / m.file).read_text().count(m.old)
        if count != 1:
            raise ValueError(f"mutant {m.id}: `old` occurs {count} times in {m.file} (must be once); "
                             "update named.toml to the current source")
        mutants.append(m)
    ids = [m.id for m in mutants]
    if len(set(ids)) != len(ids):
        raise ValueError("duplicate mutant ids in named.toml")
    return mutants


def _restore(files: list[str]) -> None:
    restore(*files)
    MARKER.unlink(missing_ok=True)


def _recover() -> None:
    if MARKER.exists():
        files = json.loads(MARKER.read_text())["files"]
        print(f"restoring {files} and generated/ after an interrupted run", file=sys.stderr)
        _restore(files)


def _pytest(tests: tuple[str, ...], env: dict[str, str], timeout_s: float) -> tuple[int, str]:
    try:
        proc = subprocess.run([*PYTEST, *tests], cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return -1, f"timed out after {timeout_s:.0f} s"
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.M)
    tail = proc.stdout.strip().splitlines()[-1:] or [""]
    return proc.returncode, ", ".join(failed[:3]) or tail[0]


def run(mutants: list[Mutant], full: bool, timeout_s: float, cache: Path) -> list[Outcome]:
    """Apply, test and restore each mutant; the unmutated baseline first."""
    env = {**os.environ, "AUVRAC_CACHE": str(cache), "AUVRAC_TEST_CACHE": str(cache / "tests"),
           "PYTHONHASHSEED": "0"}
    files = sorted({m.file for m in mutants})
    dirty = git("status", "--porcelain", "--", *files, "generated").strip()
    if dirty:
        raise RuntimeError(f"uncommitted changes in the files to mutate:\n{dirty}\ncommit or stash them first")
    selection = tuple(dict.fromkeys(t for m in mutants for t in m.killed_by)) if not full else ()
    code, detail = _pytest(selection, env, timeout_s)
    if code != 0:
        raise RuntimeError(f"the killing tests fail on the unmutated tree ({detail}); fix that first")
    outcomes = []
    for m in mutants:
        start = time.perf_counter()
        path = ROOT / m.file
        MARKER.write_text(json.dumps({"files": [m.file], "mutant": m.id}))
        try:
            path.write_text(path.read_text().replace(m.old, m.new, 1))
            if m.regenerate:
                gen = regenerate(env)
                if gen.returncode != 0:
                    outcomes.append(Outcome(m, True, time.perf_counter() - start,
                                            "regeneration failed: " + (gen.stderr.strip().splitlines() or [""])[-1]))
                    continue
            code, detail = _pytest(() if full else m.killed_by, env, timeout_s)
            outcomes.append(Outcome(m, code != 0, time.perf_counter() - start, detail))
        finally:
            _restore([m.file])
        o = outcomes[-1]
        print(f"{'killed  ' if o.killed else 'SURVIVED'} {m.id:34s} {o.seconds:6.1f} s  {o.detail}", flush=True)
    return outcomes


def report(outcomes: list[Outcome]) -> str:
    """A Markdown table of the outcomes."""
    killed = sum(o.killed for o in outcomes)
    lines = [f"{killed} of {len(outcomes)} named mutants killed.", "",
             "| mutant | bug | killed by | outcome |", "|---|---|---|---|"]
    for o in outcomes:
        lines.append(f"| `{o.mutant.id}` | {o.mutant.bug} | {', '.join(f'`{t}`' for t in o.mutant.killed_by)} "
                     f"| {'killed: ' + o.detail if o.killed else 'SURVIVED'} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="+", metavar="ID", help="run these mutants only")
    parser.add_argument("--full", action="store_true", help="run the whole suite per mutant, not its killing tests")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per pytest run (default 1800)")
    parser.add_argument("--cache", type=Path, default=ROOT / ".mutation-cache",
                        help="AUVRAC_CACHE for the runs (default .mutation-cache)")
    parser.add_argument("--report", type=Path, help="write a Markdown table of the outcomes here")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    _recover()
    mutants = load()
    if args.only:
        unknown = set(args.only) - {m.id for m in mutants}
        if unknown:
            parser.error(f"unknown mutant ids {sorted(unknown)}; see --list")
        mutants = [m for m in mutants if m.id in args.only]
    if args.list:
        for m in mutants:
            print(f"{m.id:34s} {m.file:28s} {m.bug}")
        return 0
    outcomes = run(mutants, args.full, args.timeout, args.cache)
    text = report(outcomes)
    if args.report:
        args.report.write_text(text)
    print(text)
    return 0 if all(o.killed for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
