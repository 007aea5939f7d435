"""Hostile input: every argument, file and folder a user can give is checked before any work,
and refused with exit 2, one message naming it (shortened) and no traceback; a law file's
code, whatever it does, never passes for a certificate; nothing of the user's is overwritten.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fault_tools import ROOT, cli, digest, exit_status

from auvrac.app.cli import main
from auvrac.core.vehicle import vehicle_path

pytestmark = pytest.mark.xdist_group("compiled-loops")

LONG = "x" * 100_000
FOLDER_NAME_TOO_LONG = "/tmp/" + "d" * 300 + "/f"


def _refused(capsys, argv: list[str], *words: str) -> str:
    code = exit_status(argv)
    err = capsys.readouterr().err
    assert code == 2, (argv[:3], err[-2000:])
    assert "Traceback" not in err and "internal error" not in err, err[-2000:]
    assert len(err) < 2000, f"the message repeats a long argument: {len(err)} characters"
    for w in words:
        assert w in err, err
    return err


@pytest.mark.parametrize("argv", [
    ["check", "{L}"], ["generate", "{L}", "--out", "{tmp}"], ["simulate", "{L}"],
    ["simulate", "case2", "--out", "{L}"], ["simulate", "case2", "--out", "{tmp}", "--cache", "{L}"],
    ["simulate", "case2", "--out", "{tmp}", "--exported", "{L}", "--controller-rate", "100"],
    ["verify", "--file", "{L}"], ["verify", "--json", "{L}"], ["export", "{L}", "--law", "remark5", "--out", "{tmp}"],
    ["export", "nps-auv2", "--law", "remark5", "--out", "{L}"], ["export", "--check", "{L}"], ["campaign", "{L}"],
    ["campaign", "case2-montecarlo", "--out", "{L}"], ["campaign", "--summary", "{L}"], ["reproduce", "--out", "{L}"],
])
@pytest.mark.parametrize("value", [LONG, FOLDER_NAME_TOO_LONG, "bad\x00name"], ids=["100k", "component", "nul"])
def test_every_path_argument_too_long_or_with_nul_is_refused_shortened(capsys, tmp_path, argv, value):
    _refused(capsys, [a.replace("{L}", value).replace("{tmp}", str(tmp_path / "o")) for a in argv])
    assert not (tmp_path / "o").exists()


def test_a_long_cache_path_from_the_environment_is_refused(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("AUVRAC_CACHE", "/tmp/" + "c/" * 2000)
    _refused(capsys, ["simulate", "case2", "--out", str(tmp_path / "o")], "the auvrac cache", "AUVRAC_CACHE")


def test_deeply_nested_toml_is_refused_naming_the_nesting(capsys, tmp_path):
    for name, text in {"arrays": "a = " + "[" * 5000 + "]" * 5000 + "\n",
                       "tables": "[" + ".".join(["t"] * 200) + "]\nx = 1\n",
                       "inline": "a = " + "{b = " * 500 + "1" + "}" * 500 + "\n"}.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(f'name = "n"\ndescription = "d"\n{text}')
        err = _refused(capsys, ["check", str(path)], str(path))
        assert "nest" in err, err


def test_a_long_extends_chain_is_refused(capsys, tmp_path):
    base = vehicle_path("remus100")
    previous = base
    for i in range(2000):
        path = tmp_path / f"v{i}.toml"
        path.write_text(f'extends = "{previous}"\nname = "v{i}"\ndescription = "link {i}"\n')
        previous = path
    err = _refused(capsys, ["check", str(previous)])
    assert "extends" in err, err


def test_folders_in_the_current_folder_do_not_shadow_shipped_names(tmp_path, cache_dir):
    for name in ("case2", "nps-auv2", "case2-montecarlo"):
        (tmp_path / name).mkdir()
    (tmp_path / "case2.toml").write_text("not = [toml")          # a file of that name too: ./case2.toml says it
    done = cli("simulate", "--no-figures", "case2", "--out", "r", cwd=tmp_path, cache=cache_dir)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "r" / "case2.json").read_text())["vehicle"]["name"] == "nps-auv2"
    done = cli("simulate", "--no-figures", "./case2", cwd=tmp_path, cache=cache_dir)
    assert done.returncode == 2 and "is a folder" in done.stderr, done.stderr
    done = cli("simulate", "--no-figures", "./case2.toml", cwd=tmp_path, cache=cache_dir)
    assert done.returncode == 2 and "case2.toml" in done.stderr and "Traceback" not in done.stderr


def test_summary_of_a_broken_or_foreign_dataset_is_bad_input(capsys, tmp_path):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "broken.nc").write_bytes(b"\x89HDF\r\n\x1a\n" + os.urandom(500))
    _refused(capsys, ["campaign", "--summary", str(broken)])
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    import numpy as np
    import xarray as xr

    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(foreign / "foreign.nc")
    _refused(capsys, ["campaign", "--summary", str(foreign)])
    _refused(capsys, ["campaign", "--summary", str(tmp_path / "missing")])


# -- overwriting what is not ours -----------------------------------------------------------

LAW = ROOT / "examples" / "sigma_modification.py"


def test_verify_json_never_replaces_the_law_or_a_file_of_the_users(capsys, tmp_path):
    law = tmp_path / "law.py"
    law.write_text(LAW.read_text())
    before = digest(law)
    for extra in ([], ["--overwrite"]):
        _refused(capsys, ["verify", "--file", str(law), "--json", str(law), *extra], "law")
        _refused(capsys, ["verify", "--file", str(law), "--json", f"{tmp_path}/./law.py", *extra])
    notes = tmp_path / "notes.json"
    notes.write_text('{"mine": true}\n')
    _refused(capsys, ["verify", "--file", str(law), "--json", str(notes), "--overwrite"], "other than auvrac")
    assert digest(law) == before and notes.read_text() == '{"mine": true}\n'


def test_export_never_writes_over_the_users_files_or_into_the_package(capsys, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "Makefile").write_text("all:\n\techo mine\n")
    for extra in ([], ["--overwrite"]):
        _refused(capsys, ["export", "nps-auv2", "--law", "remark5", "--out", str(mine), *extra], "Makefile")
    assert (mine / "Makefile").read_text() == "all:\n\techo mine\n" and len(list(mine.iterdir())) == 1
    import auvrac.generated

    inside = Path(auvrac.generated.__file__).parent / "exported-here"
    _refused(capsys, ["export", "nps-auv2", "--law", "remark5", "--out", str(inside)], "inside the installed")
    assert not inside.exists()


@pytest.fixture(scope="module")
def package(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("package") / "pkg"
    assert main(["export", "nps-auv2", "--law", "remark5", "--out", str(out), "--cache", str(cache_dir)]) == 0
    return out


def _copy(package: Path, tmp_path: Path) -> Path:
    import shutil

    return Path(shutil.copytree(package, tmp_path / "pkg"))


@pytest.mark.parametrize("damage, words", [
    (lambda p: (p / "nps_auv2_remark5.c").write_text((p / "nps_auv2_remark5.c").read_text() + "/* mine */\n"),
     "nps_auv2_remark5.c differs"),
    (lambda p: (p / "nps_auv2_remark5_params.c").write_text(
        (p / "nps_auv2_remark5_params.c").read_text().replace("0.", "1.", 1)), "nps_auv2_remark5_params.c differs"),
    (lambda p: (p / "nps_auv2_remark5.h").unlink(), "nps_auv2_remark5.h is missing"),
    (lambda p: (p / "Makefile").write_bytes(b"\xff\xfe"), "Makefile"),
])
def test_export_check_compares_every_file_with_its_hash(capsys, package, tmp_path, damage, words):
    pkg = _copy(package, tmp_path)
    damage(pkg)
    assert exit_status(["export", "--check", str(pkg)]) == 1
    captured = capsys.readouterr()
    assert "STALE" in captured.out and words in captured.out + captured.err, captured
    err = _refused(capsys, ["simulate", "case2", "--out", str(tmp_path / "r"), "--controller-rate", "100",
                            "--exported", str(pkg)], "not as exported")
    assert words.split()[0] in err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("manifest", [
    "{", "[]", '{"package": "x"}', "null",
    '{"package": "x", "files_sha256": [], "code_sha256": "", "law": {"name": "remark5"}, "vehicle": {}, "structs": {}}',
])
def test_a_malformed_package_manifest_is_bad_input(capsys, package, tmp_path, manifest):
    pkg = _copy(package, tmp_path)
    (pkg / "manifest.json").write_text(manifest)
    _refused(capsys, ["export", "--check", str(pkg)], "manifest.json")
    _refused(capsys, ["simulate", "case2", "--out", str(tmp_path / "r"), "--controller-rate", "100",
                      "--exported", str(pkg)], "manifest.json")


def test_a_manifest_naming_a_file_outside_the_package_is_refused(capsys, package, tmp_path):
    pkg = _copy(package, tmp_path)
    manifest = json.loads((pkg / "manifest.json").read_text())
    manifest["files_sha256"]["../../etc/passwd"] = "0" * 64
    (pkg / "manifest.json").write_text(json.dumps(manifest))
    assert exit_status(["export", "--check", str(pkg)]) == 1
    assert "not a file of the package" in capsys.readouterr().out


# -- a law file's code ------------------------------------------------------------------------

LAWS = {
    "exit0": "import sys\ndef declare(sig):\n    sys.exit(0)\n",
    "exit_at_import": "import sys\nsys.exit(0)\n",
    "os_exit_guarded": "import atexit\nDECLARED = 1\ndef declare(sig):\n    raise SystemExit('done')\n",
    "base_exception": "class Boom(BaseException):\n    pass\ndef declare(sig):\n    raise Boom('no')\n",
    "generator_exit": "def declare(sig):\n    raise GeneratorExit\n",
    "zoo": ("import dataclasses, sympy as sp\nfrom auvrac.derive.controllers import theorem1\n"
            "def declare(sig):\n    base = theorem1(sig)\n"
            "    return dataclasses.replace(base, name='zoo', tau_eta=base.tau_eta * sp.zoo)\n"),
    "nan_part": ("import dataclasses, sympy as sp\nfrom auvrac.derive.controllers import theorem1\n"
                 "def declare(sig):\n    base = theorem1(sig)\n"
                 "    return dataclasses.replace(base, name='nan', tau_s=base.tau_s * sp.nan)\n"),
    "nan_law": ("import dataclasses, sympy as sp\nfrom auvrac.derive.controllers import theorem1\n"
                "def declare(sig):\n    base = theorem1(sig)\n"
                "    return dataclasses.replace(base, name='nan', tau_eta=base.tau_eta + base.tau_s * sp.nan)\n"),
    "claim_raises": ("import dataclasses\nfrom auvrac.derive.controllers import theorem2\n"
                     "def declare(sig):\n    def claim(law, plant):\n        raise ZeroDivisionError('x')\n"
                     "    return dataclasses.replace(theorem2(sig), name='cr', claim_extra=claim)\n"),
    "claim_wrong_type": ("import dataclasses\nfrom auvrac.derive.controllers import theorem2\n"
                         "def declare(sig):\n    return dataclasses.replace(theorem2(sig), name='ct', "
                         "claim_extra=lambda law, plant: 'nonsense')\n"),
    "claim_exits": ("import dataclasses, sys\nfrom auvrac.derive.controllers import theorem2\n"
                    "def declare(sig):\n    def claim(law, plant):\n        sys.exit(0)\n"
                    "    return dataclasses.replace(theorem2(sig), name='ce', claim_extra=claim)\n"),
    "wrong_field_type": ("import dataclasses\nfrom auvrac.derive.controllers import theorem1\n"
                         "def declare(sig):\n    return dataclasses.replace(theorem1(sig), name='w', S='S')\n"),
}


@pytest.mark.parametrize("name", sorted(LAWS))
def test_a_law_file_never_passes_by_what_its_code_does(capsys, tmp_path, name):
    law = tmp_path / f"{name}.py"
    law.write_text(LAWS[name])
    code = exit_status(["verify", "--file", str(law), "--points", "200", "--json", str(tmp_path / "c.json")])
    captured = capsys.readouterr()
    assert code in (1, 2), (code, captured.err[-2000:])
    assert "Traceback" not in captured.err and "internal error" not in captured.err, captured.err
    assert "ACCEPTED" not in captured.out
    if code == 1:                                 # a rejection is a certificate that says so
        assert "REJECTED" in captured.out
        assert json.loads((tmp_path / "c.json").read_text())[0]["passed"] is False
    else:
        assert f"{name}.py" in captured.err and not (tmp_path / "c.json").exists()


# -- signals and pipes ------------------------------------------------------------------------

@pytest.mark.slow
def test_sigterm_stops_the_verifier_and_its_workers_quietly_with_143(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "auvrac", "verify", "--points", "200000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(6)
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err, err
    time.sleep(1)
    alive = [c for c in children if Path(f"/proc/{c}").exists()
             and "zombie" not in Path(f"/proc/{c}/status").read_text().lower()]
    assert not alive, f"workers left running: {alive}"


@pytest.mark.parametrize("argv", [["check", "--list"], ["verify", "--controller", "theorem1", "--points", "300"]])
def test_a_closed_pipe_exits_141_quietly(argv):
    proc = subprocess.Popen([sys.executable, "-m", "auvrac", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()                          # `auvrac ... | true`: the reader is gone before the first write
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "Broken pipe" not in err and "Exception ignored" not in err, err


# -- reproduce killed -------------------------------------------------------------------------

@pytest.mark.slow
def test_reproduce_killed_leaves_staging_that_the_next_run_removes(tmp_path, cache_dir):
    args = [sys.executable, "-m", "auvrac", "reproduce", "--only", "pe", "--duration", "4",
            "--out", str(tmp_path / "rep")]
    env = {**os.environ, "AUVRAC_CACHE": str(cache_dir)}
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not list(tmp_path.glob(".rep.partial-*")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.kill()
    proc.wait(timeout=30)
    staged = list(tmp_path.glob(".rep.partial-*"))
    assert staged, "the reproduction ended before it staged anything"
    assert not (tmp_path / "rep").exists()
    done = cli("reproduce", "--only", "pe", "--duration", "4", "--out", tmp_path / "rep", cache=cache_dir)
    assert done.returncode == 0, done.stderr
    assert not list(tmp_path.glob(".rep.*")) and (tmp_path / "rep" / "summary.json").is_file()
    assert "removed 1 folders a stopped reproduction left" in done.stderr + done.stdout


# -- names inside files -----------------------------------------------------------------------

@pytest.mark.parametrize("name", ['"../escape"', '"/tmp/abs"', '"' + "s" * 300 + '"', '"a b"', '""', '"-lead"'])
def test_names_inside_files_are_checked_at_load_before_any_run(capsys, tmp_path, name):
    from auvrac.runtime.scenario import scenario_path

    text = Path(scenario_path("case2")).read_text().replace('name = "case2"', f"name = {name}", 1)
    (tmp_path / "s.toml").write_text(text)
    _refused(capsys, ["simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")], "[name]")
    campaign = (f'name = {name}\ndescription = "x"\nbase = "case2"\nruns = 2\n[[factors]]\n'
                'key = "uncertainty.scale.Z_wdot"\ndesign = "uniform"\nlow = 0.9\nhigh = 1.1\n')
    (tmp_path / "c.toml").write_text(campaign)
    err = _refused(capsys, ["campaign", str(tmp_path / "c.toml"), "--out", str(tmp_path / "o")], "[name]")
    if len(name) > 62:                            # a long name is shown by its first 60 characters
        assert "s" * 60 + "'..." in err and "s" * 61 not in err, err
    assert not (tmp_path / "o").exists() and not (tmp_path.parent / "escape").exists()


@pytest.mark.parametrize("rate", ["-5", "0", "nan", "inf", "1e12"])
def test_a_controller_rate_out_of_range_is_refused_by_its_name_before_any_work(capsys, tmp_path, rate):
    cache = tmp_path / "cache"
    err = _refused(capsys, ["simulate", "case2", "--out", str(tmp_path / "r"), "--controller-rate", rate,
                            "--cache", str(cache)], "--controller-rate", "e.g. --controller-rate 100")
    assert "--rate " not in err                             # (export's option, not the one given)
    assert not (cache / "lib").exists() and not (tmp_path / "r").exists()     # nothing compiled or written
