"""A sampled mutation score over derive/, runtime/ and auvrac/, with cosmic-ray.

Usage (from the project's root, with the ``mutation`` extra installed)::

    python tools/mutation/sample.py --sample 120 --seed 1 --report docs/mutation-sample.md

Every mutant cosmic-ray can make of the library is enumerated (``cosmic-ray
init``); a seeded random sample of them is run, which estimates the score of
the whole population with a stated confidence interval at a fraction of its
cost (the whole population is several thousand mutants, and the suite takes
minutes). For each sampled mutant:

1. cosmic-ray applies it to the file on disk (and restores the file after);
2. when the mutated file feeds the generated code (derive/ and auvrac/core/:
   :data:`GENERATING`), the committed sources are regenerated first, so that
   the staleness tests cannot be what kills it, and restored from git after;
3. only the tests that execute the mutated lines run (a coverage map with
   per-test contexts, made once by ``pytest --cov-context=test``), fastest
   first, up to ``--budget`` seconds of their measured time, stopping at the
   first failure; for a mutant of :data:`GENERATING`, the end-to-end tests of
   :data:`END_TO_END` too (they run its generated code without executing its
   lines).

A mutant no test executes, or none within the budget kills, counts as
surviving: the estimate errs low. The report lists the survivors with
their diffs; docs/mutation.md gives the reading of each (a missing test, or
why the mutant is equivalent).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

from regenerate import ROOT, git, regenerate, restore  # this folder: shared steps of the harnesses

PACKAGES = ("derive", "runtime", "auvrac")
#: Operators left out of the population: they change only formatting-level
#: constructs of no meaning here (bit shifts and bitwise ops on floats, which
#: raise at once, and number replacements inside docstrings cannot happen).
EXCLUDED_OPERATORS = (r"core/ReplaceBinaryOperator_.*_(RShift|LShift|BitOr|BitAnd|BitXor)",
                      r"core/ReplaceBinaryOperator_(RShift|LShift|BitOr|BitAnd|BitXor)_.*")


#: Tests that run the regenerated closed loops against independent references: added to the
#: selection of every mutant of GENERATING, whose generated code they run without
#: executing its lines (so the coverage map cannot know them).
#: The packages whose code feeds the generated sources (auvrac/app/ and runtime/ do not).
GENERATING = ("derive/", "auvrac/core/")
END_TO_END = ("tests/test_reference_loop.py", "tests/test_regression.py")


def _cache(args) -> Path:
    path = Path(args.cache).resolve()
    path.mkdir(parents=True, exist_ok=True)
    return path


def init_session(cache: Path) -> Path:
    """``cosmic-ray init`` over the three packages; returns the session file."""
    config = cache / "cosmic-ray.toml"
    excluded = [str(p.relative_to(ROOT)) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                if "vehicles" in p.parts or p.name == "__main__.py"]
    config.write_text(
        "[cosmic-ray]\n"
        f"module-path = {json.dumps(list(PACKAGES))}\n"
        f"excluded-modules = {json.dumps(excluded)}\n"
        "timeout = 1800.0\n"
        'test-command = "python -m pytest -x -q"\n'
        "[cosmic-ray.distributor]\nname = \"local\"\n")
    session = cache / "session.sqlite"
    session.unlink(missing_ok=True)
    subprocess.run([str(Path(sys.executable).with_name("cosmic-ray")), "init", str(config), str(session)], cwd=ROOT,
                   check=True)
    return session


def coverage_map(cache: Path, remap: bool) -> tuple[dict[str, dict[int, set[str]]], dict[str, float]]:
    """Lines -> the tests that execute them, and each test's duration (s)."""
    data, junit = cache / "coverage.json", cache / "junit.xml"
    if remap or not data.exists():
        rc = cache / "coverage.rc"
        rc.write_text("[run]\nbranch = false\n[json]\nshow_contexts = true\n")
        cmd = [sys.executable, "-m", "pytest", "-q", "-n", "2", "--dist", "loadgroup", "-p", "no:cacheprovider",
               *[f"--cov={ROOT / p}" for p in PACKAGES], f"--cov-config={rc}", "--cov-context=test",
               f"--cov-report=json:{data}", f"--junitxml={junit}"]
        subprocess.run(cmd, cwd=ROOT, check=True)
    files = json.loads(data.read_text())["files"]
    lines: dict[str, dict[int, set[str]]] = {}
    for name, entry in files.items():
        rel = str(Path(name).resolve().relative_to(ROOT)) if Path(name).is_absolute() else name
        # "" is the empty context: the line ran at import time, outside any test
        lines[rel] = {int(k): {c.split("|")[0] for c in v} for k, v in entry.get("contexts", {}).items()}
    durations: dict[str, float] = {}
    for case in ET.parse(junit).getroot().iter("testcase"):
        path = case.get("classname", "").replace(".", "/")
        durations[f"{path}.py::{case.get('name')}"] = float(case.get("time", 0.0))
    return lines, durations


