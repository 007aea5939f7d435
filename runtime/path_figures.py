"""The figures of a guided run (the path over the waypoints, the cross-track error) and of a run in
waves (the surface elevation, the waves' velocity, the position errors)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .path_metrics import guidance_of, leg_metrics, rms_position_error
from .result import Result

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["fig_guidance", "fig_sea"]


def fig_guidance(r: Result, title: str) -> Figure:
    """The path in the horizontal plane over the waypoints; the cross- and along-track errors; the headings.

    Parameters
    ----------
    r : Result
        A guided run.
    title : str
        Its name, for the figure's title.
    """
    import matplotlib.pyplot as plt

    g = guidance_of(r)
    fig = plt.figure(figsize=(11, 6.5), layout="constrained")
    fig.suptitle(f"{title}: {g.kind.upper()} guidance")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.1, 1))
    ax = fig.add_subplot(grid[:, 0])
    ax.plot(g.waypoints[:, 1], g.waypoints[:, 0], "ko--", lw=1, ms=4, label="waypoints")
    ax.plot(r["eta"][1], r["eta"][0], lw=1.3, label="vehicle")
    ax.set(xlabel="east, m", ylabel="north, m", aspect="equal")
    ax.legend(fontsize=8)
    ax_e = fig.add_subplot(grid[0, 1])
    ax_e.plot(r.t, r["cross_track"].ravel(), lw=1.2, label="cross-track error")
    ax_e.plot(r.t, r["along_error"].ravel(), lw=1.0, ls="--", label="along-track: the point ahead by")
    for leg in leg_metrics(r):
        ax_e.axvline(leg["t0"], color="0.7", lw=0.8)
    ax_e.axhline(0.0, color="k", lw=0.6)
    ax_e.set(ylabel="m", title=f"RMS position error {rms_position_error(r):.2f} m")
    ax_e.legend(fontsize=8)
    ax_p = fig.add_subplot(grid[1, 1], sharex=ax_e)
    ax_p.plot(r.t, np.rad2deg(np.unwrap(r["psi_los"].ravel())), "k--", lw=1, label="LOS heading")
    ax_p.plot(r.t, np.rad2deg(np.unwrap(r["eta"][5])), lw=1.2, label="heading")
    ax_p.set(xlabel="t, s", ylabel="deg")
    ax_p.legend(fontsize=8)
    return fig


def fig_sea(r: Result, title: str) -> Figure:
    """The surface elevation above the vehicle, the waves' velocity at it, the position errors.

    Parameters
    ----------
    r : Result
        A run in waves.
    title : str
        Its name, for the figure's title.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(11, 7), sharex=True, layout="constrained")
    fig.suptitle(f"{title}: in waves")
    axes[0].plot(r.t, r["elevation"].ravel(), lw=1)
    axes[0].set_ylabel("elevation, m")
    for i, name in enumerate(("north", "east", "down")):
        axes[1].plot(r.t, r["v_w"][i], lw=1, label=name)
    axes[1].set_ylabel("wave velocity, m/s")
    axes[1].legend(fontsize=8, ncol=3)
    for i, name in enumerate(("x", "y", "z")):
        axes[2].plot(r.t, r["e"][i], lw=1, label=name)
    axes[2].set(xlabel="t, s", ylabel="position error, m",
                title=f"RMS position error {rms_position_error(r):.3f} m")
    axes[2].legend(fontsize=8, ncol=3)
    return fig
