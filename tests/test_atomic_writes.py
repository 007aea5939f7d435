"""Writing several files all or none (runtime/build.py): a failure part-way through the renames
reports the failure itself, and leaves no temporary behind."""

import os

import pytest

from auvrac.runtime import build


def test_a_rename_failing_part_way_reports_its_own_error_and_leaves_no_temporary(tmp_path, monkeypatch):
    files = {tmp_path / "a.bin": b"a" * 100, tmp_path / "b.bin": b"b" * 100, tmp_path / "c.bin": b"c" * 100}
    real = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(build.os, "replace", replace)
    with pytest.raises(OSError) as caught:
        build.atomic_write_many(files)
    assert caught.value.errno == 28                  # not a FileNotFoundError from the clean-up
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["a.bin"], left                    # the one renamed stays; no temporary is left


def test_all_files_are_written_when_nothing_fails(tmp_path):
    files = {tmp_path / "x.json": b"{}", tmp_path / "y.npz": b"\x00" * 10}
    build.atomic_write_many(files)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == {"x.json": b"{}", "y.npz": b"\x00" * 10}
