"""An exported package on disk, as both floors read it: its manifest, its files checked by their hashes.

`auvrac export` writes a package and records every file's SHA-256 in its
``manifest.json``; the runtime builds and steps it (software in the loop,
:class:`auvrac.runtime.controller.Controller`) and `auvrac export --check`
reports on it. Both read it through :func:`read_package`, so a package whose
sources were edited or deleted is refused the same way everywhere.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from .errors import BadInputError, ForeignCodeError

__all__ = ["read_package", "text_sha256", "file_sha256", "changed_vehicle_file"]


def text_sha256(text: str) -> str:
    """SHA-256 of a text file's content (UTF-8), hex.

    Parameters
    ----------
    text : str
    """
    return hashlib.sha256(text.encode()).hexdigest()


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes ('' when it cannot be read).

    Parameters
    ----------
    path : path
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""


def changed_vehicle_file(path: str, digest: str | None) -> str | None:
    """Why an export no longer matches its vehicle file (None when the file is as it was).

    Parameters
    ----------
    path : str
        The vehicle file the export recorded.
    digest : str
        Its SHA-256 then.
    """
    if file_sha256(path) != digest:
        return f"the vehicle file {path} changed since the export (or is gone)"
    return None


def read_package(folder: str | os.PathLike) -> dict:
    """The manifest of the package in ``folder``, every file it lists compared with its recorded hash.

    Parameters
    ----------
    folder : path

    Returns
    -------
    dict

    Raises
    ------
    BadInputError
        If ``folder`` holds no readable package manifest.
    ForeignCodeError
        If a file of the package is missing or differs from what was exported (edited, damaged).
    """
    from auvrac.core.names import check_path_text, shown

    problem = check_path_text(str(folder), "package")
    if problem is not None:
        raise BadInputError(f"{shown(folder)}: {problem}", "give the folder `auvrac export` wrote")
    path = Path(folder) / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
        prefix, hashes = manifest["package"], manifest["files_sha256"]
        manifest["code_sha256"], manifest["law"]["name"], manifest["vehicle"], manifest["structs"]
        if not isinstance(hashes, dict) or not all(isinstance(k, str) for k in hashes):
            raise TypeError(hashes)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise BadInputError(f"{folder} holds no exported package (no readable manifest.json with the package's "
                            "name, law, vehicle and file hashes)",
                            "give the folder `auvrac export` wrote, or export again") from None
    problems = []
    for name, sha in sorted(hashes.items()):
        if Path(name).name != name:
            problems.append(f"the manifest names {name!r}, not a file of the package")
            continue
        try:
            text = (Path(folder) / name).read_text()
        except (OSError, UnicodeDecodeError):
            problems.append(f"{name} is missing or unreadable")
            continue
        if text_sha256(text) != sha:
            problems.append(f"{name} differs from what was exported")
    if problems:
        raise ForeignCodeError(f"the package {prefix} in {folder} is not as exported: " + "; ".join(problems),
                               "export it again (auvrac export ... --out DIR --overwrite); keep your own code "
                               "outside the package's files")
    return manifest
