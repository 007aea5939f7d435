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
import threading
import time
from collections import OrderedDict
from collections.abc import Hashable, Iterable

__all__ = ["RACY_NS", "identity", "settled", "settled_identities", "KeptWhileUnchanged"]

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


class KeptWhileUnchanged:
    """Values computed from files, each returned again only while none of its files changed.

    A value is kept only if its files were last changed more than :data:`RACY_NS`
    before it was stored; at most ``keep`` values are kept (the least recently
    used is dropped). Safe to use from several threads.

    Parameters
    ----------
    keep : int
        How many values to keep at most.
    """

    def __init__(self, keep: int) -> None:
        self._keep = keep
        self._entries: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable) -> object | None:
        """The value kept for ``key``, or None if there is none or one of its files changed since."""
        with self._lock:
            entry = self._entries.get(key)
        if entry is None:
            return None
        files, identities, value = entry
        if settled_identities(files) != identities:
            return None
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
        return value

    def put(self, key: Hashable, files: Iterable[str | os.PathLike], value: object) -> None:
        """Keep ``value`` (never None), computed from ``files``, unless one of them changed too recently.

        Call it after computing the value: a file written while it was read is then too
        recent, and the value is not kept.
        """
        files = list(files)
        identities = settled_identities(files)
        if identities is None:
            return
        with self._lock:
            self._entries[key] = (files, identities, value)
            self._entries.move_to_end(key)
            while len(self._entries) > self._keep:
                self._entries.popitem(last=False)
