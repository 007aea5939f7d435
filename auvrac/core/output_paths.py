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
from .names import check_path_text, shown

__all__ = ["check_output_folder", "check_output_file", "check_not_overwriting", "make_folders", "package_folders",
           "check_outside_package"]

#: The import packages whose folders no output may be written into.
_PACKAGES = ("auvrac", "auvrac.derive", "auvrac.runtime", "auvrac.generated")


def package_folders() -> list[Path]:
    """The installed folders of auvrac's import packages (in a development install, the checkout's)."""
    import importlib.util

    folders = []
    for name in _PACKAGES:
        spec = importlib.util.find_spec(name)
        folders += [Path(p).resolve() for p in (spec.submodule_search_locations or [])] if spec else []
    return folders


def check_outside_package(path: str | os.PathLike, what: str, allowed: Path | None = None) -> None:
    """Refuse an output location inside the installed package (its shipped files would be replaced).

    Parameters
    ----------
    path : path
        The output folder or file.
    what : str
        What it is for, for the message.
    allowed : Path, optional
        The one folder inside the package that may be written (``generate --out``'s refresh of
        the shipped code, :mod:`auvrac.generated`).

    Raises
    ------
    OutputPathError
    """
    target = Path(path).resolve()
    if allowed is not None and target == allowed.resolve():
        return
    for folder in package_folders():
        if target == folder or target.is_relative_to(folder):
            raise OutputPathError(f"{path} ({what}) is inside the installed auvrac package ({folder}), whose "
                                  "shipped files it would replace", "write it outside the package, e.g. --out ./out")


def _check_text(path: Path, what: str) -> None:
    problem = check_path_text(str(path), what)
    if problem:
        raise OutputPathError(f"{shown(path)} ({what}) {problem}", "give a shorter path")


def make_folders(path: Path) -> list[Path]:
    """Create ``path`` and its missing parents, without recursion (a path may have 2000 parts).

    Parameters
    ----------
    path : Path
        The folder.

    Returns
    -------
    list of Path
        The folders created, deepest first.
    """
    created = []
    probe = path
    while not probe.exists() and probe != probe.parent:
        created.append(probe)
        probe = probe.parent
    for folder in reversed(created):
        try:
            folder.mkdir()
        except FileExistsError:
            if not folder.is_dir():
                raise
    return created


def _nearest_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def check_output_folder(path: str | os.PathLike, what: str = "output folder", allowed: Path | None = None) -> Path:
    """Check that ``path`` is, or can become, a writable folder outside the package (nothing is left behind).

    Parameters
    ----------
    path : path
    what : str
        What the folder is for, for the message.
    allowed : Path, optional
        The one folder inside the installed package that may be written
        (:func:`check_outside_package`).

    Raises
    ------
    OutputPathError
    """
    folder = Path(path)
    _check_text(folder, what)
    check_outside_package(folder, what, allowed)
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
    try:
        created = make_folders(folder)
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
    _check_text(file, what)
    if file.is_dir():
        raise OutputPathError(f"{file} ({what}) is a folder", f"give a file name, e.g. {file / 'out.json'}")
    check_output_folder(file.parent if str(file.parent) else Path("."), f"folder of the {what}")
    if file.exists() and not os.access(file, os.W_OK):
        raise OutputPathError(f"{file} ({what}) exists and is read-only", "choose another file")
    return file


def check_not_overwriting(paths: Iterable[Path], overwrite: bool, what: str = "results",
                          elsewhere: str = "--out") -> None:
    """Refuse to overwrite existing files unless asked to.

    Parameters
    ----------
    paths : iterable of Path
    overwrite : bool
    what : str
        What the files are, for the message.
    elsewhere : str
        The option that writes elsewhere, for the message.

    Raises
    ------
    OutputPathError
        Naming the existing files and the two ways out.
    """
    existing = [str(p) for p in paths if Path(p).exists()]
    if existing and not overwrite:
        verb = "exists" if len(existing) == 1 else "exist"
        raise OutputPathError(f"{what} {', '.join(existing)} {verb} already; nothing was overwritten",
                              f"pass --overwrite to replace, or {elsewhere} to write elsewhere")
