"""Whether a file is still the one read before, without reading it again (shared by both stages).

A file's identity is its device, inode, size, modification and change times
(nanoseconds). Any write changes the change time, so a file with the same
identity has not been written since. File-system clocks are coarse, though:
a write in the same clock tick as the reading leaves the times as they were.
So an identity is only trusted for files last changed more than
:data:`RACY_NS` before they were read (git's "racily clean" rule); a fresher
file is read again every time.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable

__all__ = ["RACY_NS", "identity", "settled", "settled_identities"]

#: A file changed less than this long before its reading (ns) is not trusted by its identity.
RACY_NS = 2_000_000_000


def identity(path: str | os.PathLike) -> tuple[int, int, int, int, int] | None:
    """(device, inode, size, mtime_ns, ctime_ns) of ``path``; None if it does not exist.

    Parameters
    ----------
    path : path
    """
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns


def settled(ident: tuple, now_ns: int | None = None) -> bool:
    """Whether a file of identity ``ident`` was last changed more than :data:`RACY_NS` ago.

    Parameters
    ----------
    ident : tuple
        From :func:`identity`.
    now_ns : int, optional
        The time of the reading, ns since the epoch (default: now).
    """
    now = time.time_ns() if now_ns is None else now_ns
    return now - max(ident[3], ident[4]) > RACY_NS


def settled_identities(paths: Iterable[str | os.PathLike]) -> tuple | None:
    """The identities of ``paths`` (None for each missing one), or None if any changed too recently.

    Two equal results mean that none of the files was written, created or removed
    in between (a missing file is part of the identity, so one that appears is seen).

    Parameters
    ----------
    paths : iterable of path
    """
    now = time.time_ns()
    out = []
    for path in paths:
        ident = identity(path)
        if ident is not None and not settled(ident, now):
            return None
        out.append(ident)
    return tuple(out)
