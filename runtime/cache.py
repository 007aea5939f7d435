"""Where generated sources and compiled libraries live.

Compiled libraries go to a user-writable cache, never into site-packages:

- ``$AUVRAC_CACHE`` if set, else ``$XDG_CACHE_HOME/auvrac``, else
  ``~/.cache/auvrac``;
- ``<cache>/lib``: ``lib{bundle}_{hash16}.so``, named by content;
- ``<cache>/sources/{bundle}``: sources generated for vehicles that are not
  shipped (or whose structure was edited).

The shipped vehicles' sources are package data of :mod:`auvrac.generated`.
"""

from __future__ import annotations

import contextlib
import fcntl
import importlib.resources
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["cache_dir", "library_dir", "sources_dir", "package_generated_dir", "bundle_lock"]


def cache_dir(override: str | os.PathLike | None = None) -> Path:
    """The cache root (created if missing).

    Parameters
    ----------
    override : path, optional
        Takes precedence over ``$AUVRAC_CACHE`` (the CLI's ``--cache``).

    Returns
    -------
    Path
    """
    if override is not None:
        root = Path(override)
    elif os.environ.get("AUVRAC_CACHE"):
        root = Path(os.environ["AUVRAC_CACHE"])
    else:
        base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        root = Path(base) / "auvrac"
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RuntimeError(f"cannot create the auvrac cache at {root} ({exc.strerror}); set "
                           "AUVRAC_CACHE or pass --cache to a writable directory") from exc
    return root


def library_dir(cache: str | os.PathLike | None = None) -> Path:
    """``<cache>/lib``, created if missing."""
    path = cache_dir(cache) / "lib"
    path.mkdir(exist_ok=True)
    return path


def sources_dir(cache: str | os.PathLike | None = None) -> Path:
    """``<cache>/sources``, created if missing."""
    path = cache_dir(cache) / "sources"
    path.mkdir(exist_ok=True)
    return path


def package_generated_dir() -> Path:
    """The folder of :mod:`auvrac.generated` (committed sources of shipped vehicles)."""
    return Path(str(importlib.resources.files("auvrac.generated")))


@contextlib.contextmanager
def bundle_lock(directory: Path, exclusive: bool) -> Iterator[None]:
    """Hold a file lock on a bundle folder while writing (exclusive) or reading (shared).

    Two processes generating the same bundle at once then cannot interleave
    their writes and clean-up.

    Parameters
    ----------
    directory : Path
        bundle folder
    exclusive : bool
        exclusive (writing) or shared (reading)
    """
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / ".lock", "a+") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
