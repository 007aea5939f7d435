"""Running a campaign: on local worker processes or a Dask cluster, one result file (xarray, netCDF).

Each worker process assembles the base closed loop once (the compiled bundle
is loaded by hash) and reuses its integrators for every run it is given; a
run only changes numbers. The code is generated before the campaign starts
(``auvrac campaign`` does it), never inside a worker: a worker of a Dask
cluster on another machine compiles the shipped sources into its own cache.

The output folder has one writer (:mod:`auvrac.core.output_lock`) and records
what its rows belong to (:mod:`~auvrac.runtime.campaign_identity`). Every finished
run is written at once to ``DIR/runs/NNNNNN.json`` with that identity, so a killed
campaign loses only the runs in flight, and ``resume`` runs only what is missing,
damaged, of another campaign, or lost with a worker. A run that raises is a row with
status :data:`ERROR` and the message; a run whose worker died is retried once, then
recorded with :data:`LOST`. Local workers die with the campaign
(:mod:`~auvrac.runtime.campaign_pool`); on Dask every wait is bounded
(:mod:`~auvrac.runtime.campaign_cluster`). The dataset (``DIR/NAME.nc``) has a ``run``
dimension with the factor values as coordinates (named by their keys in the ``key``
attribute); it is written only if the disk has room for it, and never half.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import xarray as xr

from auvrac.core.errors import DiskFullError, disk_full

from .campaign_file import Campaign, apply_overrides, check_unchanged
from .campaign_identity import campaign_identity, check_folder, write_manifest
from .campaign_metrics import AXES, PER_AXIS, PER_PARAMETER, SCALARS, failed_metrics, run_metrics
from .campaign_result import CAMPAIGN_LAYOUT

__all__ = ["run_campaign", "run_one", "ERROR", "LOST", "load_runs", "to_dataset", "valid_row"]

#: Status of a run that raised (its message is the exception's).
ERROR = -10
#: Status of a run whose worker died twice.
LOST = -11

_LOOPS: dict = {}


def _closed_loop(scenario, cache):
    """The run's closed loop, sharing compiled functions and integrators with earlier runs of this process."""
    from .closed_loop import ClosedLoop, build_closed_loop

    loop = build_closed_loop(scenario, cache)
    key = (loop.bundle.manifest["hash"], loop.model.manifest["hash"], str(cache))
    if key in _LOOPS:
        loop = ClosedLoop(**{**loop.__dict__, "functions": _LOOPS[key]})
    else:
        _LOOPS[key] = loop.functions
    return loop


def run_one(task: dict) -> dict:
    """One run of a campaign (what a worker executes): its metrics, never an exception.

    Parameters
    ----------
    task : dict
        ``index``, ``base`` (Scenario), ``overrides``, ``cache``, ``settle_time``,
        ``lyapunov``, ``n_parameters``, ``keep_every`` (0: no trajectories).
    """
    from .simulate import simulate

    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="auvrac-run-") as work:
            # (the base is checked once, by run_campaign, not again for every run)
            scenario = apply_overrides(task["base"], task["overrides"], workdir=work, check=False)
            loop = _closed_loop(scenario, task["cache"])
            result = simulate(scenario, closed_loop=loop)
            out = run_metrics(result, task["settle_time"], task["lyapunov"])
            if task["keep_every"]:
                k = task["keep_every"]
                out["trajectory"] = {"t": result.t[::k].tolist(), "e": result["e"][:, ::k].tolist(),
                                     "tau": result["tau"][:, ::k].tolist()}
    except Exception as exc:                     # a failed run is a row, not a crashed campaign
        out = failed_metrics(task["n_parameters"], ERROR, f"{type(exc).__name__}: {exc}",
                             time.perf_counter() - started)
    out["index"] = task["index"]
    return out


def _jsonable(row: dict) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in row.items()}


def _write_row(runs_dir: Path, row: dict) -> None:
    from .build import atomic_write

    atomic_write(runs_dir / f"{row['index']:06d}.json", json.dumps(_jsonable(row), allow_nan=True))


def load_runs(runs_dir: str | os.PathLike) -> dict[int, dict]:
    """The finished runs in ``runs_dir`` (unreadable files, e.g. from a kill, are ignored).

    Parameters
    ----------
    runs_dir : str | os.PathLike
    """
    rows = {}
    for path in sorted(Path(runs_dir).glob("*.json")):
        try:
            row = json.loads(path.read_text())
            rows[int(row["index"])] = row
        except (OSError, ValueError, KeyError, TypeError):     # a kill's, a disk's or a hand's damage
            continue
    return rows


def run_chunk(tasks: list[dict]) -> list[dict]:
    """Several runs in one Dask task (amortises the scheduler's per-task latency).

    The first chunk of a worker process also undoes the nanny's fixed malloc trim threshold
    (:func:`runtime.malloc.relax_trimming`: 10 % of a run's time).
    """
    from .malloc import relax_trimming

    relax_trimming()
    return [run_one(t) for t in tasks]


