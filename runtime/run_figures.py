"""The standard figures of one run, drawn next to its data by ``auvrac simulate`` (and
``auvrac plot RESULT`` from a saved one): the pose against the reference, the errors with
the dead zone, the forces (and the thrusters), the estimates against the plant's values,
V with the integrated inequality, and the 3-D path with the vehicle's attitude."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .figure_names import CONDITIONAL_FIGURES, FIGURE_NAMES
from .path_figures import fig_guidance, fig_sea
from .path_metrics import has_guidance, has_sea
from .plots import AXES, save_figures, save_figures_beside
from .result import Result

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D

__all__ = ["FIGURES", "run_figures", "save_and_draw", "fig_pose", "fig_errors", "fig_forces", "fig_estimates",
           "fig_lyapunov", "fig_path_3d", "body_to_ned", "ned_axes"]

_UNITS = ("m", "m", "m", "deg", "deg", "deg")


def _display(values: np.ndarray) -> np.ndarray:
    """Rows 0-2 as they are (m), 3-5 in degrees."""
    out = np.array(values, float)
    out[3:] = np.rad2deg(out[3:])
    return out


def _grid(title: str, rows: int = 2, cols: int = 3, height: float = 5.0):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, cols, figsize=(11, height), sharex=True, layout="constrained")
    fig.suptitle(title)
    return fig, np.atleast_1d(axes).ravel()


def fig_pose(r: Result, title: str) -> Figure:
    """eta against eta_des, per axis (m, deg).

    Parameters
    ----------
    r : Result
        The run.
    title : str
        Its name, for the figure's title.
    """
    fig, axes = _grid(f"{title}: pose and reference")
    eta, ref = _display(r["eta"]), _display(r["eta_des"])
    for i, ax in enumerate(axes):
        ax.plot(r.t, ref[i], "k--", lw=1, label="reference")
        ax.plot(r.t, eta[i], lw=1.2, label="vehicle")
        ax.set_ylabel(f"{AXES[i]}, {_UNITS[i]}")
    axes[0].legend(fontsize=8)
    for ax in axes[3:]:
        ax.set_xlabel("t, s")
    return fig


def fig_errors(r: Result, title: str) -> Figure:
    """The errors e per axis and ||e|| with the Remark 5 dead zone where the law has one.

    Parameters
    ----------
    r : Result
        The run.
    title : str
        Its name, for the figure's title.
    """
    fig, axes = _grid(f"{title}: tracking errors", rows=1, cols=2, height=3.6)
    e = _display(r["e"])
    for i in range(6):
        axes[0].plot(r.t, e[i], lw=1, label=f"{AXES[i]}, {_UNITS[i]}")
    axes[0].set_ylabel("e (m, deg)")
    axes[0].legend(fontsize=7, ncol=2)
    norm = np.linalg.norm(r["e"], axis=0)
    axes[1].semilogy(r.t, np.maximum(norm, 1e-12), lw=1.2, label="||e|| (m and rad together)")
    controller = r.metadata.get("scenario", {}).get("document", {}).get("controller", {})
    epsilon = controller.get("epsilon") if r.metadata.get("law", {}).get("dead_zone_beta") else None
    if epsilon:
        axes[1].axhline(epsilon, color="r", ls=":", label=f"dead zone epsilon = {epsilon:g}")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("t, s")
    return fig


def fig_forces(r: Result, title: str) -> Figure:
    """Body forces and moments (commanded and acting); the thrusters' forces where there are some.

    Parameters
    ----------
    r : Result
        The run.
    title : str
        Its name, for the figure's title.
    """
    thrusters = "thrust" in r.available()
    fig, axes = _grid(f"{title}: forces", rows=3 if thrusters else 2, cols=3, height=7.0 if thrusters else 5.0)
    units = ("N", "N", "N", "N m", "N m", "N m")
    for i in range(6):
        if "tau_cmd" in r.available():
            axes[i].plot(r.t, r["tau_cmd"][i], "k--", lw=0.8, label="commanded")
        axes[i].plot(r.t, r["tau"][i], lw=1.2, label="acting")
        axes[i].set_ylabel(f"tau {AXES[i]}, {units[i]}")
    axes[0].legend(fontsize=8)
    if thrusters:
        for ax in axes[6:]:
            ax.remove()
        ax = fig.add_subplot(3, 1, 3)
        for j, f in enumerate(np.atleast_2d(r["thrust"])):
            ax.plot(r.t, f, lw=1, label=f"thruster {j + 1}")
        ax.set_ylabel("thrust, N")
        ax.set_xlabel("t, s")
        ax.legend(fontsize=7, ncol=4)
    return fig


def fig_estimates(r: Result, title: str) -> Figure:
    """Theta_hat / Theta_true per parameter, alpha_hat and beta_hat.

    Parameters
    ----------
    r : Result
        The run.
    title : str
        Its name, for the figure's title.
    """
    fig, axes = _grid(f"{title}: estimates", rows=1, cols=2, height=3.8)
    names = r.metadata.get("adapted", [])
    ratio = r["theta_hat"] / r["theta_true"][:, None]
    for j in range(ratio.shape[0]):
        axes[0].plot(r.t, ratio[j], lw=1, label=names[j] if j < len(names) else f"theta {j}")
    axes[0].axhline(1.0, color="k", ls=":", lw=1)
    axes[0].set_ylabel("Theta_hat / plant's value")
    axes[0].legend(fontsize=6, ncol=3)
    axes[1].plot(r.t, r["alpha_hat"], label="alpha_hat, N m")
    axes[1].plot(r.t, r["beta_hat"], label="beta_hat, N")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("t, s")
    return fig


def fig_lyapunov(r: Result, title: str) -> Figure:
    """V and the integrated inequality of the theorem (eq. 19): V(t) - V(0) against the integral of the bound.

    Parameters
    ----------
    r : Result
        The run.
    title : str
        Its name, for the figure's title.
    """
    fig, axes = _grid(f"{title}: Lyapunov function", rows=1, cols=2, height=3.6)
    from .lyapunov import integrated_inequality

    V = r["V"]
    axes[0].semilogy(r.t, np.maximum(V, 1e-300), lw=1.2)
    axes[0].set_ylabel("V, J")
    integral = integrated_inequality(r)["margin"] + V - V[0]      # margin = V(0) + integral - V(t)
    axes[1].plot(r.t, V - V[0], lw=1.2, label="V(t) - V(0)")
    axes[1].plot(r.t, integral, "k--", lw=1, label="integral of the claimed bound on V_dot")
    axes[1].set_ylabel("J")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("t, s")
    return fig


def body_to_ned(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body to NED rotation, zyx Euler angles (Fossen 2021 eq. 2.18).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw, rad.
    """
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.array([[cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
                     [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
                     [-st, ct * sf, ct * cf]])


def ned_axes(ax: Axes3D, eta: np.ndarray, ref: np.ndarray) -> float:
    """Lay out 3-D axes for a path in NED: east, north, up (z drawn upwards), one scale on all three.

    Parameters
    ----------
    ax : Axes3D
    eta, ref : ndarray (6, N)
        The vehicle's pose and the reference, m and rad.

    Returns
    -------
    float
        The side of the cube shown, m.
    """
    both = np.c_[eta[:3], ref[:3]]
    span = max(np.ptp(both, axis=1).max(), 1.0)
    centre = (both.max(axis=1) + both.min(axis=1)) / 2
    ax.set_xlim(centre[1] - span / 2, centre[1] + span / 2)      # one scale on the three axes
    ax.set_ylim(centre[0] - span / 2, centre[0] + span / 2)
    ax.set_zlim(-centre[2] - span / 2, -centre[2] + span / 2)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("east, m")
    ax.set_ylabel("north, m")
    ax.set_zlabel("up (-down), m")
    return span


def fig_path_3d(r: Result, title: str, frames: int = 12) -> Figure:
    """The path in NED (z down, drawn downwards), with the body axes drawn at ``frames`` instants.

    Parameters
    ----------
    r : Result
        The run.
    title : str
        Its name, for the figure's title.
    frames : int
        How many times the body axes are drawn along the path.
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7, 6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    eta, ref = r["eta"], r["eta_des"]
    ax.plot(ref[1], ref[0], -ref[2], "k--", lw=1, label="reference")
    ax.plot(eta[1], eta[0], -eta[2], lw=1.5, label="vehicle")
    span = ned_axes(ax, eta, ref)
    for k in np.linspace(0, r.t.size - 1, frames).astype(int):
        R = body_to_ned(*eta[3:, k])
        for axis, color in zip(range(3), ("r", "g", "b"), strict=True):
            d = R[:, axis] * span / 8                  # body x (red), y (green), z (blue) in NED
            ax.quiver(eta[1, k], eta[0, k], -eta[2, k], d[1], d[0], -d[2], color=color, lw=1)
    ax.set_title(f"{title}: path; body x, y, z axes in red, green, blue")
    ax.legend(fontsize=8)
    return fig


#: The figure set: file suffix -> what draws it.
FIGURES = dict(zip(FIGURE_NAMES, (fig_pose, fig_errors, fig_forces, fig_estimates, fig_lyapunov, fig_path_3d,
                                   fig_guidance, fig_sea), strict=True))
#: The figures drawn only for the runs they are about (default set): the key -> whether a run is one.
CONDITIONAL = dict(zip(CONDITIONAL_FIGURES, (has_guidance, has_sea), strict=True))


def run_figures(r: Result, folder: str | Path, stem: str, which: list[str] | None = None,
                workers: int | None = None) -> list[Path]:
    """Draw the figure set of a run as ``folder/STEM-WHAT.png``.

    Parameters
    ----------
    r : Result
    folder : path
    stem : str
        File name stem (the scenario's name).
    which : list of str, optional
        Keys of :data:`FIGURES` (default all those that apply: ``guidance`` for a guided
        run, ``sea`` for one in waves).
    workers : int, optional
        Processes drawing them (default the cores, at most 2).

    Returns
    -------
    list of Path
    """
    return save_figures(_figure_jobs(r, folder, stem, which), workers)


def save_and_draw(r: Result, folder: str | Path, stem: str, overwrite: bool = False) -> dict[str, Path]:
    """Write a run's files (:meth:`Result.save`) here while forked workers draw its figures.

    Writing the files (the netCDF file's libraries loaded, its compression) and drawing the
    figures are independent, so the one is done while the other is: a run's outputs cost
    about the longer of the two instead of their sum.

    Parameters
    ----------
    r : Result
    folder : path
    stem : str
        File name stem (the scenario's name).
    overwrite : bool
        As for :meth:`Result.save`.

    Returns
    -------
    dict of str to Path
        The files by kind (``nc``, ``npz``, ``json``, ``csv``), then the figures by file stem.
    """
    figures, files = save_figures_beside(_figure_jobs(r, folder, stem, None),
                                         lambda: r.save(folder, overwrite=overwrite))
    return {**files, **{f.stem: f for f in figures}}


def _figure_jobs(r: Result, folder: str | Path, stem: str, which: list[str] | None) -> dict:
    """PNG path -> (drawing function, its arguments), every signal they read computed."""
    if which is None:
        which = [w for w in FIGURES if w not in CONDITIONAL or CONDITIONAL[w](r)]
    unknown = [w for w in which if w not in FIGURES]
    if unknown:
        from auvrac.core.errors import BadInputError

        raise BadInputError(f"no figure {', '.join(unknown)}", f"choose from {', '.join(FIGURES)}")
    r.compute_all()
    title = r.metadata.get("scenario", {}).get("name", stem)
    return {Path(folder) / f"{stem}-{w}.png": (FIGURES[w], (r, title)) for w in which}
