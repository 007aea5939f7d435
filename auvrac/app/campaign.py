"""Glue of `auvrac campaign`: generate the base closed loop once, then run the campaign (runtime).

With :mod:`auvrac.app.cli`, :mod:`auvrac.app.pipeline`, :mod:`auvrac.app.study` and
:mod:`auvrac.app.export`, one of the modules that import both stages.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from auvrac.core.errors import BadInputError
from auvrac.core.output_paths import check_output_folder

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["run_campaign"]


class _Bar:
    """tqdm bar on stderr: done / failed / remaining and the time left."""

    def __init__(self, total: int, name: str) -> None:
        import sys

        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=name, unit="run", file=sys.stderr, leave=False, delay=1.0)

    def __call__(self, done: int, failed: int, total: int) -> None:
        self.bar.n = done
        self.bar.set_postfix(failed=failed, remaining=total - done, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's own log (its reconnection attempts and their tracebacks) off while our client runs:
    a lost scheduler or worker is reported once, as a :class:`~auvrac.core.errors.ClusterError`."""
    import logging

    names = ["distributed", *(n for n in logging.root.manager.loggerDict if n.startswith("distributed."))]
    loggers = [logging.getLogger(n) for n in names]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)


def run_campaign(campaign: str | os.PathLike | object, client: object | None = None,
                 out: str | os.PathLike | None = None, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False, cache: str | os.PathLike | None = None,
                 keep_every: int = 0, lyapunov: bool = True, log: Callable[[str], None] | None = None,
                 progress: bool = False, connect_timeout: float = 10.0, worker_timeout: float = 60.0) -> xr.Dataset:
    """Run a campaign: a shipped name, a ``.toml`` path or a loaded Campaign.

    Parameters
    ----------
    campaign : str, path or Campaign
    client : dask.distributed.Client, optional
        Run on this cluster.
    out : path, optional
        Output folder (default ``campaigns/NAME``).
    workers : int, optional
        Local worker processes (without a client or scheduler).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:port``); a client is opened on it.
    connect_timeout : float
        s to wait for ``scheduler`` to answer, and again for its first worker (a clear error, before
        any run).
    worker_timeout : float
        s the cluster may be without workers during the campaign before it stops (exit 2; the
        finished runs are kept for ``resume``).
    resume : bool
        Skip the runs already in ``out``.
    cache : path, optional
    keep_every : int
        Keep trajectories at every k-th output (0: none).
    lyapunov : bool
        Compute each run's along-run Lyapunov margin.
    log : callable, optional
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    xarray.Dataset
        Also written to ``out/NAME.nc`` (``attrs["written_to"]``).

    Examples
    --------
    >>> from auvrac import run_campaign                      # doctest: +SKIP
    >>> ds = run_campaign("rho-sweep", workers=2)            # doctest: +SKIP
    >>> ds["rms_error_after_settling"].sel(dof="roll")      # doctest: +SKIP
    """
    from auvrac.app.pipeline import ensure_scenario
    from auvrac.runtime.campaign import run_campaign as _run
    from auvrac.runtime.campaign_file import Campaign, load_campaign

    if scheduler is not None:
        from auvrac.runtime.campaign_cluster import check_address

        check_address(scheduler)                 # before anything is loaded or generated
    c = campaign if isinstance(campaign, Campaign) else load_campaign(campaign)
    ensure_scenario(c.base, cache=cache, log=log)
    out = Path(out) if out is not None else Path("campaigns") / c.name
    check_output_folder(out, "campaign folder")   # before a cluster is asked for anything
    owned = None
    if client is None and scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise BadInputError("--scheduler needs Dask distributed", "pip install 'auvrac[campaign]'") from None
        from auvrac.runtime.campaign_cluster import open_client

        owned = client = open_client(scheduler, connect_timeout)
    bar = _Bar(c.size, c.name) if progress else None
    quiet = _quiet_dask() if owned is not None else contextlib.nullcontext()
    try:
        with quiet:
            ds = _run(c, out, workers=workers, client=client, resume=resume, cache=cache, lyapunov=lyapunov,
                      keep_every=keep_every, progress=bar, log=log, worker_timeout=worker_timeout)
    finally:
        if bar is not None:
            bar.close()
        if owned is not None:
            with _quiet_dask():
                owned.close()
    ds.attrs["written_to"] = str(out / f"{c.name}.nc")
    return ds
