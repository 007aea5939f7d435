"""`auvrac identify`: hydrodynamic coefficients from logged runs, written back as a vehicle file.

The glue of :mod:`auvrac.runtime.logs` (reading), :mod:`auvrac.runtime.identification`
(the integrated equations of motion, weighted least squares) and
:mod:`auvrac.core.vehicle_writer` (the new file), with a report and a validation:

- estimates by instrumental variables on the integrated equations (the windows moved by one
  sample as instruments: no bias from the noise in the velocities);
- a coefficient is **determined** when the data excite it (:attr:`Estimate.excited`) and
  its standard error is at most ``max_relative_std`` of its estimate; the determined ones
  take their estimates, the others keep the base's values and go to ``[unchecked]`` with
  the reason;
- **validation**: the identified and the base vehicle replay each log in segments
  (:data:`SEGMENT_S`, each started from the logged state, driven by the logged tau) and the
  velocities' NRMSE per degree of freedom is reported for both.
"""

from __future__ import annotations

import dataclasses
import datetime
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvrac.core.errors import BadInputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from auvrac.core.vehicle_types import Vehicle

__all__ = ["identify", "Identification", "hydrodynamic_coefficients", "report", "replay_fit", "fig_fit", "SEGMENT_S",
           "MAX_RELATIVE_STD"]

#: Length of the replays of the validation, s.
SEGMENT_S = 10.0
#: Largest standard error, relative to the estimate, of a coefficient taken from the data: its 95 %
#: interval then lies within about +-3 % of it.
MAX_RELATIVE_STD = 0.015


def hydrodynamic_coefficients(vehicle: Vehicle) -> list[str]:
    """Every hydrodynamic coefficient of ``vehicle``: added mass, damping, cross-flow drag.

    Parameters
    ----------
    vehicle : Vehicle
    """
    return [*vehicle.added_mass, *vehicle.damping, *(("Cd_y", "Cd_z") if vehicle.cross_flow is not None else ())]


@dataclasses.dataclass
class Identification:
    """What ``auvrac identify`` found.

    Attributes
    ----------
    estimate : Estimate
    determined : dict of str to bool
    values : dict of str to float
        The new vehicle's coefficients (estimates where determined, else the base's), SI.
    base : dict of str to float
    nrmse : dict of str to dict
        Per log: ``{"identified": (6,), "base": (6,)}`` velocity NRMSE of the replays.
    out : Path or None
    replays : dict of str to tuple
        Per log: (t, nu logged, nu of the identified vehicle's replay), for the figure.
    """

    estimate: object
    determined: dict
    values: dict
    base: dict
    nrmse: dict
    out: Path | None
    replays: dict = dataclasses.field(default_factory=dict)


def _replay(model, p: np.ndarray, log, segment_s: float) -> np.ndarray:
    """nu of the model driven by the log's tau, restarted from the logged state every ``segment_s``.

    CVODES on the generated plant (``plant_dae``), tau held over each sample interval at the
    mean of its two ends.
    """
    import casadi as ca

    dae = model.function("plant_dae")
    p_dae = np.r_[p, np.linalg.inv(np.array(model.function("M")(p))).ravel()]
    width = max(2, int(round(segment_s / (log.t[1] - log.t[0]))))
    out = np.full_like(log.nu, np.nan)
    integrators: dict[int, ca.Function] = {}
    for a in range(0, log.t.size - 1, width - 1):
        b = min(a + width, log.t.size)
        n = b - a
        if n not in integrators:
            grid = log.t[a:b] - log.t[a]
            integrators[n] = ca.integrator("replay", "cvodes", dae, 0.0, grid[1:],
                                           {"abstol": 1e-8, "reltol": 1e-6, "max_num_steps": 100000})
        u = np.c_[(log.tau[:, a:b - 1] + log.tau[:, a + 1:b]) / 2]
        try:
            xf = np.array(integrators[n](x0=np.r_[log.eta[:, a], log.nu[:, a]], p=p_dae, u=u)["xf"])
        except RuntimeError:                           # the replay diverged: no fit for this segment
            continue
        out[:, a] = log.nu[:, a]
        out[:, a + 1:b] = xf[6:]
    return out


