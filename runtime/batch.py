"""Many independent runs on the machine's cores: a process pool of :func:`simulate` calls.

:func:`forked_map` is the pool itself (forked workers that inherit the work, results in
order); the study's figures are drawn with it too (:func:`auvrac.runtime.plots.save_figures`).

The study's runs (the paper's cases, the actuator and excitation runs, the baselines
and their Monte Carlo) do not depend on one another. :func:`simulate_many` runs
them in forked worker processes, each loading the compiled bundles it needs once
(by hash, from the cache: the code must be generated and compiled before, as for
a campaign). A worker returns the Result itself (about 5 MB for a 2,001-point run
of Case II) or, with ``reduce``, only what the caller keeps of it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from auvrac.core.cores import worker_count
from auvrac.core.processes import die_with_parent, kill_pool

__all__ = ["simulate_many", "forked_map", "forked_map_beside"]

#: The work of the running :func:`forked_map`, which its forked workers inherit (nothing is pickled
#: on the way out but indices).
_WORK: tuple | None = None


def _apply(k: int):
    function, items = _WORK
    return function(items[k])


def forked_map(function: Callable, items: Sequence, workers: int | None = None) -> list:
    """``[function(item) for item in items]`` on up to ``workers`` forked processes, in order.

    The workers inherit ``function`` and ``items`` through fork (a closure or a lambda will
    do), so only the indices go out and only the return values, pickled, come back.

    Parameters
    ----------
    function : callable
    items : sequence
    workers : int, optional
        Processes (default: the cores, at most 2); 1 runs them here, one after the other.

    Returns
    -------
    list
        The values, in the order of ``items``. An exception of an item is raised here.
    """
    return forked_map_beside(function, items, lambda: None, workers)[0]


def forked_map_beside(function: Callable, items: Sequence, beside: Callable, workers: int | None = None
                      ) -> tuple[list, object]:
    """:func:`forked_map`, with ``beside()`` run in this process while the workers work.

    For work of this process that the workers do not need (writing a run's files while its
    figures are drawn). The workers are forked before ``beside`` starts, so they see nothing
    it does. If ``beside`` raises, the workers are stopped and its exception is raised.

    Parameters
    ----------
    function : callable
    items : sequence
    beside : callable
        Called once, without arguments.
    workers : int, optional
        Processes (default: the cores, at most 2); 1 runs ``beside`` and then the items here.

    Returns
    -------
    (list, object)
        The values of the items in their order, and the value of ``beside()``.
    """
    global _WORK
    items = list(items)
    workers = worker_count(workers, len(items))
    if workers <= 1:
        done = beside()
        return [function(item) for item in items], done
    _WORK = (function, items)
    try:
        # fork: the workers start with this process's imports, loaded modules and _WORK; no thread
        # of this process is running here (the compilers' threads have finished)
        pool = ProcessPoolExecutor(workers, mp_context=get_context("fork"), initializer=die_with_parent,
                                   initargs=(os.getpid(),))
        try:
            futures = [pool.submit(_apply, k) for k in range(len(items))]   # the workers start here
            done = beside()
            values = [f.result() for f in futures]
        except BaseException:
            kill_pool(pool)                   # Ctrl-C, SIGTERM, beside's error: no worker runs on for nothing
            raise
        pool.shutdown(wait=True)
        return values, done
    finally:
        _WORK = None


def simulate_many(scenarios: Mapping[str, object], cache: str | os.PathLike | None = None,
                  workers: int | None = None, reduce: Callable | None = None) -> dict:
    """Simulate every scenario, on up to ``workers`` processes.

    Parameters
    ----------
    scenarios : mapping of str to Scenario
        Runs by name; the result has the same keys in the same order.
    cache : path, optional
        Where the compiled bundles are.
    workers : int, optional
        Processes (default: the cores, at most 2); 1 runs them here, one after the other.
    reduce : callable, optional
        ``reduce(result)``, applied in the worker: only its value comes back.

    Returns
    -------
    dict
        name -> Result (or ``reduce(Result)``). An exception of a run is raised here.
    """
    from .simulate import simulate

    def run(scenario):
        result = simulate(scenario, cache=cache)
        return result if reduce is None else reduce(result)

    names = list(scenarios)
    return dict(zip(names, forked_map(run, [scenarios[n] for n in names], workers), strict=True))
