"""Figures of merit of a guided or wave run: RMS errors, cross-track error after each turn, sea statistics.

- RMS position error: sqrt(mean ||e[0:3]||^2) over the run (or from a time on), m.
- Per leg of a guided run (runtime/guidance_legs.py): the largest |cross-track
  error| over the leg (its first part is the turn onto it), and the steady error,
  the mean cross-track error over the leg's last quarter, m.
- A sea run: Hs and Tp of the surface elevation above the vehicle
  (:func:`~auvrac.runtime.sea_state.elevation_statistics`).
"""

from __future__ import annotations

import numpy as np

from auvrac.core.errors import ScenarioError
from auvrac.core.strict_toml import TableReader

from .guidance_legs import Guidance, legs
from .result import Result
from .scenario_sea import read_guidance

__all__ = ["rms_position_error", "leg_metrics", "guidance_of", "has_guidance", "has_sea", "summary_lines"]


def _document(r: Result) -> dict:
    """The run's scenario file as parsed, from its metadata."""
    return r.metadata.get("scenario", {}).get("document", {})


def rms_position_error(r: Result, t_from: float = 0.0) -> float:
    """sqrt(mean ||e[0:3]||^2) over the outputs at t >= t_from, m.

    Parameters
    ----------
    r : Result
    t_from : float
        s
    """
    keep = r.t >= t_from
    e = r["e"][:3, keep]
    return float(np.sqrt(np.mean(np.sum(e**2, axis=0))))


def guidance_of(r: Result) -> Guidance | None:
    """The run's guidance, read back from the scenario document in its metadata (None without).

    Parameters
    ----------
    r : Result
    """
    top = TableReader(_document(r), r.metadata.get("scenario", {}).get("path", "<result>"), "", ScenarioError)
    return read_guidance(top.table_of("guidance", "line-of-sight guidance along waypoints", required=False))


def has_guidance(r: Result) -> bool:
    """Whether the run was guided along waypoints (its scenario has ``[guidance]``).

    Parameters
    ----------
    r : Result
    """
    return "guidance" in _document(r)


def has_sea(r: Result) -> bool:
    """Whether the run was in waves (its scenario has ``[sea]``).

    Parameters
    ----------
    r : Result
    """
    return "sea" in _document(r)


def leg_metrics(r: Result) -> list[dict]:
    """Per leg: its number, start and end time (s), largest |cross-track error| and the steady error (m).

    Parameters
    ----------
    r : Result
        A run with ``[guidance]``.

    Raises
    ------
    ValueError
        If the run has no guidance.
    """
    g = guidance_of(r)
    if g is None:
        raise ValueError("the run has no [guidance]: there are no legs to measure")
    e = r["cross_track"].ravel()
    run_legs = [leg for leg in legs(g, r.t) if leg.setpoint is None]
    out = []
    for i, leg in enumerate(run_legs):
        k1 = run_legs[i + 1].k if i + 1 < len(run_legs) else r.t.size - 1
        k1 = min(k1, r.t.size - 1)
        if k1 <= leg.k:
            continue
        seg = e[leg.k:k1 + 1]
        last = seg[int(0.75 * seg.size):]
        out.append({"leg": leg.index, "t0": float(r.t[leg.k]), "t1": float(r.t[k1]),
                    "max_cross_track": float(np.max(np.abs(seg))), "steady_cross_track": float(np.mean(last))})
    return out


def summary_lines(r: Result) -> list[str]:
    """The figures of merit of a guided run or a run in waves, one line each (none for other runs).

    Parameters
    ----------
    r : Result
    """
    if not (has_guidance(r) or has_sea(r)):
        return []
    lines = [f"RMS position error {rms_position_error(r):.3f} m"]
    if has_sea(r):
        from .sea_state import elevation_statistics

        stats = elevation_statistics(r.t, r["elevation"].ravel(), segment_s=min(64.0, float(r.t[-1])))
        lines.append(f"sea above the vehicle: Hs {stats['Hs']:.2f} m, Tp {stats['Tp']:.1f} s "
                     f"(from {r.t[-1]:.0f} s of elevation)")
    if has_guidance(r):
        for m in leg_metrics(r):
            lines.append(f"leg {m['leg']} ({m['t0']:.0f}-{m['t1']:.0f} s): largest cross-track error "
                         f"{m['max_cross_track']:.2f} m, steady {m['steady_cross_track']:+.3f} m")
    return lines