def replay_fit(vehicle: str | os.PathLike, log: str | os.PathLike, cache: str | os.PathLike | None = None
               ) -> np.ndarray:
    """NRMSE of the velocities when ``vehicle`` replays ``log`` (a held-out run), per degree of freedom.

    Parameters
    ----------
    vehicle : str or path
    log : path
    cache : path, optional

    Returns
    -------
    ndarray (6,)
    """
    from auvrac.app.pipeline import ensure_model
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.identification import nrmse
    from auvrac.runtime.loader import load_model
    from auvrac.runtime.logs import read_log

    v = load_vehicle(vehicle)
    ensure_model(v, cache=cache)
    model = load_model(v, cache)
    g = read_log(log, v)
    return nrmse(g.nu, _replay(model, model.parameter_vector("p", v.nominal_values()), g, SEGMENT_S))


def _coefficients(vehicle, names: list[str] | None) -> list[str]:
    known = hydrodynamic_coefficients(vehicle)
    if names is None:
        return known
    unknown = [n for n in names if n not in known]
    if unknown:
        raise BadInputError(f"{', '.join(unknown)}: not a hydrodynamic coefficient of {vehicle.name}",
                            f"choose from {', '.join(known)} (or all)")
    return list(dict.fromkeys(names))


def _source(vehicle, logs, window_s: float) -> str:
    when = datetime.date.today().isoformat()
    files = "; ".join(f"{Path(g.path).name} (sha256 {g.sha256[:16]})" for g in logs)
    return (f"Identified by auvrac identify on {when} from {files}: equation-error weighted least squares on "
            f"the equations of motion integrated over {window_s:g} s windows (no differentiation of the data). "
            f"Base: {vehicle.name} ({vehicle.path}): {vehicle.source}")


def _reason(est, k: int) -> str:
    """Why a coefficient keeps the base's value."""
    relative = est.std[k] / max(abs(est.theta[k]), 1e-300)
    unexcited = "" if est.excited[k] else ", in a direction the logs do not excite"
    return f"not determined by the logs (standard error {relative:.0%} of the estimate{unexcited})"


def identify(logs: list[str | os.PathLike], vehicle: str | os.PathLike, coefficients: list[str] | None = None,
             out: str | os.PathLike | None = None, window_s: float = 2.0,
             max_relative_std: float = MAX_RELATIVE_STD, cache: str | os.PathLike | None = None,
             topics: dict | None = None, replay: bool = True) -> Identification:
    """Estimate ``coefficients`` of ``vehicle`` from ``logs``; write the new vehicle file to ``out``.

    Parameters
    ----------
    logs : list of path
        auvrac results (.nc, .npz) or CSV files (:mod:`auvrac.runtime.logs`).
    vehicle : str or path
        The base vehicle: its rigid body and restoring forces are taken as known.
    coefficients : list of str, optional
        Default: every hydrodynamic coefficient of the base.
    out : path, optional
        The new vehicle file (``.toml``); nothing is written without it.
    window_s : float
        Integration window, s.
    max_relative_std : float
        A coefficient with a larger relative standard error keeps the base's value.
    cache : path, optional
    topics : dict, optional
        For bags: which topics hold the odometry and the wrench, and their frames
        (:mod:`auvrac.runtime.bag_logs`).
    replay : bool
        Replay each log under the base and the identified vehicle for the fit (``nrmse``,
        ``replays``; about 1 s per log of 120 s). False leaves both empty: for many
        identifications whose estimates alone are wanted (a Monte Carlo over noise seeds).

    Returns
    -------
    Identification
    """
    from auvrac.app.pipeline import ensure_model
    from auvrac.core.vehicle import load_vehicle
    from auvrac.core.vehicle_writer import write_vehicle_edit
    from auvrac.runtime.identification import integral_regressor, least_squares, nrmse
    from auvrac.runtime.loader import load_model
    from auvrac.runtime.logs import read_log

    if not logs:
        raise BadInputError("no log given",
                            "give one or more logs: auvrac identify RUN.nc --vehicle BASE --out NEW.toml")
    if out is not None and Path(out).suffix != ".toml":
        raise BadInputError(f"--out {out}: a vehicle file ends in .toml", f"give --out {Path(out).stem}.toml")
    base = load_vehicle(vehicle)
    names = _coefficients(base, coefficients)
    read = [read_log(p, base, topics) for p in logs]
    ensure_model(base, cache=cache)
    model = load_model(base, cache)
    values = base.nominal_values()
    parts = [integral_regressor(model, values, names, g.t, g.eta, g.nu, g.tau, window_s) for g in read]
    est = least_squares(np.vstack([a for a, _, _ in parts]), np.concatenate([b for _, b, _ in parts]), names,
                        np.array([values[c] for c in names]), instruments=np.vstack([z for _, _, z in parts]))
    determined = {c: bool(est.excited[k] and est.std[k] <= max_relative_std * abs(est.theta[k]))
                  for k, c in enumerate(names)}
    new = {**values, **{c: float(est.theta[k]) for k, c in enumerate(names) if determined[c]}}
    checks, replays = {}, {}
    for g in read if replay else ():
        replayed = _replay(model, model.parameter_vector("p", new), g, SEGMENT_S)
        replays[g.path] = (g.t, g.nu, replayed)
        checks[g.path] = {"identified": nrmse(g.nu, replayed),
                          "base": nrmse(g.nu, _replay(model, model.parameter_vector("p", values), g, SEGMENT_S))}
    path = None
    if out is not None:
        k_of = {c: k for k, c in enumerate(names)}
        notes = {c: f"identified: {est.theta[k_of[c]]:.4g} +- {1.96 * est.std[k_of[c]]:.2g} (95 %, SI)"
                 for c in names if determined[c]}
        reasons = {c: _reason(est, k_of[c]) for c in names if not determined[c]}
        path = write_vehicle_edit(base, out, Path(out).stem, _source(base, read, window_s),
                                  {c: new[c] for c in names if determined[c]}, notes, reasons)
    return Identification(est, determined, {c: new[c] for c in names}, {c: values[c] for c in names}, checks, path,
                          replays)


