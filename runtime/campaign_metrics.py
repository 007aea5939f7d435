"""Per-run metrics of a campaign: errors, forces, energy, estimates, the Lyapunov margin.

Errors are in SI (m and rad), forces in N, moments in N m; integrals use the
trapezoid rule over the output grid.
"""

from __future__ import annotations

import numpy as np

from .lyapunov import integrated_inequality
from .result import Result

__all__ = ["AXES", "run_metrics", "failed_metrics", "SCALARS", "PER_AXIS", "PER_PARAMETER"]

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
#: Metrics with one value per run, with their units.
SCALARS = {"peak_force": "N", "peak_moment": "N m", "rms_force": "N", "rms_moment": "N m",
           "control_energy_force": "N^2 s", "control_energy_moment": "N^2 m^2 s", "alpha_hat_final": "N m",
           "beta_hat_final": "N", "lyapunov_margin": "J", "lyapunov_margin_relative": "-", "t_end": "s",
           "wall_time": "s", "status": "-"}
#: Metrics with one value per axis of eta.
PER_AXIS = {"iae": "m s, rad s", "ise": "m^2 s, rad^2 s", "max_error_after_settling": "m, rad",
            "rms_error_after_settling": "m, rad"}
#: Metrics with one value per adapted parameter.
PER_PARAMETER = {"theta_hat_final": "SI", "theta_relative_error": "-"}


def _trapezoid(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    if t.size < 2:
        return np.zeros(y.shape[:-1])
    return np.sum((y[..., 1:] + y[..., :-1]) * np.diff(t) / 2, axis=-1)


def run_metrics(r: Result, settle_time: float = 20.0, lyapunov: bool = True) -> dict:
    """The metrics of one run.

    Parameters
    ----------
    r : Result
    settle_time : float
        Errors "after settling" count from this time, s (half the run if it is shorter).
    lyapunov : bool
        Also the smallest margin of the integrated Lyapunov inequality (eq. 19)
        over the run (:func:`~auvrac.runtime.lyapunov.integrated_inequality`).

    Returns
    -------
    dict
        The keys of :data:`SCALARS`, :data:`PER_AXIS`, :data:`PER_PARAMETER`, and ``message``.
    """
    t, e, tau = r.t, r["e"], r["tau"]
    settle = settle_time if t[-1] >= 2 * settle_time else t[-1] / 2
    late = t >= settle
    force, moment = np.linalg.norm(tau[:3], axis=0), np.linalg.norm(tau[3:], axis=0)
    duration = max(float(t[-1] - t[0]), 1e-300)
    theta = r["theta_hat"][:, -1]
    out = {
        "iae": _trapezoid(np.abs(e), t), "ise": _trapezoid(e**2, t),
        "max_error_after_settling": np.abs(e[:, late]).max(axis=1),
        "rms_error_after_settling": np.sqrt((e[:, late] ** 2).mean(axis=1)),
        "peak_force": float(force.max()), "peak_moment": float(moment.max()),
        "rms_force": float(np.sqrt(_trapezoid(force**2, t) / duration)),
        "rms_moment": float(np.sqrt(_trapezoid(moment**2, t) / duration)),
        "control_energy_force": float(_trapezoid(force**2, t)),
        "control_energy_moment": float(_trapezoid(moment**2, t)),
        "theta_hat_final": theta,
        "theta_relative_error": np.abs(theta - r["theta_true"]) / np.abs(r["theta_true"]),
        "alpha_hat_final": float(r["alpha_hat"][-1]), "beta_hat_final": float(r["beta_hat"][-1]),
        "lyapunov_margin": np.nan, "lyapunov_margin_relative": np.nan,
        "t_end": float(t[-1]), "wall_time": float(r.stats["wall_time"]), "status": int(r.status),
        "message": r.message,
    }
    if lyapunov and t.size > 1:
        check = integrated_inequality(r)
        out["lyapunov_margin"], out["lyapunov_margin_relative"] = float(check["smallest"]), float(check["relative"])
    return out


def failed_metrics(n_parameters: int, status: int, message: str, wall_time: float = np.nan) -> dict:
    """A row for a run that produced no result (an exception, a worker lost twice): NaN metrics.

    Parameters
    ----------
    n_parameters : int
        Adapted parameters (length of the per-parameter metrics).
    status : int
        The row's status.
    message : str
        Why.
    wall_time : float
        s spent before it failed.
    """
    out = {k: np.nan for k in SCALARS}
    out.update({k: np.full(6, np.nan) for k in PER_AXIS})
    out.update({k: np.full(n_parameters, np.nan) for k in PER_PARAMETER})
    out.update({"status": status, "message": message, "wall_time": wall_time})
    return out
