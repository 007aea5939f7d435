"""What varies during a run: segments between known discontinuities, and white noise.

The generated code evaluates the smooth inputs (a periodic disturbance, a
current, a multi-sine reference) as functions of time. What jumps does so at
known times only: a set-point switch and the disturbance onset (and the end
of its ramp). The run is split there into segments; each is integrated by
one integrator call with its own segment parameters (time offset, onset gate,
set-point), so that CVODES restarts exactly where the inputs jump and runs
freely in between. White noise is the one input that is piecewise constant
by nature: one sample per output interval, the integrator's input ``u``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .guidance_legs import NO_LEG, Leg, leg_vector, legs
from .scenario import Disturbance, Reference, Scenario

__all__ = ["time_grid", "noise_inputs", "Segment", "segments", "setpoint_at"]


def time_grid(duration: float, output_step: float) -> np.ndarray:
    """Uniform output times 0, dt, ..., duration, s.

    Parameters
    ----------
    duration : float
        s
    output_step : float
        s
    """
    n = int(round(duration / output_step))
    return np.arange(n + 1) * output_step


def noise_inputs(dist: Disturbance, grid: np.ndarray) -> np.ndarray:
    """White-noise samples, shape (6, len(grid)), N and N m (earth frame, paper eq. 2).

    Column k is the sample acting on the interval (t_{k-1}, t_k] (column 0 is
    not used by the integrator and repeats column 1). Each sample is N(0, q / dt),
    the piecewise-constant discretisation of white noise of two-sided intensity
    q, so that a scenario means the same at any output step; before the noise
    onset the samples are zero.

    Parameters
    ----------
    dist : Disturbance
    grid : ndarray
        output times, s
    """
    n = np.zeros((6, grid.size))
    if grid.size < 2 or not np.any(dist.noise_intensity > 0):
        return n
    dt = np.diff(grid)
    mid = grid[:-1] + dt / 2
    rng = np.random.default_rng(dist.noise_seed)
    samples = rng.standard_normal((6, mid.size)) * np.sqrt(dist.noise_intensity[:, None] / dt[None, :])
    n[:, 1:] = samples * (mid >= dist.noise_onset)[None, :]
    n[:, 0] = n[:, 1]
    return n


@dataclass(frozen=True)
class Segment:
    """A stretch of the run without jumps in the inputs.

    Attributes
    ----------
    k0, k1 : int
        First and last output index (the segment is [t[k0], t[k1]]).
    gate : float
        Disturbance onset gate at t[k0] (0 before the onset, 1 after).
    gate_rate : float
        Its rate on the segment, 1/s (non-zero on the onset ramp).
    setpoint : ndarray (6,)
        The set-point in force, m and rad.
    leg : Leg or None
        The guidance's leg in force (runtime/guidance_legs.py); None without guidance.
    """

    k0: int
    k1: int
    gate: float
    gate_rate: float
    setpoint: np.ndarray
    leg: Leg | None = None

    def leg_block(self, t_from: float) -> np.ndarray:
        """The ``leg`` block of s for a call whose integrator time 0 is the run's ``t_from``, s.

        Parameters
        ----------
        t_from : float
            s
        """
        return NO_LEG if self.leg is None else leg_vector(self.leg, t_from)


def _gate(dist: Disturbance, t: float) -> float:
    if t < dist.onset:
        return 0.0
    if dist.ramp > 0 and t < dist.onset + dist.ramp:
        return (t - dist.onset) / dist.ramp
    return 1.0


def segments(scenario: Scenario, grid: np.ndarray) -> list[Segment]:
    """The segments of a run: split at set-point switches, the onset and the ramp's end.

    Every switching time lies on the output grid (the scenario's loader checks it).

    Parameters
    ----------
    scenario : Scenario
    grid : ndarray
        output times, s
    """
    dist, ref = scenario.disturbance, scenario.reference
    dt = scenario.simulation.output_step
    breaks = {float(t) for t in ref.times}
    if dist.has_periodic():
        breaks |= {dist.onset, dist.onset + dist.ramp}
    run_legs = [] if scenario.guidance is None else legs(scenario.guidance, grid)
    indices = sorted({int(round(t / dt)) for t in breaks if 0 < t < grid[-1]}
                     | {leg.k for leg in run_legs if 0 < leg.k < grid.size - 1})
    edges = [0, *indices, grid.size - 1]
    out = []
    for k0, k1 in zip(edges[:-1], edges[1:], strict=True):
        if k1 <= k0:
            continue
        t0, t1 = grid[k0], grid[k1]
        mid = (t0 + t1) / 2
        gate0 = _gate(dist, t0 + 1e-12 * max(dt, 1.0)) if dist.has_periodic() else 0.0
        rate = 0.0
        if dist.has_periodic() and dist.ramp > 0 and dist.onset <= mid < dist.onset + dist.ramp:
            rate, gate0 = 1.0 / dist.ramp, (t0 - dist.onset) / dist.ramp
        leg = next((g for g in reversed(run_legs) if g.k <= k0), None)
        setpoint = leg.setpoint if leg is not None and leg.setpoint is not None else setpoint_at(ref, mid)
        out.append(Segment(k0, k1, gate0, rate, setpoint, leg))
    return out


def setpoint_at(ref: Reference, t: float) -> np.ndarray:
    """The set-point in force at time t (the last switch at or before t), m and rad.

    Parameters
    ----------
    ref : Reference
    t : float
        s
    """
    index = int(np.searchsorted(ref.times, t, side="right")) - 1
    return ref.setpoints[max(index, 0)]
