"""How many processes or threads a parallel step uses (shared by derive, runtime and the glue)."""

from __future__ import annotations

import os

__all__ = ["worker_count"]

#: Workers by default, at most: the machines this project is measured on have 2 cores, and
#: SymPy and compiler jobs are memory-hungry.
DEFAULT_MAX = 2


def worker_count(requested: int | None, jobs: int | None = None) -> int:
    """``requested``, or the cores (at most :data:`DEFAULT_MAX`); never more than ``jobs``, never 0.

    Parameters
    ----------
    requested : int, optional
        What the user asked for (None: the default).
    jobs : int, optional
        How many independent jobs there are.
    """
    n = requested or min(DEFAULT_MAX, os.cpu_count() or 1)
    return max(1, n if jobs is None else min(n, jobs))
