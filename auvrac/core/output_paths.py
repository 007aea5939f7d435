"""Check output locations before any work starts, so that no finished work is lost.

A command checks every place it will write before it derives, compiles or
integrates anything: a folder that is a file, a file that is a folder, a
read-only location or files that would be overwritten are errors up front.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from .errors import OutputPathError

__all__ = ["check_output_folder", "check_output_file", "check_not_overwriting"]


def _nearest_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def check_output_folder(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Check that ``path`` is, or can become, a writable folder (nothing is left behind).

    Parameters
    ----------
    path : path
    what : str
        What the folder is for, for the message.

    Raises
    ------
    OutputPathError
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{folder} ({what}) is a file, not a folder",
                              "give a folder, or remove or rename the file")
    base = _nearest_existing(folder)
    if not base.is_dir():
        raise OutputPathError(f"{folder} ({what}) cannot be created: {base} is a file",
                              "give a folder whose parents are folders")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputPathError(f"{folder} ({what}) is not writable ({base} is read-only for you)",
                              "choose a writable location")
    _probe(folder, what)
    return folder


def _probe(folder: Path, what: str) -> None:
    """Create the folder and a file in it for real, then remove what was created.

    Permission bits do not tell the whole truth (root, read-only mounts, /proc):
    only writing does.
    """
    created = []
    probe = folder
    while not probe.exists():
        created.append(probe)
        probe = probe.parent
    try:
        for path in reversed(created):
            path.mkdir()
        fd, name = tempfile.mkstemp(dir=folder, prefix=".auvrac-probe-")
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise OutputPathError(f"{folder} ({what}) is not writable: {exc.strerror or exc}",
                              "choose a writable location") from None
    finally:
        for path in created:
            try:
                path.rmdir()
            except OSError:
                pass


def check_output_file(path: str | os.PathLike, what: str = "output file") -> Path:
    """Check that ``path`` can be written as a file (its folder writable, it not a folder).

    Parameters
    ----------
    path : path
    what : str
        What the file is for, for the message.

    Raises
    ------
    OutputPathError
    """
    file = Path(path)
    if file.is_dir():
        raise OutputPathError(f"{file} ({what}) is a folder", f"give a file name, e.g. {file / 'out.json'}")
    check_output_folder(file.parent if str(file.parent) else Path("."), f"folder of the {what}")
    if file.exists() and not os.access(file, os.W_OK):
        raise OutputPathError(f"{file} ({what}) exists and is read-only", "choose another file")
    return file


def check_not_overwriting(paths: Iterable[Path], overwrite: bool, what: str = "results") -> None:
    """Refuse to overwrite existing files unless asked to.

    Parameters
    ----------
    paths : iterable of Path
    overwrite : bool
    what : str

    Raises
    ------
    OutputPathError
        Naming the existing files and the two ways out.
    """
    existing = [str(p) for p in paths if Path(p).exists()]
    if existing and not overwrite:
        raise OutputPathError(f"{what} {', '.join(existing)} exist already; nothing was overwritten",
                              "pass --overwrite to replace them, or --out to write elsewhere")