def _lost_row(task: dict, message: str) -> dict:
    return {**failed_metrics(task["n_parameters"], LOST, message), "index": task["index"]}


def valid_row(row: object, identity: str, n_parameters: int) -> bool:
    """Whether ``row`` is a complete row of the campaign of ``identity`` (a LOST row is not: it runs again).

    Parameters
    ----------
    row : object
        As read from ``runs/NNNNNN.json``.
    identity : str
        The campaign's identity (:func:`~auvrac.runtime.campaign_identity.campaign_identity`).
    n_parameters : int
        Adapted parameters (the length of the per-parameter metrics).
    """
    if not isinstance(row, dict) or row.get("identity") != identity or row.get("status") == LOST:
        return False
    try:
        return (all(k in row for k in (*SCALARS, "message", "index")) and isinstance(row["message"], str)
                and all(len(row[k]) == len(AXES) for k in PER_AXIS)
                and all(len(row[k]) == n_parameters for k in PER_PARAMETER))
    except TypeError:
        return False


def _code_identity(loop) -> dict:
    from auvrac import __version__

    return {"closed_loop": loop.bundle.manifest["hash"], "model": loop.model.manifest["hash"], "auvrac": __version__}


def run_campaign(campaign: Campaign, out: str | os.PathLike, workers: int | None = None, client: object | None = None,
                 resume: bool = False, cache: str | os.PathLike | None = None, settle_time: float = 20.0,
                 lyapunov: bool = True, keep_every: int = 0,
                 progress: Callable[[int, int, int], None] | None = None,
                 log: Callable[[str], None] | None = None, worker_timeout: float = 60.0) -> xr.Dataset:
    """Run every run of ``campaign`` not yet done; return the campaign's dataset.

    Parameters
    ----------
    campaign : Campaign
    out : path
        Folder: ``campaign.json`` (the identity), ``runs/`` (one JSON per finished run), ``NAME.nc``.
    workers : int, optional
        Local worker processes (default: the cores; at most the runs to do). Ignored with ``client``.
    client : dask.distributed.Client, optional
        Run on this cluster instead.
    resume : bool
        Keep the runs already in ``out/runs`` that belong to this campaign (otherwise the folder
        must hold no campaign).
    cache : path, optional
    settle_time : float
        s, for the "after settling" metrics.
    lyapunov : bool
        Compute the along-run Lyapunov margin of every run.
    keep_every : int
        Keep trajectories (e, tau) decimated by this factor (0: none).
    progress : callable, optional
        ``progress(done, failed, total)`` after every run.
    log : callable, optional
        Told how many earlier rows are run again, and why.
    worker_timeout : float
        s a Dask cluster may be without workers before the campaign stops (exit 2).

    Returns
    -------
    xarray.Dataset
    """
    from auvrac.core.output_lock import hold_folder

    from .campaign_pool import check_workers

    n_workers = check_workers(workers) if client is None else 0
    with hold_folder(out, f"campaign {campaign.name}"):
        return _run_held(campaign, Path(out), n_workers, client, resume, cache,
                         {"settle_time": settle_time, "lyapunov": lyapunov, "keep_every": keep_every},
                         progress, log or (lambda message: None), worker_timeout)


def _kept_rows(runs_dir: Path, identity: dict, resume: bool, out: Path, n_parameters: int, size: int,
               log) -> dict:
    """The rows of ``runs_dir`` this campaign keeps (after the folder is checked to be its own)."""
    existing = load_runs(runs_dir)
    files = sum(1 for _ in runs_dir.glob("*.json"))
    check_folder(out, identity, resume, files > 0)
    kept = {i: r for i, r in existing.items() if valid_row(r, identity["identity"], n_parameters) and i == r["index"]
            and 0 <= i < size}
    lost = sum(1 for r in existing.values() if isinstance(r, dict) and r.get("status") == LOST)
    if files > len(kept):
        log(f"running {files - len(kept)} earlier runs again ({lost} lost with their worker, "
            f"{files - len(kept) - lost} damaged or not of this campaign)")
    return kept


def _run_held(campaign, out, n_workers, client, resume, cache, options, progress, log, worker_timeout):
    from .build import remove_stale_temporaries
    from .campaign_pool import guided_chunks, run_locally
    from .closed_loop import build_closed_loop

    check_unchanged(campaign.base)               # before any run: every run is built from its document
    loop = build_closed_loop(campaign.base, cache)
    identity = campaign_identity(campaign, options, _code_identity(loop))
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(runs_dir, older_than=0.0)     # the folder is ours: no other writer is alive
    done = _kept_rows(runs_dir, identity, resume, out, len(loop.adapted), campaign.size, log)
    write_manifest(out, identity, campaign.name, campaign.size)
    tasks = [{"index": i, "base": campaign.base, "overrides": campaign.overrides(i), "cache": cache,
              "n_parameters": len(loop.adapted), **options} for i in range(campaign.size) if i not in done]
    count = [len(done), sum(1 for r in done.values() if r["status"] != 0)]

    def on_row(row: dict) -> None:
        row = {**_jsonable(row), "identity": identity["identity"]}
        _write_row(runs_dir, row)
        done[row["index"]] = row
        count[0] += 1
        count[1] += row["status"] != 0
        if progress is not None:
            progress(count[0], count[1], campaign.size)

    if tasks and client is not None:
        from .campaign_cluster import run_on_cluster, scheduler_identity

        workers = len(scheduler_identity(client.scheduler.address, 10.0).get("workers", {}))
        run_on_cluster(guided_chunks(tasks, max(1, workers)), client, run_chunk, on_row, _lost_row, worker_timeout)
    elif tasks:
        run_locally(tasks, n_workers, run_one, on_row, _lost_row)
    ds = to_dataset(campaign, done, loop.adapted)      # the rows read at the start and those written since
    ds.attrs["identity"] = identity["identity"]
    _write_netcdf(ds, out / f"{campaign.name}.nc")
    return ds


