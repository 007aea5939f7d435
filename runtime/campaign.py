"""Running a campaign: on local worker processes or a Dask cluster, one result file (xarray, netCDF).

Each worker process assembles the base closed loop once (the compiled bundle
is loaded by hash) and reuses its integrators for every run it is given; a
run only changes numbers. The code is generated before the campaign starts
(``auvrac campaign`` does it), never inside a worker: a worker of a Dask
cluster on another machine compiles the shipped sources into its own cache.

Every finished run is written at once to ``DIR/runs/NNNNNN.json``, so a killed
campaign loses only the runs in flight, and ``resume`` skips the ones done.
A run that raises is a row with status :data:`ERROR` and the message; a run
whose worker died is retried once, then recorded with :data:`LOST`. On Dask,
runs travel in chunks of up to :data:`CHUNK` (the scheduler's latency per task
is comparable with a run of Case II) that shrink towards the end
(:func:`guided_chunks`), each retried as a chunk. The
dataset (``DIR/NAME.nc``) has a ``run`` dimension with the factor values as
coordinates (named by their keys in the ``key`` attribute).
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import xarray as xr

from .campaign_file import Campaign, apply_overrides, check_unchanged
from .campaign_metrics import AXES, PER_AXIS, PER_PARAMETER, SCALARS, failed_metrics, run_metrics

__all__ = ["run_campaign", "run_one", "ERROR", "LOST", "load_runs", "to_dataset"]

#: Status of a run that raised (its message is the exception's).
ERROR = -10
#: Status of a run whose worker died twice.
LOST = -11

#: Runs per Dask task at most (fewer when there are few runs per worker).
CHUNK = 8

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
        except (OSError, ValueError, KeyError):
            continue
    return rows


def _tasks(campaign: Campaign, cache, settle_time, lyapunov, keep_every, n_parameters: int) -> list[dict]:
    return [{"index": i, "base": campaign.base, "overrides": campaign.overrides(i), "cache": cache,
             "settle_time": settle_time, "lyapunov": lyapunov, "n_parameters": n_parameters,
             "keep_every": keep_every} for i in range(campaign.size)]


def _local(tasks: list[dict], workers: int, on_row: Callable[[dict], None]) -> None:
    """A process pool; a pool broken by a dying worker is replaced, its runs retried once."""
    tries = {t["index"]: 0 for t in tasks}
    pending = list(tasks)
    while pending:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_one, t): t for t in pending}
            pending = []
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    task = futures.pop(fut)
                    try:
                        on_row(fut.result())
                    except BrokenProcessPool:
                        tries[task["index"]] += 1
                        if tries[task["index"]] > 1:
                            on_row({**failed_metrics(task["n_parameters"], LOST, "its worker process died twice"),
                                    "index": task["index"]})
                        else:
                            pending.append(task)


def run_chunk(tasks: list[dict]) -> list[dict]:
    """Several runs in one Dask task (amortises the scheduler's per-task latency).

    The first chunk of a worker process also undoes the nanny's fixed malloc trim threshold
    (:func:`runtime.malloc.relax_trimming`: 10 % of a run's time).
    """
    from .malloc import relax_trimming

    relax_trimming()
    return [run_one(t) for t in tasks]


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


def _dask(tasks: list[dict], client, on_row: Callable[[dict], None]) -> None:
    from distributed import as_completed

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    chunks = guided_chunks(tasks, workers)
    futures = client.map(run_chunk, chunks, pure=False, retries=1,
                         key=[f"auvrac-runs-{c[0]['index']}-{c[-1]['index']}-{id(c)}" for c in chunks])
    index = {f.key: c for f, c in zip(futures, chunks, strict=True)}
    for fut in as_completed(futures):
        chunk = index[fut.key]
        try:
            rows = fut.result()
        except Exception as exc:                 # the worker died twice (Dask's retry spent)
            rows = [{**failed_metrics(t["n_parameters"], LOST, f"lost on the cluster: {exc}"), "index": t["index"]}
                    for t in chunk]
        for row in rows:
            on_row(row)
        fut.release()


def run_campaign(campaign: Campaign, out: str | os.PathLike, workers: int | None = None, client: object | None = None,
                 resume: bool = False, cache: str | os.PathLike | None = None, settle_time: float = 20.0,
                 lyapunov: bool = True, keep_every: int = 0,
                 progress: Callable[[int, int, int], None] | None = None) -> xr.Dataset:
    """Run every run of ``campaign`` not yet done; return the campaign's dataset.

    Parameters
    ----------
    campaign : Campaign
    out : path
        Folder: ``runs/`` (one JSON per finished run) and ``NAME.nc``.
    workers : int, optional
        Local worker processes (default: the cores). Ignored with ``client``.
    client : dask.distributed.Client, optional
        Run on this cluster instead.
    resume : bool
        Skip the runs already in ``out/runs`` (otherwise they must not exist).
    cache : path, optional
    settle_time : float
        s, for the "after settling" metrics.
    lyapunov : bool
        Compute the along-run Lyapunov margin of every run.
    keep_every : int
        Keep trajectories (e, tau) decimated by this factor (0: none).
    progress : callable, optional
        ``progress(done, failed, total)`` after every run.

    Returns
    -------
    xarray.Dataset
    """
    out = Path(out)
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    done = load_runs(runs_dir)
    if done and not resume:
        from auvrac.core.errors import OutputPathError

        raise OutputPathError(f"{runs_dir} already holds {len(done)} runs", "pass --resume to continue the "
                              "campaign, or choose another --out")
    from .closed_loop import build_closed_loop

    check_unchanged(campaign.base)               # before any run: every run is built from its document
    adapted = build_closed_loop(campaign.base, cache).adapted
    tasks = [t for t in _tasks(campaign, cache, settle_time, lyapunov, keep_every, len(adapted))
             if t["index"] not in done]
    failed = sum(1 for r in done.values() if r["status"] != 0)
    count = [len(done), failed]

    def on_row(row: dict) -> None:
        _write_row(runs_dir, row)
        done[row["index"]] = _jsonable(row)
        count[0] += 1
        count[1] += row["status"] != 0
        if progress is not None:
            progress(count[0], count[1], campaign.size)

    if tasks:
        if client is not None:
            _dask(tasks, client, on_row)
        else:
            _local(tasks, max(1, workers or os.cpu_count() or 1), on_row)
    ds = to_dataset(campaign, done, adapted)      # the rows read at the start and those written since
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
        data[name] = xr.Variable(("run", "axis"), np.array([rows[i][name] for i in index], float), {"units": unit})
    for name, unit in PER_PARAMETER.items():
        data[name] = xr.Variable(("run", "parameter"), np.array([rows[i][name] for i in index], float),
                                 {"units": unit})
    data["message"] = xr.Variable(("run",), np.array([rows[i]["message"] for i in index], dtype=str))
    if "trajectory" in first:
        n_t = max(len(rows[i].get("trajectory", {}).get("t", [])) for i in index)
        E = np.full((index.size, 6, n_t), np.nan)
        T = np.full((index.size, 6, n_t), np.nan)
        tt = np.full(n_t, np.nan)
        for i in index:
            tr = rows[i].get("trajectory")
            if tr:
                n = len(tr["t"])
                E[i, :, :n], T[i, :, :n] = tr["e"], tr["tau"]
                if n == n_t:
                    tt = np.array(tr["t"])
        data["e"] = xr.Variable(("run", "axis", "time"), E, {"units": "m, rad"})
        data["tau"] = xr.Variable(("run", "axis", "time"), T, {"units": "N, N m"})
    coords = {"run": index, "axis": list(AXES)}
    if "trajectory" in first:
        coords["time"] = tt
    coords["parameter"] = list(parameters)
    for key, values in campaign.values.items():
        coords[_coord_name(key)] = xr.Variable(("run",), values, {"key": key})
    attrs = {"campaign": campaign.name, "description": campaign.description, "base": campaign.base.name,
             "campaign_file": json.dumps(campaign.document, default=str),
             "status_codes": "0 success; <0 integrator failure (-1), interrupted (-2), run raised (-10), "
                             "worker lost (-11); >0 stopped at a guard (see auvrac.runtime.result.STATUS)"}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _write_netcdf(ds, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    ds.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, path)