def report(result: Identification) -> str:
    """The report of an identification, as Markdown: each estimate with its standard error and 95 %
    interval, whether it was taken, the condition, the unexcited directions and the fit per log.

    Parameters
    ----------
    result : Identification
    """
    est = result.estimate
    lines = ["# Identification report", "",
             f"{est.samples} integration windows of six equations each; condition of the scaled "
             f"problem {est.condition:.3g}.", "",
             "| coefficient | base | estimate | standard error | 95 % interval | taken |", "|---|---|---|---|---|---|"]
    for k, c in enumerate(est.names):
        lo, hi = est.interval[k]
        lines.append(f"| {c} | {result.base[c]:.6g} | {est.theta[k]:.6g} | {est.std[k]:.3g} | "
                     f"[{lo:.6g}, {hi:.6g}] | {'yes' if result.determined[c] else 'no: base kept'} |")
    lines += ["", "Directions the logs do not excite (singular value relative to the largest; the coefficients "
              "they mix):" if est.unexcited else "Every direction is excited."]
    for d in est.unexcited:
        mix = ", ".join(f"{w:+.2f} {n}" for n, w in d["mixes"].items())
        lines.append(f"- {d['relative_singular_value']:.2g}: {mix}")
    lines += ["", f"Fit: each log replayed in {SEGMENT_S:g} s segments from its logged state under its tau; "
              "NRMSE of the velocities u, v, w, p, q, r (RMS error over the range):", "",
              "| log | vehicle | u | v | w | p | q | r |", "|---|---|---|---|---|---|---|---|"]
    for path, fit in result.nrmse.items():
        for which in ("identified", "base"):
            lines.append(f"| {Path(path).name} | {which} | " + " | ".join(f"{x:.2%}" for x in fit[which]) + " |")
    if result.out is not None:
        lines += ["", f"Written: {result.out}"]
    return "\n".join(lines) + "\n"


def fig_fit(t: np.ndarray, measured: np.ndarray, replay: np.ndarray, title: str) -> Figure:
    """The logged velocities against the identified vehicle's replay, one panel per degree of freedom.

    Parameters
    ----------
    t : ndarray (N,)
        s.
    measured, replay : ndarray (6, N)
        m/s and rad/s (rates drawn in deg/s).
    title : str
    """
    import matplotlib.pyplot as plt

    labels = ("u, m/s", "v, m/s", "w, m/s", "p, deg/s", "q, deg/s", "r, deg/s")
    scale = np.r_[1, 1, 1, 180 / np.pi, 180 / np.pi, 180 / np.pi]
    fig, axes = plt.subplots(2, 3, figsize=(11, 5), sharex=True, layout="constrained")
    for i, ax in enumerate(axes.ravel()):
        ax.plot(t, measured[i] * scale[i], color="0.6", lw=0.8, label="log (with its noise)")
        ax.plot(t, replay[i] * scale[i], lw=1.0, label=f"identified, replayed in {SEGMENT_S:g} s segments")
        ax.set_ylabel(labels[i], fontsize=8)
    axes[0, 0].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("t, s")
    fig.suptitle(title, fontsize=10)
    return fig