def _work_items(session: Path) -> list:
    from cosmic_ray.work_db import WorkDB, use_db

    with use_db(str(session), WorkDB.Mode.open) as db:
        items = [w for w in db.work_items]
    return sorted(items, key=lambda w: (str(w.mutations[0].module_path), w.mutations[0].operator_name,
                                        w.mutations[0].occurrence))


def _excluded(operator: str) -> bool:
    import re

    return any(re.fullmatch(p, operator) for p in EXCLUDED_OPERATORS)


def _select(covering: list[str], durations: dict[str, float], budget: float) -> list[str]:
    """The covering tests to run: fastest first, up to ``budget`` s of test time (at least one)."""
    tests, spent = [], 0.0
    for test in covering:
        if test in END_TO_END:
            tests.append(test)
            continue
        if tests and spent + durations.get(test, 1.0) > budget:
            break
        tests.append(test)
        spent += durations.get(test, 1.0)
    return tests


def run_sample(args) -> dict:
    """Initialise, map, sample and run; returns the report's data."""
    from cosmic_ray.mutating import mutate_and_test

    cache = _cache(args)
    dirty = git("status", "--porcelain", "--", *PACKAGES, "generated").strip()
    if dirty:
        raise SystemExit(f"uncommitted changes in the library:\n{dirty}\ncommit or stash them first")
    session = init_session(cache)
    wanted = tuple(f"{p.strip().rstrip('/')}/" for p in args.packages.split(","))
    population = [w for w in _work_items(session) if not _excluded(w.mutations[0].operator_name)
                  and str(Path(w.mutations[0].module_path)).startswith(wanted)]
    lines, durations = coverage_map(cache, args.remap)
    sample = random.Random(args.seed).sample(population, min(args.sample, len(population)))
    rows = []
    for k, item in enumerate(sample):
        m = item.mutations[0]
        module = str(Path(m.module_path))
        covered = set()
        for line in range(m.start_pos[0], m.end_pos[0] + 1):
            covered |= lines.get(module, {}).get(line, set())
        imported = "" in covered
        covered.discard("")
        if not covered and imported:
            # run at import only (a decorator, a constant, a class body): every test of the module
            covered = set().union(*lines.get(module, {}).values()) - {""}
        covering = sorted(covered, key=lambda t: durations.get(t, 1.0))
        if module.startswith(GENERATING):
            # the code it generates is run by tests that never execute its lines: the physics end to end
            covering = [t for t in END_TO_END if t not in covering] + covering
        tests = _select(covering, durations, args.budget)
        start = time.perf_counter()
        if not tests:
            outcome, diff, output = "survived", "", "no test executes this line"
        else:
            selection = cache / "selection.txt"
            selection.write_text("\n".join(tests) + "\n")
            regen = module.startswith(GENERATING)
            command = " ".join([sys.executable, str(Path(__file__).resolve()), "_test", str(selection),
                                "--regenerate" if regen else "", "--cache", str(cache)])
            try:
                result = mutate_and_test([m], command, args.timeout)
            finally:
                restore()
            if result.test_outcome is None:
                continue                      # no mutation possible at this occurrence
            outcome = "killed" if result.is_killed else "survived"
            diff, output = result.diff or "", (result.output or "")[-400:]
        rows.append({"module": module, "operator": m.operator_name, "occurrence": m.occurrence,
                     "line": m.start_pos[0], "tests": len(tests), "covering": len(covering), "outcome": outcome,
                     "seconds": round(time.perf_counter() - start, 1), "diff": diff, "output": output})
        print(f"[{k + 1}/{len(sample)}] {outcome:8s} {module}:{m.start_pos[0]} {m.operator_name} "
              f"({len(tests)} of {len(covering)} covering tests, {rows[-1]['seconds']} s)", flush=True)
        if args.json:                     # after every mutant: an interrupted sample keeps what it measured
            _write_json(args.json, _data(population, args.seed, rows))
    return _data(population, args.seed, rows)


