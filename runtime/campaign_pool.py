"""A campaign on local worker processes, which never outlive the campaign.

The workers die with the campaign, however it dies (:mod:`auvrac.core.processes`):
a campaign killed with SIGKILL leaves no worker behind, and on any exception of its
own (Ctrl-C, SIGTERM, a full disk) it kills its workers before it re-raises. A pool broken by a dying worker
is replaced and that worker's runs retried once, then recorded as LOST.

The pool has at most as many processes as there are runs to do, and never more than
:data:`MAX_WORKERS`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from auvrac.core.errors import BadInputError
from auvrac.core.processes import die_with_parent, kill_pool

__all__ = ["run_locally", "guided_chunks", "MAX_WORKERS", "CHUNK", "check_workers"]

#: Local worker processes at most (a campaign asks for at most this many, whatever the cores).
MAX_WORKERS = 256
#: Runs per Dask task at most (fewer when there are few runs per worker).
CHUNK = 8


def check_workers(workers: int | None) -> int:
    """The number of local workers to use: ``workers``, or the cores; refused above :data:`MAX_WORKERS`.

    Parameters
    ----------
    workers : int, optional
        As asked for (None: the cores).
    """
    n = (os.cpu_count() or 1) if workers is None else workers
    if not 1 <= n <= MAX_WORKERS:
        raise BadInputError(f"--workers {n} is outside 1..{MAX_WORKERS}",
                            f"give at most {MAX_WORKERS} (this machine has {os.cpu_count()} cores)")
    return n


def run_locally(tasks: list[dict], workers: int, run_one: Callable[[dict], dict], on_row: Callable[[dict], None],
                lost_row: Callable[[dict, str], dict]) -> None:
    """Run ``tasks`` on ``workers`` processes; every finished row goes to ``on_row`` in the parent.

    Parameters
    ----------
    tasks : list of dict
    workers : int
        Processes at most (fewer if there are fewer tasks).
    run_one : callable
        ``run_one(task) -> row`` (what a worker runs; picklable).
    on_row : callable
        Called with every finished row.
    lost_row : callable
        ``lost_row(task, message) -> row`` for a task whose worker died twice.
    """
    tries = {t["index"]: 0 for t in tasks}
    pending = list(tasks)
    while pending:
        pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(pending))), initializer=die_with_parent,
                                   initargs=(os.getpid(),))
        try:
            futures = {pool.submit(run_one, t): t for t in pending}
            pending = []
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    task = futures.pop(fut)
                    try:
                        row = fut.result()
                    except BrokenProcessPool:
                        tries[task["index"]] += 1
                        if tries[task["index"]] > 1:
                            on_row(lost_row(task, "its worker process died twice"))
                        else:
                            pending.append(task)
                        continue
                    on_row(row)
        except BaseException:
            kill_pool(pool)
            raise
        pool.shutdown(wait=True)


def guided_chunks(tasks: list, workers: int, largest: int = CHUNK) -> list[list]:
    """Chunks that shrink as the campaign proceeds (guided self-scheduling).

    Each chunk takes 1/(2 workers) of the runs still unassigned, at most
    ``largest`` and at least one, so the first chunks amortise the scheduler's
    latency and the last are single runs: no worker idles while another
    finishes a long chunk at the tail.

    Parameters
    ----------
    tasks : list
    workers : int
        Workers of the cluster (>= 1).
    largest : int
        Runs per chunk at most.
    """
    out, i = [], 0
    while i < len(tasks):
        size = max(1, min(largest, (len(tasks) - i) // (2 * max(workers, 1))))
        out.append(tasks[i:i + size])
        i += size
    return out