def _coord_name(key: str) -> str:
    return "factor_" + "".join(c if c.isalnum() else "_" for c in key)


def to_dataset(campaign: Campaign, rows: dict[int, dict], parameters: list[str]) -> xr.Dataset:
    """The campaign's rows as an xarray Dataset (dimension ``run``; factors as coordinates).

    Parameters
    ----------
    campaign : Campaign
    rows : dict
        Run index to its metrics (:func:`load_runs`).
    parameters : list of str
        Names of the adapted parameters (the ``parameter`` coordinate).
    """
    import xarray as xr

    index = np.arange(campaign.size)
    missing = [i for i in index if i not in rows]
    if missing:
        raise ValueError(f"{len(missing)} runs have no result (first: {missing[0]})")
    first = next(iter(rows.values()))
    data = {}
    for name, unit in SCALARS.items():
        values = np.array([rows[i][name] if rows[i][name] is not None else np.nan for i in index], float)
        data[name] = xr.Variable(("run",), values.astype(int) if name == "status" else values, {"units": unit})
    for name, unit in PER_AXIS.items():
        data[name] = xr.Variable(("run", "dof"), np.array([rows[i][name] for i in index], float), {"units": unit})
    for name, unit in PER_PARAMETER.items():
        data[name] = xr.Variable(("run", "parameter"), np.array([rows[i][name] for i in index], float),
                                 {"units": unit})
    data["message"] = xr.Variable(("run",), np.array([rows[i]["message"] for i in index], dtype=str))
    if "trajectory" in first:
        n_t = max(len(rows[i].get("trajectory", {}).get("t", [])) for i in index)
        E = np.full((index.size, n_t, 6), np.nan)              # (run, time, dof), as a run's file has them
        T = np.full((index.size, n_t, 6), np.nan)
        tt = np.full(n_t, np.nan)
        for i in index:
            tr = rows[i].get("trajectory")
            if tr:
                n = len(tr["t"])
                E[i, :n], T[i, :n] = np.asarray(tr["e"]).T, np.asarray(tr["tau"]).T
                if n == n_t:
                    tt = np.array(tr["t"])
        from .result_dataset import SIGNAL_UNITS

        for name, values in (("e", E), ("tau", T)):       # the units and names of a single run's file
            units, long_name = SIGNAL_UNITS[name]
            data[name] = xr.Variable(("run", "time", "dof"), values, {"units": units, "long_name": long_name})
    coords = {"run": index, "dof": list(AXES)}
    if "trajectory" in first:
        coords["time"] = xr.Variable(("time",), tt, {"units": "s", "long_name": "time since the run started"})
    coords["parameter"] = list(parameters)
    for key, values in campaign.values.items():
        coords[_coord_name(key)] = xr.Variable(("run",), values, {"key": key})
    attrs = {"Conventions": "CF-1.10", "angles": "rad", "auvrac_layout": CAMPAIGN_LAYOUT,
             "campaign": campaign.name, "description": campaign.description, "base": campaign.base.name,
             "campaign_file": json.dumps(campaign.document, default=str),
             "status_codes": "0 success; <0 integrator failure (-1), interrupted (-2), run raised (-10), "
                             "worker lost (-11); >0 stopped at a guard (see auvrac.runtime.result.STATUS)"}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _write_netcdf(ds, path: Path) -> None:
    """Write ``ds`` to ``path`` whole or not at all: refused up front if the disk (or the file-size
    limit) has no room for it, its temporary removed whatever happens."""
    import resource

    needed = int(ds.nbytes * 1.2) + (1 << 20)              # HDF5's metadata and chunk index
    free = shutil.disk_usage(path.parent).free
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if needed > free or (limit != resource.RLIM_INFINITY and needed > limit):
        room = free if needed > free else limit
        raise DiskFullError(f"no room for the campaign's result {path} (about {needed / 1e6:.1f} MB, "
                            f"{room / 1e6:.1f} MB left); the runs are kept in {path.parent / 'runs'}",
                            "free space (or raise the quota or the file-size limit) and rerun with --resume, "
                            "which only writes the result")
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        full = disk_full(exc, f"the campaign's result {path}")
        if full is not None:
            raise full from None
        raise
