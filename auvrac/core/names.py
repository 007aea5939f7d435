"""Resolving what a user types for a vehicle, a scenario or a campaign: a shipped name or a file.

One rule for the three kinds, so that the current folder never changes what a shipped
name means:

- an argument that reads as a path (it holds a ``/``, starts with ``.`` or ``~``, or
  ends with ``.toml``) is that file, and must exist;
- any other argument is a shipped name if there is one (a folder ``case2/`` or a file
  ``nps-auv2`` in the current folder does not shadow it: write ``./case2`` for those);
- failing that, an existing file of that name; failing that, an error that lists the
  shipped names.

Arguments longer than the system allows (:data:`MAX_PATH_CHARS`, a component longer
than :data:`MAX_COMPONENT_BYTES`) or holding a NUL are refused before any file is
touched, with the error of the caller's kind.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

__all__ = ["resolve_file", "reads_as_path", "check_path_text", "shown", "MAX_PATH_CHARS", "MAX_COMPONENT_BYTES"]

#: Characters of a path at most (Linux's PATH_MAX is 4096 bytes).
MAX_PATH_CHARS = 4000
#: Bytes of one path component at most (NAME_MAX on Linux and macOS).
MAX_COMPONENT_BYTES = 255


def reads_as_path(text: str) -> bool:
    """Whether ``text`` says it is a path rather than a shipped name.

    Parameters
    ----------
    text : str
        What the user typed.
    """
    return "/" in text or (os.altsep is not None and os.altsep in text) or text.startswith((".", "~")) \
        or text.endswith(".toml")


def check_path_text(text: str, what: str) -> str | None:
    """The problem with ``text`` as a path, or None.

    Parameters
    ----------
    text : str
        A path or a name as typed.
    what : str
        What it names, for the message (``"vehicle"``).
    """
    if "\x00" in text:
        return f"holds a NUL character, which no {what} file name can"
    if len(text) > MAX_PATH_CHARS:
        return f"is {len(text)} characters long, longer than a path can be ({MAX_PATH_CHARS})"
    longest = max((len(part.encode("utf-8", "surrogateescape")) for part in text.split("/")), default=0)
    if longest > MAX_COMPONENT_BYTES:
        return f"has a name of {longest} bytes, longer than a file name can be ({MAX_COMPONENT_BYTES})"
    return None


def shown(text: str | os.PathLike) -> str:
    """``text`` for a message: at most 80 characters.

    Parameters
    ----------
    text : str or path
        What the user gave (a name, a path).
    """
    text = str(text)
    return text if len(text) <= 80 else f"{text[:60]}...({len(text)} characters)"


def resolve_file(name_or_path: str | os.PathLike, shipped_dir: Path, shipped: Iterable[str], what: str,
                 error: Callable[..., Exception]) -> Path:
    """The file a user means by ``name_or_path`` (the rule of the module's docstring).

    Parameters
    ----------
    name_or_path : str or path
        As typed.
    shipped_dir : Path
        Folder of the shipped ``NAME.toml`` files.
    shipped : iterable of str
        The shipped names, for the message.
    what : str
        ``"vehicle"``, ``"scenario"`` or ``"campaign"``.
    error : callable
        Exception class taking ``(path, key, problem, fix)``.

    Returns
    -------
    Path
    """
    text = os.fspath(name_or_path)
    names = ", ".join(shipped)
    problem = check_path_text(text, what)
    if problem:
        raise error(shown(text), "", problem, f"give a shipped {what} name ({names}) or a shorter path")
    try:
        if not reads_as_path(text):
            candidate = shipped_dir / f"{text}.toml"
            if candidate.is_file():
                return candidate
            if Path(text).is_file():
                return Path(text)
            raise error(shown(text), "", f"is neither a shipped {what} nor a file",
                        f"use one of {names}, or a path to a .toml file (./NAME for one in this folder)")
        path = Path(text).expanduser()
        if path.is_dir():
            raise error(text, "", "is a folder, not a file", "give the path of a .toml file")
        if not path.is_file():
            raise error(text, "", "does not exist", f"give an existing file or a shipped {what} name ({names})")
        return path
    except OSError as exc:                           # ENAMETOOLONG, ELOOP, EACCES on a parent
        raise error(shown(text), "", f"cannot be looked up ({exc.strerror})",
                    "check the path") from None
