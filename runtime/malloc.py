"""Worker memory allocator: undo the fixed trim threshold a Dask nanny gives its workers.

A Dask nanny starts every worker with ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``), so that a long-lived worker hands
freed memory back to the system. Setting that variable switches off glibc's
*dynamic* thresholds as well: every block of 128 KiB or more (a run's output
arrays) is then mapped and unmapped on each allocation and touched page by
page again. Measured on this project's 2-core machine, a Case II run of a
campaign takes 35-37 ms of CPU in such a worker against 33 ms in a plain
process, and the Dask path of ``case2-montecarlo`` was 19-27 % slower than the
local pool.

:func:`relax_trimming` raises both thresholds (``mallopt``, glibc only) to
values near the ceiling glibc's own dynamic rule would reach, once per
process, and only where the variable is set: a worker keeps at most
:data:`TRIM_THRESHOLD` bytes of freed memory at the top of its heap.
"""

from __future__ import annotations

import ctypes
import functools
import os

__all__ = ["relax_trimming", "MMAP_THRESHOLD", "TRIM_THRESHOLD"]

#: bytes: blocks at least this large are mapped on their own (glibc's dynamic ceiling on 64-bit is 32 MiB).
MMAP_THRESHOLD = 16 * 1024 * 1024
#: bytes: free memory at the top of the heap above this is returned to the system (twice the above,
#: glibc's own ratio).
TRIM_THRESHOLD = 2 * MMAP_THRESHOLD

# mallopt parameters, from glibc's <malloc.h>
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3

@functools.cache
def relax_trimming() -> dict | None:
    """Raise glibc's trim and mmap thresholds if ``MALLOC_TRIM_THRESHOLD_`` fixed them; once per process.

    Returns
    -------
    dict or None
        The thresholds set, in bytes (``{"M_MMAP_THRESHOLD": ..., "M_TRIM_THRESHOLD": ...}``), or
        None when nothing was changed: the variable is not set, or the C library is not glibc.
    """
    if "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return None
    libc = _glibc()
    if libc is not None and libc.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 \
            and libc.mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1:
        return {"M_MMAP_THRESHOLD": MMAP_THRESHOLD, "M_TRIM_THRESHOLD": TRIM_THRESHOLD}
    return None


def _glibc():
    """The C library this process runs on if it is glibc, else None (musl, macOS, Windows)."""
    try:
        libc = ctypes.CDLL(None)                 # the symbols already loaded: the process's own libc
        version, _ = libc.gnu_get_libc_version, libc.mallopt
    except (OSError, AttributeError, TypeError):
        return None
    version.restype = ctypes.c_char_p
    return libc if version() else None
