"""Ctrl-C during a run: stop promptly, keep what was computed, say where.

CasADi checks for signals while it evaluates functions and turns a pending
KeyboardInterrupt into a RuntimeError of its own. :class:`InterruptFlag`
records the first SIGINT so that the caller can tell an interrupted
integrator call from a failed one; a second SIGINT gets Python's default
behaviour (an immediate KeyboardInterrupt).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["InterruptFlag", "interruptible"]


class InterruptFlag:
    """Whether (and how often) SIGINT arrived while :func:`interruptible` was active."""

    def __init__(self) -> None:
        self.count = 0

    @property
    def set(self) -> bool:
        """True once SIGINT arrived."""
        return self.count > 0


@contextlib.contextmanager
def interruptible() -> Iterator[InterruptFlag]:
    """Record SIGINT in a flag (and raise KeyboardInterrupt to stop CasADi) while active.

    Outside the main thread (where handlers cannot be installed) the flag stays
    unset and KeyboardInterrupt behaves as usual.
    """
    flag = InterruptFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):
        flag.count += 1
        signal.signal(signal.SIGINT, signal.default_int_handler)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)
