"""The layout of a campaign's netCDF result, and the reader that brings older files up to it.

Since auvrac 0.4 a campaign's file is laid out as a single run's (:mod:`~auvrac.runtime.result_dataset`)
with a ``run`` dimension in front: per-axis metrics are (run, dof), the kept trajectories
``e`` and ``tau`` are (run, time, dof), and the six axes are the coordinate ``dof``
(x, y, z, roll, pitch, yaw). Files of auvrac 0.3 called that dimension ``axis`` and stored
the trajectories as (run, axis, time); :func:`open_campaign` reads both and returns the
current layout, so ``ds.sel(dof="roll")`` works on either. To convert an old file for good:
``open_campaign(old).to_netcdf(new, engine="h5netcdf")``.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["CAMPAIGN_LAYOUT", "open_campaign", "upgrade"]

#: The ``auvrac_layout`` attribute of a campaign file in the current layout.
CAMPAIGN_LAYOUT = "run, time, dof"


def upgrade(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` in the current layout: ``axis`` renamed ``dof``, time before dof (a file of auvrac 0.3).

    Parameters
    ----------
    ds : xarray.Dataset
        A campaign's dataset, of either layout.
    """
    if "axis" not in ds.dims:
        return ds
    ds = ds.rename({"axis": "dof"})
    order = [d for d in ("run", "time", "dof", "parameter") if d in ds.dims]
    ds = ds.transpose(*order, ...)
    return ds.assign_attrs(auvrac_layout=CAMPAIGN_LAYOUT)


def open_campaign(path: str | os.PathLike) -> xr.Dataset:
    """A campaign's result file, loaded, in the current layout.

    Parameters
    ----------
    path : path
        ``NAME.nc`` written by ``auvrac campaign``.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return upgrade(ds.load())
