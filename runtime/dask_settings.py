"""Dask settings for clusters whose every task is a compute-bound campaign run.

A Dask worker samples its threads' stacks every 10 ms for the dashboard's
profile, its nanny polls the worker's memory ten times a second, and every
process ticks and monitors itself twice a second. On a campaign of 30-40 ms
runs these cost CPU that the runs need: measured on this project's 2-core
machine (``tests/benchmarks/bench_campaign.py``, 200 Case II runs), a
``LocalCluster`` with 2 workers ran 41-45 runs/s with Dask's defaults and
46.5-47.5 runs/s with :data:`COMPUTE_BOUND`, against 50-51 runs/s for the
local pool.

Nothing here is applied behind the user's back: pass :data:`COMPUTE_BOUND` to
``dask.config.set`` before making a ``LocalCluster``, or export
:func:`environment` in the shells that run ``dask scheduler`` and
``dask worker``. What is given up: the dashboard's profile page, and memory
limits acted on within 1 s instead of 0.1 s.
"""

from __future__ import annotations

__all__ = ["COMPUTE_BOUND", "environment"]

#: Dask configuration keys and values (see the module docstring for what each costs and buys).
COMPUTE_BOUND: dict = {
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.admin.tick.interval": "1s",
}


def environment(settings: dict | None = None) -> list[str]:
    """The settings as Dask's environment variables, one ``NAME=value`` per line, for ``dask worker`` shells.

    Parameters
    ----------
    settings : dict, optional
        Dotted Dask configuration keys -> values (default :data:`COMPUTE_BOUND`).

    Returns
    -------
    list of str
        ``DASK_A__B__C=value`` (Dask reads ``__`` as a level and ``_`` as ``-``).

    Examples
    --------
    >>> environment({"distributed.worker.profile.enabled": False})
    ['DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False']
    """
    settings = COMPUTE_BOUND if settings is None else settings
    return [f"DASK_{'__'.join(part.upper().replace('-', '_') for part in key.split('.'))}={value}"
            for key, value in settings.items()]
