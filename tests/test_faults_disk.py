"""A full disk, for real: a small tmpfs filled up where the test may mount one (root), else a
file-size limit (RLIMIT_FSIZE, ``ulimit -f``), which fails a write with EFBIG as a full disk
fails it with ENOSPC.

Whatever is written when the disk fills, the command exits 2 naming the problem, leaves no
temporary file, keeps every file that was complete before, and writes nothing half: a result
set, a package, a certificate file and a campaign's dataset are there whole or not at all.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
from fault_tools import cli, digest

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]


class Disk:
    """An output folder on which writes fail once ``room`` bytes are used (or past ``room`` per file)."""

    def __init__(self, folder: Path, mounted: bool) -> None:
        self.folder, self.mounted, self.fsize = folder, mounted, None

    def leave(self, room: int) -> None:
        """Leave ``room`` bytes: fill the tmpfs up to that, or limit every file to it."""
        if not self.mounted:
            self.fsize = room
            return
        filler = self.folder / "filler"
        filler.unlink(missing_ok=True)
        free = os.statvfs(self.folder).f_bavail * os.statvfs(self.folder).f_frsize
        with open(filler, "wb") as handle:
            handle.write(b"\0" * max(0, free - room))

    def free(self) -> None:
        (self.folder / "filler").unlink(missing_ok=True)
        self.fsize = None

    def temporaries(self) -> list[Path]:
        return [p for p in self.folder.rglob("*") if p.name.endswith(".tmp") or ".partial-" in p.name]


def _can_mount() -> bool:
    return os.geteuid() == 0 and subprocess.run(["mount", "--version"], capture_output=True).returncode == 0


@pytest.fixture(params=["filled", "limited"] if _can_mount() else ["limited"])
def disk(request, tmp_path):
    """A filled tmpfs (ENOSPC) where one can be mounted, and always a file-size limit (EFBIG)."""
    folder = tmp_path / "disk"
    folder.mkdir()
    mounted = request.param == "filled" and subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=32m", "tmpfs", str(folder)], capture_output=True).returncode == 0
    if request.param == "filled" and not mounted:
        pytest.fail("could not mount a tmpfs as root")
    try:
        yield Disk(folder, mounted)
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(folder)], capture_output=True)


@pytest.fixture(scope="module")
def warm(cache_dir, ensured_module):
    from auvrac.app.pipeline import ensure_for
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.scenario import load_scenario

    ensured_module(load_scenario("case2"))
    ensure_for(load_vehicle("nps-auv2"), "remark5", cache=cache_dir)
    return cache_dir


def _full(done: subprocess.CompletedProcess) -> None:
    assert done.returncode == 2, done.stderr
    assert "no space left" in done.stderr or "no room" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and "internal error" not in done.stderr


def test_simulate_on_a_full_disk_keeps_what_was_there_and_writes_no_half_result(disk, warm):
    out = disk.folder / "results"
    out.mkdir()
    earlier = out / "notes.txt"
    earlier.write_text("the user's own file\n" * 50)
    before = digest(earlier)
    disk.leave(20_000)
    done = cli("simulate", "--no-figures", "case2", "--out", out, cache=warm, fsize=disk.fsize)
    _full(done)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"] and digest(earlier) == before
    assert not disk.temporaries()
    disk.free()
    assert cli("simulate", "--no-figures", "case2", "--out", out, cache=warm).returncode == 0
    assert {p.suffix for p in out.glob("case2.*")} == {".nc", ".npz", ".json", ".csv"}


def test_export_on_a_full_disk_leaves_an_earlier_package_whole(disk, warm):
    out = disk.folder / "pkg"
    assert cli("export", "nps-auv2", "--law", "remark5", "--out", out, cache=warm).returncode == 0
    files = {p.name: digest(p) for p in out.iterdir() if p.is_file()}
    disk.leave(30_000)
    done = cli("export", "nps-auv2", "--law", "remark5", "--out", out, "--overwrite", "--rate", "50", cache=warm,
               fsize=disk.fsize)
    _full(done)
    assert {p.name: digest(p) for p in out.iterdir() if p.is_file()} == files
    assert not disk.temporaries()
    disk.free()
    assert cli("export", "--check", out).returncode == 0


def test_verify_json_on_a_full_disk_writes_no_partial_certificate(disk, warm):
    target = disk.folder / "cert.json"
    disk.leave(2_000)
    done = cli("verify", "--controller", "theorem1", "--points", "200", "--json", target, cache=warm,
               fsize=disk.fsize)
    _full(done)
    assert "ACCEPTED" in done.stdout                     # the verdict was printed before the write failed
    assert not target.exists() and not disk.temporaries()


CAMPAIGN = """
name = "filling"
description = "Case II, six runs, trajectories kept, for the disk-full test"
base = "case2"
runs = 6
seed = 2

[[factors]]
key = "uncertainty.scale.Z_wdot"
design = "uniform"
low = 0.8
high = 1.2
"""


def test_a_campaign_on_a_full_disk_keeps_its_runs_and_resume_writes_the_result(disk, warm, tmp_path):
    path = tmp_path / "filling.toml"
    path.write_text(CAMPAIGN)
    out = disk.folder / "campaign"
    # rows of about 0.55 MB each (trajectories kept) fit, the 1.2 MB dataset does not: 3.5 MB in all,
    # or (a file-size limit) 0.7 MB per file
    disk.leave(3_500_000 if disk.mounted else 700_000)
    done = cli("campaign", path, "--out", out, "--keep-trajectories", "1", "--workers", "2", cache=warm,
               fsize=disk.fsize)
    _full(done)
    rows = sorted((out / "runs").glob("*.json"))
    assert rows and all(json.loads(p.read_text())["status"] == 0 for p in rows)
    assert not (out / "filling.nc").exists() and not disk.temporaries()
    stamps = {p.name: p.stat().st_mtime_ns for p in rows}
    disk.free()
    again = cli("campaign", path, "--out", out, "--keep-trajectories", "1", "--resume", cache=warm)
    assert again.returncode == 0, again.stderr
    assert all((out / "runs" / n).stat().st_mtime_ns == m for n, m in stamps.items())   # finished runs kept
    assert (out / "filling.nc").is_file() and len(list((out / "runs").glob("*.json"))) == 6
