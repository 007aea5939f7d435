"""Many independent runs on the machine's cores: a process pool of :func:`simulate` calls.

The study's runs (the paper's cases, the actuator and excitation runs, the baselines
and their Monte Carlo) do not depend on one another. :func:`simulate_many` runs
them in forked worker processes, each loading the compiled bundles it needs once
(by hash, from the cache: the code must be generated and compiled before, as for
a campaign). A worker returns the Result itself (about 5 MB for a 2,001-point run
of Case II) or, with ``reduce``, only what the caller keeps of it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from auvrac.cores import worker_count

__all__ = ["simulate_many"]


def _run(job: tuple):
    from .simulate import simulate

    scenario, cache, reduce = job
    result = simulate(scenario, cache=cache)
    return result if reduce is None else reduce(result)


def simulate_many(scenarios: Mapping[str, object], cache=None, workers: int | None = None,
                  reduce: Callable | None = None) -> dict:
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
        ``reduce(result)``, applied in the worker: only its value comes back. A function
        of a module (it is sent to the worker by name).

    Returns
    -------
    dict
        name -> Result (or ``reduce(Result)``). An exception of a run is raised here.
    """
    names = list(scenarios)
    workers = worker_count(workers, len(names))
    jobs = [(scenarios[n], None if cache is None else str(cache), reduce) for n in names]
    if workers <= 1:
        return {n: _run(job) for n, job in zip(names, jobs, strict=True)}
    # fork: the workers start with this process's imports and loaded modules; no thread of
    # this process is running here (the compilers' threads have finished)
    with ProcessPoolExecutor(workers, mp_context=get_context("fork")) as pool:
        return dict(zip(names, pool.map(_run, jobs), strict=True))