def _data(population: list, seed: int, rows: list[dict]) -> dict:
    return {"population": len(population), "seed": seed, "rows": rows,
            "modules": sorted({str(Path(w.mutations[0].module_path)) for w in population})}


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    tmp.replace(path)


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n (95 % for z = 1.96)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def markdown(data: dict) -> str:
    """The report: score with its interval, per package, and every survivor's diff."""
    rows = data["rows"]
    n, k = len(rows), sum(r["outcome"] == "killed" for r in rows)
    lo, hi = wilson(k, n)
    out = ["# Sampled mutation score\n",
           f"{k} of {n} sampled mutants killed: **{100 * k / max(n, 1):.1f} %** "
           f"(95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %), sampled with seed {data['seed']} "
           f"from a population of {data['population']} cosmic-ray mutants over derive/, runtime/ and auvrac/.\n",
           "| package | sampled | killed | score |", "|---|---|---|---|"]
    per = defaultdict(lambda: [0, 0])
    for r in rows:
        per[r["module"].split("/")[0]][0] += 1
        per[r["module"].split("/")[0]][1] += r["outcome"] == "killed"
    for pkg, (s, kk) in sorted(per.items()):
        out.append(f"| {pkg}/ | {s} | {kk} | {100 * kk / s:.0f} % |")
    out.append("\n## Survivors\n")
    for r in rows:
        if r["outcome"] != "killed":
            out.append(f"### {r['module']}:{r['line']} ({r['operator']}, {r['tests']} of the {r['covering']} "
                       "covering tests run)\n")
            out.append("```diff\n" + (r["diff"].strip() or r["output"]) + "\n```\n")
    return "\n".join(out) + "\n"


def _test(args) -> int:
    """The test command of one mutant: regenerate when asked, then the selected tests."""
    import os

    env = {**os.environ, "AUVRAC_CACHE": str(Path(args.cache) / "auvrac"),
           "AUVRAC_TEST_CACHE": str(Path(args.cache) / "auvrac-tests")}
    if args.regenerate:
        gen = regenerate(env)
        if gen.returncode != 0:
            print(gen.stderr[-2000:])
            return 1
    tests = Path(args.selection).read_text().split()
    xdist = ["-n", "2", "--dist", "loadgroup"] if len(tests) > 8 else ["-p", "no:xdist"]
    return subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *xdist, *tests],
                          cwd=ROOT, env=env).returncode


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command")
    t = sub.add_parser("_test", help="(internal) the test command of one mutant")
    t.add_argument("selection")
    t.add_argument("--regenerate", action="store_true")
    t.add_argument("--cache", default=str(ROOT / ".mutation-cache"))
    parser.add_argument("--sample", type=int, default=120, help="mutants to run (default 120)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the sample (default 1)")
    parser.add_argument("--packages", default=",".join(PACKAGES),
                        help="sample mutants of these packages only, comma-separated (default: all three)")
    parser.add_argument("--budget", type=float, default=120.0,
                        help="seconds of (measured) test time per mutant, fastest tests first (default 120); "
                             "a mutant no test in the budget kills counts as surviving")
    parser.add_argument("--timeout", type=float, default=1200.0, help="seconds per mutant (default 1200)")
    parser.add_argument("--cache", default=str(ROOT / ".mutation-cache"), help="work directory")
    parser.add_argument("--remap", action="store_true", help="rebuild the coverage map")
    parser.add_argument("--report", type=Path, help="write the Markdown report here")
    parser.add_argument("--json", type=Path, help="write the rows as JSON here")
    args = parser.parse_args()
    if args.command == "_test":
        return _test(args)
    data = run_sample(args)
    if args.json:
        _write_json(args.json, data)
    text = markdown(data)
    if args.report:
        args.report.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
