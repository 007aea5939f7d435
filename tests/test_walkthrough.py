"""The documents' commands, run as written: docs/your-own-vehicle.md from a fresh folder, and the
README's tour. A document whose command stopped working fails here, not in a user's shell.

A ``toml`` block whose first line is ``# NAME`` is written to NAME; a line indented by four
spaces that starts with ``.venv/bin/`` is a command, run with this interpreter's scripts
(a trailing backslash continues it) in the folder the files were written to.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]


def files_of(text: str) -> dict[str, str]:
    """The document's ``toml`` blocks named by their first line."""
    blocks = re.findall(r"```toml\n# (\S+)\n(.*?)```", text, flags=re.S)
    return {name: body for name, body in blocks}


def commands_of(text: str) -> list[list[str]]:
    """The document's indented ``.venv/bin/`` commands, comments dropped, continuations joined."""
    joined = re.sub(r"\\\n\s*", " ", text)
    found = re.findall(r"^    (\.venv/bin/\S+.*)$", joined, flags=re.M)
    return [shlex.split(line.split(" #")[0]) for line in found]


def run(argv: list[str], cwd: Path, env: dict) -> subprocess.CompletedProcess:
    """``argv`` with ``.venv/bin/X`` replaced by this interpreter's X."""
    program = BIN / Path(argv[0]).name
    return subprocess.run([str(program), *argv[1:]], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=900)


def _env(cache_dir: Path) -> dict:
    return {**os.environ, "AUVRAC_CACHE": str(cache_dir)}


def test_your_own_vehicle_runs_as_written(tmp_path, cache_dir):
    text = (ROOT / "docs" / "your-own-vehicle.md").read_text()
    files = files_of(text)
    assert set(files) == {"my-rov.toml", "my-rov-station.toml"}
    for name, body in files.items():
        (tmp_path / name).write_text(body)
    commands = commands_of(text)
    assert [c[1] for c in commands] == ["check", "simulate", "verify", "export"]
    for argv in commands:
        done = run(argv, tmp_path, _env(cache_dir))
        assert done.returncode == 0, f"{shlex.join(argv)}:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    assert (tmp_path / "results").is_dir() and any((tmp_path / "results").iterdir())
    assert (tmp_path / "my_rov_pkg" / "manifest.json").is_file()


def test_the_readme_tour_runs_as_written(tmp_path, cache_dir):
    text = (ROOT / "README.md").read_text()
    tour = text.split("## A five-minute tour")[1].split("## The command line")[0]
    commands = commands_of(tour)
    assert [c[1] for c in commands] == ["check", "verify", "verify", "verify", "simulate", "plot", "export", "export",
                                        "export", "export", "simulate", "tools/noisy_log.py", "identify",
                                        "simulate"]
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "tools").symlink_to(ROOT / "tools")
    for argv in commands:
        done = run(argv, tmp_path, _env(cache_dir))
        assert done.returncode == 0, f"{shlex.join(argv)}:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    assert (tmp_path / "docs" / "figures" / "nps-auv2-bode.png").is_file()
    assert (tmp_path / "law.fmu").is_file() and (tmp_path / "plant.fmu").is_file()
    assert (tmp_path / "results" / "remus100-identified.toml").is_file()
    assert (tmp_path / "results" / "remus100-identified-report.md").is_file()
    assert (tmp_path / "results" / "nps-auv2-los-guidance.png").is_file()
    package = tmp_path / "bluerov2_pkg"
    made = subprocess.run(["make"], cwd=package, capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    example = subprocess.run(["./bluerov2_heavy_theorem2_floor_example"], cwd=package, capture_output=True,
                             text=True, timeout=60)
    assert example.returncode == 0, example.stderr
