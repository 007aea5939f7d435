"""Where generated sources, compiled libraries and locks live.

Everything auvrac writes goes to a user-writable cache, never into the
installed package:

- ``$AUVRAC_CACHE`` if set, else ``$XDG_CACHE_HOME/auvrac``, else
  ``~/.cache/auvrac``;
- ``<cache>/lib``: ``lib{bundle}_{hash16}.so``, named by content, each with a
  record ``lib{bundle}_{hash16}.so.json`` of its size and SHA-256;
- ``<cache>/sources/{bundle}``: sources generated for vehicles that are not
  shipped (or whose structure was edited);
- ``<cache>/locks``: one lock file per bundle, so that two processes never
  write the same bundle at once.

The shipped vehicles' sources are package data of :mod:`auvrac.generated`.
"""

from __future__ import annotations

import contextlib
import fcntl
import importlib.resources
import os
from collections.abc import Iterator
from pathlib import Path

from auvrac.core.errors import OutputPathError
from auvrac.core.names import check_path_text, shown
from auvrac.core.output_paths import make_folders

__all__ = ["cache_dir", "library_dir", "sources_dir", "package_generated_dir", "bundle_lock", "file_mode"]


def _usable_dir(path: Path, what: str) -> Path:
    problem = check_path_text(str(path), what)
    if problem:
        raise OutputPathError(f"{shown(path)} ({what}) {problem}",
                              "set AUVRAC_CACHE or pass --cache to a shorter path")
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{path} ({what}) is a file, not a folder",
                              "remove or rename it, or point AUVRAC_CACHE / --cache elsewhere")
    try:
        make_folders(path)
    except OSError as exc:
        raise OutputPathError(f"cannot create {str(path)[:200]} ({what}): {exc.strerror}",
                              "set AUVRAC_CACHE or pass --cache to a writable folder") from exc
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputPathError(f"{path} ({what}) is not writable",
                              "set AUVRAC_CACHE or pass --cache to a writable folder")
    return path


def cache_dir(override: str | os.PathLike | None = None) -> Path:
    """The cache root (created if missing, checked to be a writable folder).

    Parameters
    ----------
    override : path, optional
        Takes precedence over ``$AUVRAC_CACHE`` (the CLI's ``--cache``).

    Returns
    -------
    Path

    Raises
    ------
    OutputPathError
        If it is a file, cannot be created or is not writable.
    """
    if override is not None:
        root = Path(override)
    elif os.environ.get("AUVRAC_CACHE"):
        root = Path(os.environ["AUVRAC_CACHE"])
    else:
        base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        root = Path(base) / "auvrac"
    return _usable_dir(root, "the auvrac cache")


def library_dir(cache: str | os.PathLike | None = None) -> Path:
    """``<cache>/lib``, created if missing.

    Parameters
    ----------
    cache : str | os.PathLike | None
    """
    return _usable_dir(cache_dir(cache) / "lib", "compiled libraries")


def sources_dir(cache: str | os.PathLike | None = None) -> Path:
    """``<cache>/sources``, created if missing.

    Parameters
    ----------
    cache : str | os.PathLike | None
    """
    return _usable_dir(cache_dir(cache) / "sources", "generated sources")


def package_generated_dir() -> Path:
    """The folder of :mod:`auvrac.generated` (committed sources of shipped vehicles)."""
    return Path(str(importlib.resources.files("auvrac.generated")))


@contextlib.contextmanager
def bundle_lock(bundle: str, exclusive: bool, cache: str | os.PathLike | None = None) -> Iterator[None]:
    """Hold the cache's lock of a bundle while writing (exclusive) or reading (shared).

    Two processes generating or compiling the same bundle at once then cannot
    interleave their writes and clean-up. The lock file lives in
    ``<cache>/locks``, never beside the sources (which may be read-only).

    Parameters
    ----------
    bundle : str
        bundle name
    exclusive : bool
        exclusive (writing) or shared (reading)
    cache : path, optional
    """
    folder = _usable_dir(cache_dir(cache) / "locks", "lock files")
    with open(folder / f"{bundle}.lock", "a+") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def file_mode(executable: bool = False) -> int:
    """The mode a new file gets under the user's umask (0666 or 0777 masked).

    Parameters
    ----------
    executable : bool
    """
    mask = None
    try:  # Linux: read it without changing it (os.umask would, briefly, for every thread)
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                mask = int(line.split()[1], 8)
    except OSError:
        pass
    if mask is None:
        mask = os.umask(0o022)
        os.umask(mask)
    return (0o777 if executable else 0o666) & ~mask
