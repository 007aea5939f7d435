"""The command line under random input (hypothesis): random argument vectors, and random
edits of the shipped scenario, vehicle and campaign files, never end in a traceback or an
internal error (exit 70). Whatever they are, the answer is 0, 1 (a check or run failed) or
2 (bad input, named), in one message.

Heavy valid work is kept small by the vocabulary (few verifier points, two-run campaigns,
the session's compiled case2), not by leaving anything out of what is checked.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from fault_tools import exit_status
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvrac.core.vehicle import vehicle_path
from auvrac.runtime.campaign_file import campaign_path
from auvrac.runtime.scenario import scenario_path

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]

HOSTILE_VALUES = ["nan", "inf", "-inf", "-1", "0", "-0.0", "1e300", "1e-300", "2", '"x"', '""', "[]", "{}", "true",
                  "[1, 2]", "[nan, 1, 2, 3, 4, 5]", '"../../etc/passwd"', '"' + "n" * 300 + '"', "{a = 1}",
                  "[[1]]", "0x10", "1979-05-27", '"\\u0000"']
HOSTILE_WORDS = ["", "-", "--", ".", "..", "/", "./x", "x.toml", "nonexistent", "\u00e9\u00e8", " ", "-1", "nan",
                 "1e400", "0", "9" * 40, "a" * 300, "--out", "case2-montecarlo", "remus100", "theorem1"]

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _check(capsys, argv: list[str]) -> None:
    code = exit_status(argv)
    err = capsys.readouterr().err
    assert code in (0, 1, 2), (argv, code, err[-3000:])
    assert "Traceback" not in err and "internal error" not in err, (argv, err[-3000:])


# -- random argument vectors --------------------------------------------------------------------

OPTIONS = {
    "check": {"--points": ["5", "0", "-3", "1e9", "x"], "--seed": ["1", "-1", "x"], "--list": None},
    "simulate": {"--controller-rate": ["100", "0", "-5", "nan", "1e12"], "--precision": ["float", "double", "x"],
                 "--exported": HOSTILE_WORDS, "--overwrite": None},
    "verify": {"--controller": ["theorem1", "remark5", "x", ""], "--points": ["30", "0", "-1", "x", "1e3"],
               "--seed": ["3", "x"], "--as-printed": None, "--file": HOSTILE_WORDS, "--json": HOSTILE_WORDS,
               "--overwrite": None, "--runs": None},
    "export": {"--law": ["remark5", "theorem1", "x", "remark5-floor"], "--rate": ["50", "0", "-1", "nan", "1e9"],
               "--name": ["pkg", "main", "_", "1x", "int", "a" * 300], "--check": HOSTILE_WORDS,
               "--overwrite": None, "--update": ["ab2", "euler", "x"]},
    "campaign": {"--workers": ["1", "0", "-2", "100000", "x"], "--summary": HOSTILE_WORDS, "--resume": None,
                 "--connect-timeout": ["0.5", "-1", "nan"], "--scheduler": ["tcp://", "tcp://127.0.0.1:1", "x:y:z"],
                 "--keep-trajectories": ["1", "-1", "x"], "--no-lyapunov": None},
    "generate": {"--force": None, "--all": None},
}
POSITIONAL = {"check": ["remus100", *HOSTILE_WORDS], "simulate": ["case2", *HOSTILE_WORDS],
              "verify": [], "export": ["nps-auv2", *HOSTILE_WORDS], "campaign": HOSTILE_WORDS,
              "generate": [w for w in HOSTILE_WORDS if w != "remus100"]}


@st.composite
def argument_vectors(draw) -> list[str]:
    command = draw(st.sampled_from(sorted(OPTIONS)))
    argv = [command]
    if POSITIONAL[command] and draw(st.booleans()):
        argv.append(draw(st.sampled_from(POSITIONAL[command])))
    for option in draw(st.lists(st.sampled_from(sorted(OPTIONS[command])), max_size=3, unique=True)):
        values = OPTIONS[command][option]
        argv += [option] if values is None else [option, draw(st.sampled_from(values))]
    return argv


@SETTINGS
@given(argv=argument_vectors())
def test_random_argument_vectors_never_give_a_traceback(capsys, tmp_path_factory, cache_dir, argv):
    out = tmp_path_factory.mktemp("argv")
    if argv[0] in ("simulate", "export", "campaign", "generate") and "--out" not in argv:
        argv = [*argv, "--out", str(out / "o")]
    if argv[0] == "verify" and "--points" not in argv:
        argv = [*argv, "--points", "30"]
    if argv[0] == "generate" and "--all" in argv:
        argv.remove("--all")                     # all vehicles from scratch: minutes, and nothing new to learn
    if argv[0] not in ("verify", "check"):
        argv = [*argv, "--cache", str(cache_dir)]
    _check(capsys, argv)


# -- random edits of the shipped files ------------------------------------------------------

ASSIGNMENT = re.compile(r"^([A-Za-z_\"][^=\n]*?) = (.+)$", re.MULTILINE)


@st.composite
def edited_text(draw, text: str, keep: tuple[str, ...] = ()) -> str:
    """``text`` with a few of its ``key = value`` lines given hostile values, removed or doubled,
    a table header broken, or the file cut short."""
    lines = [m for m in ASSIGNMENT.finditer(text) if m.group(1).strip() not in keep]
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["value", "value", "remove", "double", "header", "cut"]))
        if kind == "cut":
            return text[:draw(st.integers(0, len(text)))]
        if kind == "header":
            text = text.replace("[", draw(st.sampled_from(["[[", "[ ", "[x."])), 1)
            continue
        match = draw(st.sampled_from(lines))
        line = match.group(0)
        new = {"value": f"{match.group(1)} = {draw(st.sampled_from(HOSTILE_VALUES))}", "remove": "",
               "double": f"{line}\n{line}"}[kind]
        text = text.replace(line, new, 1)
    return text


SCENARIO = Path(scenario_path("case2")).read_text()
VEHICLE = Path(vehicle_path("remus100")).read_text()
CAMPAIGN = re.sub(r"^runs = \d+", "runs = 2", Path(campaign_path("case2-montecarlo")).read_text(), flags=re.M)


@SETTINGS
@given(text=edited_text(SCENARIO, keep=("vehicle", "law", "duration", "output_step")))
def test_edited_scenarios_never_give_a_traceback(capsys, tmp_path_factory, cache_dir, text):
    folder = tmp_path_factory.mktemp("scenario")
    path = folder / "case2.toml"
    path.write_text(text)
    _check(capsys, ["simulate", str(path), "--out", str(folder / "o"), "--cache", str(cache_dir)])


@settings(SETTINGS, max_examples=20)
@given(text=edited_text(VEHICLE))
def test_edited_vehicles_never_give_a_traceback(capsys, tmp_path_factory, text):
    folder = tmp_path_factory.mktemp("vehicle")
    path = folder / "remus100.toml"
    path.write_text(text)
    _check(capsys, ["check", str(path), "--points", "3"])


@settings(SETTINGS, max_examples=25)
@given(text=edited_text(CAMPAIGN, keep=("runs", "base")))
def test_edited_campaigns_never_give_a_traceback(capsys, tmp_path_factory, cache_dir, text):
    folder = tmp_path_factory.mktemp("campaign")
    path = folder / "c.toml"
    path.write_text(text)
    _check(capsys, ["campaign", str(path), "--out", str(folder / "o"), "--workers", "1", "--cache", str(cache_dir)])
