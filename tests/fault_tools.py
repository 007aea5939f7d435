"""What the fault tests share: running the command line for real, and edited copies of shipped files."""

from __future__ import annotations

import hashlib
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

from auvrac.runtime.scenario import scenario_path

ROOT = Path(__file__).resolve().parents[1]


def cli(*args, cache=None, env=None, cwd=None, timeout=600, umask=None, fsize=None) -> subprocess.CompletedProcess:
    """Run ``python -m auvrac ARGS``; the cache is AUVRAC_CACHE (the session's unless given).

    ``fsize`` (bytes) limits the size of every file the process writes (RLIMIT_FSIZE, what
    ``ulimit -f`` sets): a write past it fails with EFBIG, as a write to a full disk fails with
    ENOSPC.
    """
    full_env = dict(os.environ if env is None else env)
    if cache is not None:
        full_env["AUVRAC_CACHE"] = str(cache)
    full_env.setdefault("PYTHONDONTWRITEBYTECODE", "1")
    def preexec():
        if umask is not None:
            os.umask(umask)
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run([sys.executable, "-m", "auvrac", *map(str, args)], capture_output=True, text=True,
                          env=full_env, cwd=cwd, timeout=timeout, preexec_fn=preexec)


def exit_status(argv: list[str]) -> int:
    """``auvrac ARGV`` in this process: its exit status, argparse's usage errors (2) and --help (0) too."""
    from auvrac.app.cli import main

    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def edited(source: Path, target: Path, **lines: str) -> Path:
    """Copy a TOML file, replacing whole ``key = ...`` lines (the key's first occurrence)."""
    text = source.read_text()
    for key, value in lines.items():
        key = key.replace("__", ".")
        pattern = re.compile(rf"^{re.escape(key)} = .*$", re.MULTILINE)
        if not pattern.search(text):
            raise KeyError(f"{key} not in {source}")
        text = pattern.sub(f"{key} = {value}".replace("\\", "\\\\"), text, count=1)
    target.write_text(text)
    return target


def scenario(tmp_path, base="case2", file_name=None, **lines) -> Path:
    """A shipped scenario edited line by line (vehicle by shipped name, so it may live anywhere)."""
    name = file_name or lines.get("name", f'"{base}"').strip('"')
    return edited(Path(scenario_path(base)), tmp_path / f"{name}.toml", **lines)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()
