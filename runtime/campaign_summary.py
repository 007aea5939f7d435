"""What a campaign found: a table of metric distributions, and figures (ECDFs, metric against factor)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.figure import Figure

__all__ = ["summary_table", "summary_figures", "fig_ecdf", "fig_against_factor", "success", "fig_rho_sweep",
           "rho_sweep_table"]

#: Metrics shown, with how to reduce them to one number per run and the unit shown.
SHOWN = {
    "max depth error after settling, m": ("max_error_after_settling", 2, 1.0),
    "max yaw error after settling, deg": ("max_error_after_settling", 5, 180 / np.pi),
    "RMS roll error after settling, deg": ("rms_error_after_settling", 3, 180 / np.pi),
    "peak force, kN": ("peak_force", None, 1e-3),
    "RMS force, kN": ("rms_force", None, 1e-3),
    "peak moment, kN m": ("peak_moment", None, 1e-3),
    "Lyapunov margin (relative)": ("lyapunov_margin_relative", None, 1.0),
    "wall time, ms": ("wall_time", None, 1e3),
}


def _values(ds, name: str) -> np.ndarray:
    var, axis, scale = SHOWN[name]
    v = ds[var].values
    return (v[:, axis] if axis is not None else v) * scale


def success(ds: xr.Dataset, max_position_m: float = 0.05, max_attitude_deg: float = 2.0) -> np.ndarray:
    """Per run: reached the end, and every error after settling within the bounds.

    Parameters
    ----------
    ds : xarray.Dataset
        A campaign's result.
    max_position_m : float
        m, on x, y, z.
    max_attitude_deg : float
        deg, on roll, pitch, yaw.
    """
    e = ds["max_error_after_settling"].values
    with np.errstate(invalid="ignore"):
        ok = (ds["status"].values == 0) & np.all(e[:, :3] <= max_position_m, axis=1) & np.all(
            e[:, 3:] <= np.deg2rad(max_attitude_deg), axis=1)
    return ok


def summary_table(ds: xr.Dataset, max_position_m: float = 0.05, max_attitude_deg: float = 2.0) -> str:
    """A Markdown table: runs, failures, success rate, and quantiles of the metrics.

    Parameters
    ----------
    ds : xarray.Dataset
        A campaign's result.
    max_position_m, max_attitude_deg : float
        The errors after settling a successful run stays within, m and deg.
    """
    ok = success(ds, max_position_m, max_attitude_deg)
    status = ds["status"].values
    lines = [f"{ds.attrs.get('campaign', '')}: {status.size} runs, {int(np.sum(status != 0))} stopped early or "
             f"failed; success (reached the end, errors after settling <= {max_position_m:g} m and "
             f"{max_attitude_deg:g} deg on every axis): {ok.mean():.1%}", "",
             "| metric | min | 5 % | median | 95 % | max |", "|---|---|---|---|---|---|"]
    for name in SHOWN:
        v = _values(ds, name)
        v = v[np.isfinite(v)]
        if v.size == 0:
            continue
        q = np.quantile(v, [0, 0.05, 0.5, 0.95, 1])
        lines.append(f"| {name} | " + " | ".join(f"{x:.4g}" for x in q) + " |")
    return "\n".join(lines) + "\n"


def summary_figures(ds: xr.Dataset, out: str | os.PathLike, max_position_m: float = 0.05,
                    max_attitude_deg: float = 2.0, workers: int | None = None) -> list[Path]:
    """ECDFs of the metrics, each metric against each factor, and the success rate against each factor.

    Parameters
    ----------
    ds : xarray.Dataset
        A campaign's result.
    out : path
        Folder for the PNG files.
    max_position_m, max_attitude_deg : float
        The success criterion (see :func:`success`).
    workers : int, optional
        Processes drawing the figures (:func:`auvrac.runtime.plots.save_figures`).

    Returns
    -------
    list of Path
        PNG files written into ``out``.
    """
    from .plots import save_figures

    out = Path(out)
    ok = success(ds, max_position_m, max_attitude_deg)
    jobs = {out / "ecdf.png": (fig_ecdf, (ds,))}
    for c in (c for c in ds.coords if c.startswith("factor_")):
        jobs[out / f"against_{c.removeprefix('factor_')}.png"] = (fig_against_factor, (ds, c, ok))
    return save_figures(jobs, workers)


def _grid():
    """A 2 x 4 grid of panels with fixed margins, wide enough for the tick labels (10 pt) and the
    axis labels (8 pt; the metric's name is the panel's title, so tick labels of any width leave it
    whole). The constrained layout measured every tick label several times per draw: the 11
    figures of case2-montecarlo took 18.7 and 19.7 s with it, 8.5 and 11.7 s with this grid
    (alternate runs, one process)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(13, 6))
    fig.subplots_adjust(left=0.06, right=0.985, bottom=0.085, top=0.9, wspace=0.4, hspace=0.38)
    return fig, axes


