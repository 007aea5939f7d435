"""`auvrac check`: passes for shipped vehicles, fails clearly for a broken file."""

import shutil
import subprocess
import sys
from pathlib import Path

from auvrac.app.cli import main
from auvrac.core.vehicle import vehicle_path


def test_check_passes(capsys):
    assert main(["check", "remus100", "--points", "50"]) == 0
    out = capsys.readouterr().out
    assert "checks passed" in out and "FAIL" not in out


def test_check_broken_file_exits_2_with_message(tmp_path, capsys):
    text = Path(vehicle_path("remus100")).read_text().replace("Z_wdot = -29.720178", "Z_wdot = 29.720178")
    path = tmp_path / "wrong-sign.toml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "hydrodynamics.added_mass.Z_wdot" in err and "is positive" in err and "Fix:" in err


def test_check_unknown_vehicle(capsys):
    assert main(["check", "no-such-vehicle"]) == 2
    assert "shipped vehicle" in capsys.readouterr().err


def test_console_script_is_installed():
    exe = shutil.which("auvrac", path=str(Path(sys.executable).parent))
    assert exe is not None
    out = subprocess.run([exe, "check", "--list"], capture_output=True, text=True, check=True).stdout
    assert "nps-auv2" in out.split()
