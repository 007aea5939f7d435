"""Waypoint guidance as segments of a run: which leg is in force when, and its segment values.

The along-path point moves along the waypoint polyline at the guidance's speed U
from t = 0, so the time it reaches each waypoint is known before the run: the leg
switches there (at the first output time at or after it, with the point's
overshoot carried into the new leg, so its path is continuous in arc length).
After the last waypoint, guidance hands over to a set-point at it, holding the
last leg's course (the leg's geometry stays, so the cross-track error is still
measured against the last leg). The generated code's guidance is in derive/guidance.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GUIDANCE_KINDS", "Guidance", "Leg", "legs", "leg_vector", "NO_LEG"]

#: Guidance laws a scenario may name.
GUIDANCE_KINDS = ("los", "ilos")


@dataclass(frozen=True)
class Guidance:
    """Line-of-sight guidance (the scenario's ``[guidance]`` table; docs/formats.md).

    Attributes
    ----------
    kind : str
        ``"los"`` or ``"ilos"``.
    waypoints : ndarray (n, 3)
        NED, m (n >= 2).
    speed : float
        U, m/s.
    lookahead : float
        Delta, m.
    kappa : float
        ILOS integral gain, - (0 for LOS).
    """

    kind: str
    waypoints: np.ndarray
    speed: float
    lookahead: float
    kappa: float = 0.0

    def lengths(self) -> np.ndarray:
        """Horizontal length of each leg, m."""
        return np.hypot(*np.diff(self.waypoints[:, :2], axis=0).T)

    def courses(self) -> np.ndarray:
        """Course pi_p of each leg, rad (atan2 of east over north)."""
        d = np.diff(self.waypoints[:, :2], axis=0)
        return np.arctan2(d[:, 1], d[:, 0])


@dataclass(frozen=True)
class Leg:
    """The guidance in force from output ``k`` on.

    Attributes
    ----------
    k : int
        First output index.
    t : float
        The run's time there, s.
    index : int
        Leg number (0-based); len(legs) after the last waypoint (guidance off).
    vector : ndarray (6,)
        The ``leg`` block: on, x_k, y_k, course, along0 (at t[k]), depth.
    speed : float
        The along-path point's speed, m/s.
    setpoint : ndarray (6,) or None
        The set-point after the last waypoint (guidance off), m and rad.
    """

    k: int
    t: float
    index: int
    vector: np.ndarray
    speed: float
    setpoint: np.ndarray | None = None


#: The ``leg`` block without guidance (the lookahead stays finite in the generated code).
NO_LEG = np.zeros(6)


def legs(g: Guidance, grid: np.ndarray) -> list[Leg]:
    """The legs of a run on the output ``grid`` (s), in order (see the module docstring).

    Parameters
    ----------
    g : Guidance
    grid : ndarray
        output times, s
    """
    lengths, courses = g.lengths(), g.courses()
    starts = np.concatenate([[0.0], np.cumsum(lengths)])
    out, dt = [], float(grid[1] - grid[0]) if grid.size > 1 else 1.0
    for i in range(lengths.size + 1):
        k = 0 if i == 0 else int(np.ceil(starts[i] / g.speed / dt - 1e-9))
        if k >= grid.size - 1 and i > 0:
            break
        along0 = g.speed * grid[k] - starts[i] if i > 0 else 0.0
        if i == lengths.size:
            end, last = g.waypoints[-1], g.waypoints[-2]
            vector = np.array([0.0, last[0], last[1], courses[-1], lengths[-1], end[2]])
            out.append(Leg(k, float(grid[k]), i, vector, g.speed,
                           np.array([end[0], end[1], end[2], 0.0, 0.0, courses[-1]])))
            break
        wp = g.waypoints[i]
        out.append(Leg(k, float(grid[k]), i, np.array([1.0, wp[0], wp[1], courses[i], along0, g.waypoints[i + 1][2]]),
                       g.speed))
    return out


def leg_vector(leg: Leg, t_from: float) -> np.ndarray:
    """The ``leg`` block for a call whose integrator time 0 is the run's ``t_from`` (s).

    The generated point is along0 + U t_int, so along0 moves on by U (t_from - leg.t).

    Parameters
    ----------
    leg : Leg
    t_from : float
        s, the run's time at t_int = 0
    """
    v = leg.vector.copy()
    v[4] = v[4] + v[0] * leg.speed * (t_from - leg.t)
    return v
