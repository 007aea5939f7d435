"""Figures 1-6 of the paper's simulation study, from simulation results (matplotlib)."""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .build import atomic_write_bytes  # noqa: E402
from .result import Result  # noqa: E402

if TYPE_CHECKING:  # noqa: E402
    from matplotlib.figure import Figure

__all__ = ["save_figure", "save_figures", "save_figures_beside", "fig_noise", "fig_attitude_errors",
           "fig_added_mass", "fig_estimation_error", "fig_selected_estimates", "fig_saturation",
           "fig_baselines", "fig_relative_estimates", "fig_frequency_response"]

AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def save_figure(fig: Figure, path: Path) -> Path:
    """Save as PNG atomically and close the figure.

    Parameters
    ----------
    fig : matplotlib Figure
    path : Path
        PNG file
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    png = io.BytesIO()
    try:
        fig.savefig(png, dpi=110, format="png")  # constrained layout: one draw, no tight-bbox pass
    finally:
        plt.close(fig)
    atomic_write_bytes(path, png.getvalue())     # as every output file: the umask's mode
    return path


def save_figures(jobs: dict, workers: int | None = None) -> list[Path]:
    """Draw and save several figures, on up to ``workers`` forked processes.

    Drawing (the layout and the rasterisation) costs about a second per figure of
    the study; the figures are independent, so they are drawn side by side. The
    workers inherit the data through fork (:func:`~auvrac.runtime.batch.forked_map`),
    so nothing is pickled but the paths.

    Parameters
    ----------
    jobs : dict of Path to (callable, tuple)
        PNG file -> ``(make, args)``, with ``make(*args)`` returning the Figure.
    workers : int, optional
        Processes (default: the cores, at most 2); 1 draws them here.

    Returns
    -------
    list of Path
        The files, in the order of ``jobs``.
    """
    return save_figures_beside(jobs, lambda: None, workers)[0]


def save_figures_beside(jobs: dict, beside: Callable[[], object], workers: int | None = None
                        ) -> tuple[list[Path], object]:
    """:func:`save_figures`, with ``beside()`` run in this process while the workers draw.

    For what this process has to do anyway and the figures do not need: writing the runs'
    files (:func:`~auvrac.runtime.batch.forked_map_beside`).

    Parameters
    ----------
    jobs : dict of Path to (callable, tuple)
        As for :func:`save_figures`.
    beside : callable
        Called once, without arguments.
    workers : int, optional
        Processes (default: the cores, at most 2); 1 calls ``beside`` and then draws here.

    Returns
    -------
    (list of Path, object)
        The files, in the order of ``jobs``, and the value of ``beside()``.
    """
    from .batch import forked_map_beside

    return forked_map_beside(lambda job: save_figure(job[1][0](*job[1][1]), job[0]), list(jobs.items()), beside,
                             workers)


def fig_noise(result: Result, title: str) -> Figure:
    """Fig. 1: the zero-mean white Gaussian noise disturbance (earth frame).

    Parameters
    ----------
    result : Result
    title : str
    """
    fig, ax = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True, layout="constrained")
    t, d = result.t, result["d"]
    for i, label in enumerate(("X", "Y", "Z")):
        ax[0].plot(t, d[i] / 1e3, lw=0.5, label=label)
    for i, label in enumerate(("K", "M", "N")):
        ax[1].plot(t, d[3 + i] / 1e3, lw=0.5, label=label)
    ax[0].set_ylabel("force d, kN")
    ax[1].set_ylabel("moment d, kN m")
    ax[1].set_xlabel("t, s")
    for a in ax:
        a.legend(loc="upper right", ncol=3, fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def fig_attitude_errors(results: dict[str, Result], title: str) -> Figure:
    """Fig. 2 / Fig. 4: roll angle, pitch error, yaw error (deg) for one or more runs.

    Parameters
    ----------
    results : dict of str to Result
        runs by legend label
    title : str
    """
    fig, ax = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True, layout="constrained")
    styles = ["--", "-", ":", "-."]
    for k, (label, r) in enumerate(results.items()):
        ax[0].plot(r.t, np.rad2deg(r["eta"][3]), styles[k % 4], label=label)
        ax[1].plot(r.t, np.rad2deg(r["e"][4]), styles[k % 4], label=label)
        ax[2].plot(r.t, np.rad2deg(r["e"][5]), styles[k % 4], label=label)
    ax[0].set_ylabel("(a) roll phi, deg")
    ax[1].set_ylabel("(b) pitch error, deg")
    ax[2].set_ylabel("(c) yaw error, deg")
    ax[2].set_xlabel("t, s")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(title)
    return fig


def _estimates(ax, r: Result, names: list[str], rho: float, panels: str):
    adapted = r.metadata["adapted"]
    for a, name, letter in zip(ax.ravel(), names, panels, strict=False):
        j = adapted.index(name)
        a.plot(r.t, np.abs(r["theta_hat"][j]) / rho, label="estimate")
        a.axhline(abs(r["theta_true"][j]) / rho, ls="--", color="k", lw=1, label="true (plant)")
        a.axhline(abs(r["theta_nominal"][j]) / rho, ls=":", color="gray", lw=1, label="nominal (start)")
        a.set_title(f"({letter}) |{name}| / rho", fontsize=9)
        a.grid(alpha=0.3)
    ax.ravel()[0].legend(fontsize=7)


def fig_added_mass(r: Result, rho: float, title: str) -> Figure:
    """Fig. 3: the six added-mass estimates divided by the water density, m^3 / m^5.

    Parameters
    ----------
    r : Result
    rho : float
        water density, kg/m^3
    title : str
    """
    fig, ax = plt.subplots(3, 2, figsize=(9, 7), sharex=True, layout="constrained")
    _estimates(ax, r, ["X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"], rho, "abcdef")
    for a in ax[-1]:
        a.set_xlabel("t, s")
    fig.suptitle(title + "  (units: m^3 for forces, m^5 for moments)")
    return fig


def fig_relative_estimates(results: dict[str, Result], title: str) -> Figure:
    """Each estimate over its plant value against time, one panel per adapted parameter.

    Parameters
    ----------
    results : dict of str to Result
        Runs adapting the same parameters, by label.
    title : str
    """
    names = next(iter(results.values())).metadata["adapted"]
    cols = 2
    rows = -(-len(names) // cols)
    fig, ax = plt.subplots(rows, cols, figsize=(9, 2.3 * rows + 0.8), sharex=True, layout="constrained",
                           squeeze=False)
    for j, (a, name) in enumerate(zip(ax.ravel(), names, strict=False)):
        for k, (label, r) in enumerate(results.items()):
            a.plot(r.t, r["theta_hat"][j] / r["theta_true"][j], color=f"C{k}", lw=1.0, label=label)
        a.axhline(1.0, ls="--", color="k", lw=0.8, label="plant value")
        a.axhspan(1 - 0.05, 1 + 0.05, color="k", alpha=0.07, lw=0, label="+-5 %")
        a.set_title(f"{name}: estimate / plant", fontsize=9)
        a.grid(alpha=0.3)
    for a in ax.ravel()[len(names):]:
        a.set_visible(False)
    for a in ax[-1]:
        a.set_xlabel("t, s")
    ax.ravel()[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return fig


def fig_frequency_response(omega: np.ndarray, open_loop: np.ndarray, closed_loop: np.ndarray, title: str) -> Figure:
    """Bode magnitude of the diagonal: eta_i per input i, open loop and closed loop.

    Parameters
    ----------
    omega : ndarray (k,)
        rad/s.
    open_loop : ndarray (k, 6, 6), complex
        eta per earth-frame force, m/N and rad/(N m).
    closed_loop : ndarray (k, 6, 6), complex
        eta per eta_des, dimensionless.
    title : str
    """
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for i, name in enumerate(AXES):
        ax[0].loglog(omega, np.abs(open_loop[:, i, i]), lw=1.0, label=name)
        ax[1].semilogx(omega, 20 * np.log10(np.abs(closed_loop[:, i, i])), lw=1.0, label=name)
    ax[0].set_ylabel("|eta_i / v_i|, m/N or rad/(N m)")
    ax[0].set_title("open loop (gravity compensated)", fontsize=9)
    ax[1].set_ylabel("|eta_i / eta_des_i|, dB")
    ax[1].set_title("closed loop, LQR baseline", fontsize=9)
    ax[1].axhline(-3.0, ls=":", color="gray", lw=0.8)
    for a in ax:
        a.set_xlabel("omega, rad/s")
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return fig


def fig_estimation_error(r: Result, title: str) -> Figure:
    """Fig. 5: norm of the parameter estimation error, absolute and relative.

    Parameters
    ----------
    r : Result
    title : str
    """
    fig, ax = plt.subplots(figsize=(8, 3.5), layout="constrained")
    err = r["theta_true"][:, None] - r["theta_hat"]
    rel = np.linalg.norm(err / np.abs(r["theta_true"])[:, None], axis=0)
    ax.plot(r.t, np.linalg.norm(err, axis=0), label="||Theta_p - Theta_hat|| (SI, mixed units)")
    ax.set_xlabel("t, s")
    ax.set_ylabel("absolute")
    ax2 = ax.twinx()
    ax2.plot(r.t, rel, "--", color="C1", label="relative, ||(Theta_p - Theta_hat) / |Theta_p| ||")
    ax2.set_ylabel("relative")
    ax.grid(alpha=0.3)
    fig.legend(loc="upper right", fontsize=8)
    fig.suptitle(title)
    return fig


def fig_selected_estimates(r: Result, rho: float, title: str) -> Figure:
    """Fig. 6: estimates of Z_wdot, K_pdot, N_rdot (divided by the water density).

    Parameters
    ----------
    r : Result
    rho : float
        water density, kg/m^3
    title : str
    """
    fig, ax = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True, layout="constrained")
    _estimates(np.array(ax), r, ["Z_wdot", "K_pdot", "N_rdot"], rho, "abc")
    ax[-1].set_xlabel("t, s")
    fig.suptitle(title)
    return fig


def fig_saturation(results: dict[str, Result], axis: int, title: str) -> Figure:
    """Actuators at their limits: the law's command against the force achieved on one axis,
    the error there, the share of actuators at a limit, and alpha_hat and beta_hat (winding
    up, or frozen by an anti-windup law).

    Parameters
    ----------
    results : dict of str to Result
        Runs with actuators (``[plant] actuators = true``), by label.
    axis : int
        0-5: X, Y, Z (N), K, M, N (N m), body frame; the error is the earth-frame one of the same index.
    title : str
    """
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True, layout="constrained")
    peak = max(np.abs(r["tau"][axis]).max() for r in results.values())
    unit = ("N" if axis < 3 else "N m", 1.0) if peak < 1e3 else ("kN" if axis < 3 else "kN m", 1e3)
    for k, (label, r) in enumerate(results.items()):
        color = f"C{k}"
        ax[0].plot(r.t, r["tau_cmd"][axis] / unit[1], color=color, lw=0.7, ls=":", label=f"{label}: commanded")
        ax[0].plot(r.t, r["tau"][axis] / unit[1], color=color, lw=1.0, label=f"{label}: achieved")
        scale = 180 / np.pi if axis >= 3 else 1.0
        ax[1].plot(r.t, r["e"][axis] * scale, color=color, lw=1.0, label=label)
        ax[2].plot(r.t, 100 * r["saturated"].mean(axis=0), color=color, lw=0.8, label=label)
        ax[3].semilogy(r.t, np.maximum(r["beta_hat"], 1e-3), color=color, lw=1.0, label=f"{label}: beta_hat, N")
        ax[3].semilogy(r.t, np.maximum(r["alpha_hat"], 1e-3), color=color, lw=0.8, ls="--",
                       label=f"{label}: alpha_hat")
    name = "XYZKMN"[axis]
    ax[0].set_ylabel(f"tau {name}, {unit[0]}")
    ax[0].set_ylim(-2.5 * peak / unit[1], 2.5 * peak / unit[1])     # the commands of a wound-up law leave the plot
    ax[1].set_ylabel(f"error {AXES[axis]}, " + ("deg" if axis >= 3 else "m"))
    ax[2].set_ylabel("actuators at a limit, %")
    ax[2].set_ylim(-5, 105)
    ax[3].set_ylabel("estimates")
    ax[3].set_xlabel("t, s")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10, wrap=True)
    return fig


def fig_baselines(rows: list[dict]) -> Figure:
    """RMS attitude error after settling and peak force, per law and case (the reproduction's baselines).

    Parameters
    ----------
    rows : list of dict
        ``case``, ``label`` (the law, or "paper's law"), ``rms_error_after_settling`` (deg by
        axis), ``peak_force_N``.
    """
    cases = sorted({r["case"] for r in rows}, key=[r["case"] for r in rows].index)
    laws = sorted({r["label"] for r in rows}, key=[r["label"] for r in rows].index)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    width = 0.8 / len(laws)
    for j, law in enumerate(laws):
        rms, peak = [], []
        for case in cases:
            row = next(r for r in rows if r["case"] == case and r["label"] == law)
            e = row["rms_error_after_settling"]
            rms.append(np.sqrt(np.mean([e["roll"] ** 2, e["pitch"] ** 2, e["yaw"] ** 2])))
            peak.append(row["peak_force_N"] / 1e3)
        x = np.arange(len(cases)) + (j - (len(laws) - 1) / 2) * width
        ax[0].bar(x, rms, width, label=law)
        ax[1].bar(x, peak, width, label=law)
    for a, label in zip(ax, ("RMS attitude error after settling, deg", "peak force, kN"), strict=True):
        a.set_xticks(np.arange(len(cases)), cases)
        a.set_ylabel(label)
        a.grid(alpha=0.3, axis="y")
    ax[0].set_yscale("log")
    fig.legend(*ax[0].get_legend_handles_labels(), loc="outside lower center", ncol=len(laws), fontsize=8)
    fig.suptitle("Fig. 9 (not in the paper): the paper's laws against baselines")
    return fig
