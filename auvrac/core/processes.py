"""Worker processes that never outlive the process that started them.

Every pool auvrac starts (campaign runs, the study's runs, the verifier's laws and
its genericity points) gives its workers :func:`die_with_parent` as initializer:
Linux's ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` kills a worker the moment its parent
dies, even by SIGKILL, and a watch on the parent's pid (once a second) does the same
on any other system. Workers ignore Ctrl-C, which the parent handles, and die
quietly of SIGTERM (a pool's way of stopping them): on any
exception of its own it calls :func:`kill_pool` before re-raising, so nothing keeps
running for a result no one will read.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading

__all__ = ["die_with_parent", "kill_pool"]

_PR_SET_PDEATHSIG = 1


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        threading.Event().wait(1.0)
    os._exit(1)


def die_with_parent(parent: int) -> None:
    """In a worker (a pool's initializer): die with ``parent``, leave Ctrl-C to it.

    Parameters
    ----------
    parent : int
        The pid of the process that starts the pool (``os.getpid()`` there).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)   # a pool stops its workers with SIGTERM: quietly
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:                   # the parent died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def kill_pool(pool: object) -> None:
    """Stop every worker of a ``concurrent.futures`` or ``multiprocessing`` pool now.

    Parameters
    ----------
    pool : ProcessPoolExecutor or multiprocessing.pool.Pool
    """
    if hasattr(pool, "terminate"):               # multiprocessing.Pool
        pool.terminate()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        try:
            process.kill()
        except (OSError, AttributeError):
            pass
    for process in processes:
        process.join(5.0)
    # A worker killed while sending a large result leaves half a message in the result pipe; the
    # executor's thread would wait for the rest for ever (and the interpreter's exit with it). With
    # the workers dead, closing our own copy of the pipe's writing end gives that thread an EOF.
    writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    if writer is not None:
        try:
            writer.close()
        except OSError:
            pass
    pool.shutdown(wait=False, cancel_futures=True)
