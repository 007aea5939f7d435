"""Loading a saved run: :func:`load_result` reads the netCDF file :meth:`Result.save
<auvrac.runtime.result.Result.save>` writes (:mod:`~auvrac.runtime.result_dataset`), or the NPZ +
JSON pair of auvrac 0.3, and gives back the :class:`~auvrac.runtime.result.Result`."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvrac.core.errors import BadInputError

from .result import Result

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["load_result", "from_dataset"]


def from_dataset(ds: xr.Dataset) -> Result:
    """The :class:`~auvrac.runtime.result.Result` a Dataset of :func:`to_dataset` holds.

    Parameters
    ----------
    ds : xarray.Dataset

    Raises
    ------
    BadInputError
        If ``ds`` is not an auvrac run's result.
    """
    missing = [k for k in ("status", "message", "metadata", "stats", "failure") if k not in ds.attrs]
    if missing or "y" not in ds or "time" not in ds.coords:
        raise BadInputError(f"not an auvrac run's result (no {', '.join(missing or ['y'])})",
                            "give a .nc file `auvrac simulate` wrote")
    signals = {}
    for name, var in ds.data_vars.items():
        axis = var.attrs.get("auvrac_time_axis")
        signals[name] = var.values if axis is None else np.moveaxis(var.values, 0, int(axis))
    y = signals.pop("y")
    state_names = [str(s) for s in ds.coords["state"].values] if "state" in ds.coords else []
    return Result(t=ds["time"].values, y=y, status=int(ds.attrs["status"]), message=str(ds.attrs["message"]),
                  signals=signals, stats=json.loads(ds.attrs["stats"]), metadata=json.loads(ds.attrs["metadata"]),
                  state_names=state_names, failure=json.loads(ds.attrs["failure"]))


def load_result(path: str | os.PathLike) -> Result:
    """Load a run that :meth:`Result.save <auvrac.runtime.result.Result.save>` wrote.

    Parameters
    ----------
    path : path
        ``NAME.nc``; or, for results of earlier versions, ``NAME.npz`` beside its ``NAME.json``.

    Returns
    -------
    Result
        As :func:`~auvrac.runtime.simulate.simulate` returned it.

    Raises
    ------
    BadInputError
        If the file is missing, unreadable or not an auvrac result.
    """
    path = Path(path)
    if not path.is_file():
        raise BadInputError(f"{path} does not exist" if not path.exists() else f"{path} is not a file",
                            "give a .nc file `auvrac simulate` wrote")
    if path.suffix == ".npz":
        return _load_npz(path)
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except (OSError, ValueError) as exc:
        raise BadInputError(f"{path} cannot be read as a result ({type(exc).__name__}: {str(exc)[:200]})",
                            "give a .nc file `auvrac simulate` wrote") from None
    try:
        return from_dataset(ds)
    except BadInputError as exc:
        raise BadInputError(f"{path}: {exc.problem}", exc.fix) from None


def _load_npz(path: Path) -> Result:
    """A result of the NPZ + JSON pair (what auvrac 0.3 and earlier wrote)."""
    try:
        meta = json.loads(path.with_suffix(".json").read_text())
        with np.load(path) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError) as exc:
        raise BadInputError(f"{path} (with its .json) cannot be read as a result: {exc}",
                            "give the .npz beside the .json `auvrac simulate` wrote") from None
    keys = ("status", "message", "stats", "failure", "state_names", "status_text", "success", "arrays", "csv_units")
    t = arrays.pop("t")
    return Result(t=t, y=np.empty((0, t.size)), status=int(meta["status"]), message=meta["message"],
                  signals=arrays, stats=meta["stats"], metadata={k: v for k, v in meta.items() if k not in keys},
                  state_names=meta.get("state_names", []), failure=meta.get("failure"))