def fig_ecdf(ds: xr.Dataset) -> Figure:
    """The empirical CDF of each metric of :data:`SHOWN` over the campaign's runs.

    Parameters
    ----------
    ds : xarray.Dataset
    """
    fig, axes = _grid()
    for ax, name in zip(axes.ravel(), SHOWN, strict=False):
        v = np.sort(_values(ds, name)[np.isfinite(_values(ds, name))])
        if v.size:
            ax.step(v, np.arange(1, v.size + 1) / v.size, where="post")
        ax.set_xlabel(name, fontsize=8)
        ax.set_ylabel("fraction of runs", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{ds.attrs.get('campaign', '')}: empirical CDFs over {ds.sizes['run']} runs")
    return fig


def fig_against_factor(ds: xr.Dataset, coord: str, ok: np.ndarray) -> Figure:
    """Each metric against one factor, and the success rate in bins of it.

    Parameters
    ----------
    ds : xarray.Dataset
    coord : str
        The factor's coordinate (``factor_...``).
    ok : ndarray of bool
        Success per run (:func:`success`).
    """
    names = list(SHOWN)
    x = ds[coord].values
    key = ds[coord].attrs.get("key", coord)
    log = np.all(x > 0) and x.max() / max(x.min(), 1e-300) > 100
    fig, axes = _grid()
    for ax, name in zip(axes.ravel()[:-1], names[:-1], strict=False):
        ax.plot(x, _values(ds, name), ".", ms=3)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel(key, fontsize=8)
        if log:
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
    ax = axes.ravel()[-1]
    edges = np.unique(np.quantile(x, np.linspace(0, 1, min(8, np.unique(x).size) + 1)))
    if edges.size > 1:
        bins = np.clip(np.digitize(x, edges[1:-1]), 0, edges.size - 2)
        rate = [ok[bins == b].mean() if np.any(bins == b) else np.nan for b in range(edges.size - 1)]
        ax.step(edges, [*rate, rate[-1]], where="post")
        if log:
            ax.set_xscale("log")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("success rate", fontsize=8)
    ax.set_xlabel(key, fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{ds.attrs.get('campaign', '')}: metrics against {key}")
    return fig


def fig_rho_sweep(ds: xr.Dataset) -> Figure:
    """RMS attitude error after settling against rho (mean and range over the seeds), log-log.

    Parameters
    ----------
    ds : xarray.Dataset
        A campaign varying ``controller.rho``.
    """
    import matplotlib.pyplot as plt

    rho = ds["factor_controller_rho"].values
    levels = np.unique(rho)
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    for k, axis in ((3, "roll"), (4, "pitch"), (5, "yaw")):
        v = ds["rms_error_after_settling"].values[:, k] * 180 / np.pi
        mean = np.array([v[rho == r].mean() for r in levels])
        lo = np.array([v[rho == r].min() for r in levels])
        hi = np.array([v[rho == r].max() for r in levels])
        ax.loglog(levels, mean, "o-", label=axis)
        ax.fill_between(levels, lo, hi, alpha=0.2)
    ax.set_xlabel("rho (attenuation level)")
    ax.set_ylabel("RMS error after settling, deg")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.suptitle("Case I: noise attenuation against rho (mean and range over noise seeds)")
    return fig


def rho_sweep_table(ds: xr.Dataset) -> list[dict]:
    """Per rho: the RMS attitude errors after settling (deg), averaged over the other factors.

    Parameters
    ----------
    ds
    """
    rho = ds["factor_controller_rho"].values
    v = ds["rms_error_after_settling"].values[:, 3:] * 180 / np.pi
    return [{"rho": float(r), **dict(zip(("roll", "pitch", "yaw"), v[rho == r].mean(axis=0).tolist(), strict=True))}
            for r in np.unique(rho)]
