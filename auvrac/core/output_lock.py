"""One writer per output folder: a lock that says who holds it.

A campaign holds ``FOLDER/.auvrac.lock``, a reproduction or an export
``.FOLDER.auvrac.lock`` beside the folder (``flock``, exclusive), for as long as it
writes there. A second one into the same folder is refused at once, before any work,
with the holder's command, pid, host and start time. The kernel releases the lock
when its holder dies, however it dies, so a killed run never leaves a folder locked
(its file stays, and is reused). A holder that ends removes the file while it still
holds the lock; a process that locked the file just before it went opens it again
(the lock is on the file now at the path, compared by inode).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from .errors import OutputLockedError, OutputPathError
from .names import shown

__all__ = ["hold_folder", "LOCK_NAME"]

LOCK_NAME = ".auvrac.lock"


def _holder(handle) -> str:
    """Who holds the lock, as its holder wrote it."""
    try:
        handle.seek(0)
        info = json.loads(handle.read() or "{}")
        since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(info["since"]))
        return f"`{info['command'][:120]}` (pid {info['pid']} on {info['host']}, since {since})"
    except (ValueError, KeyError, TypeError, OSError):
        return "another process"


@contextlib.contextmanager
def hold_folder(folder: str | os.PathLike, what: str, beside: bool = False) -> Iterator[None]:
    """Hold ``folder``'s lock while the body writes into it (the folder is created if missing).

    Parameters
    ----------
    folder : path
        The output folder.
    what : str
        What is written there, for the message (``"campaign rho-sweep"``).
    beside : bool
        Keep the lock beside the folder (``.NAME.auvrac.lock`` in its parent), not in it: for
        a folder that is replaced whole when the work is done (``auvrac reproduce``) or copied
        whole elsewhere (``auvrac export``: the package goes to the vehicle as it is).

    Raises
    ------
    OutputLockedError
        If another process holds it; naming that process.
    """
    folder = Path(folder)
    lock = folder.parent / f".{folder.name}{LOCK_NAME}" if beside else folder / LOCK_NAME
    handle = _acquire(lock, folder, what)
    try:
        handle.seek(0)
        handle.truncate()
        handle.write(json.dumps({"command": " ".join(["auvrac", *sys.argv[1:]])[:400], "what": what,
                                 "pid": os.getpid(), "host": socket.gethostname(), "since": time.time()}))
        handle.flush()
        yield
    finally:
        try:
            lock.unlink()                         # still ours: removed before the lock is released
        except OSError:
            pass
        handle.close()                            # releases the lock


def _acquire(lock: Path, folder: Path, what: str):
    """The open, locked lock file; a file unlinked by its last holder meanwhile is opened again."""
    for _ in range(20):
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            handle = open(lock, "a+", encoding="utf-8")
        except OSError as exc:
            raise OutputPathError(f"cannot lock {shown(folder)} ({what}): {exc.strerror}",
                                  "choose a writable --out") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(handle)
            handle.close()
            raise OutputLockedError(f"{shown(folder)} is being written by {holder}; nothing was started",
                                    "wait for it to finish, or give this one another --out") from None
        try:
            same = os.fstat(handle.fileno()).st_ino == os.stat(lock).st_ino
        except OSError:                           # removed between open and lock
            same = False
        if same:
            return handle
        handle.close()
    raise OutputLockedError(f"{shown(folder)}: its lock keeps being replaced; nothing was started",
                            "wait for the other auvrac commands writing there to finish")
