"""Piecewise-constant inputs on the output grid: disturbance and set-points.

CasADi's integrator takes one input column per output time; column k acts on
the interval (t_{k-1}, t_k] (column 0 is not used). Known switching times
(disturbance onset, set-point changes) lie on the grid, so no input jumps
inside an integrator step.
"""

from __future__ import annotations

import numpy as np

from .scenario import Disturbance, Reference

__all__ = ["time_grid", "disturbance_inputs", "setpoint_inputs"]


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


def disturbance_inputs(dist: Disturbance, grid: np.ndarray) -> np.ndarray:
    """d_eta per interval, shape (6, len(grid)), N and N m (earth frame, paper eq. 2).

    White noise: each interval's sample is N(0, q / dt), the piecewise-constant
    discretisation of white noise of two-sided intensity q, so that a scenario
    means the same at any output step. Sinusoid: its value at the interval's
    midpoint, from the onset on.

    Parameters
    ----------
    dist : Disturbance
    grid : ndarray
        output times, s
    """
    dt = np.diff(grid)
    mid = grid[:-1] + dt / 2
    d = np.zeros((6, grid.size))
    if np.any(dist.noise_intensity > 0):
        rng = np.random.default_rng(dist.noise_seed)
        samples = rng.standard_normal((6, mid.size)) * np.sqrt(dist.noise_intensity[:, None] / dt[None, :])
        d[:, 1:] += samples * (mid >= dist.noise_onset)[None, :]
    if np.any(dist.bias != 0) or np.any(dist.amplitude != 0):
        on = (mid >= dist.onset)[None, :]
        d[:, 1:] += on * (dist.bias[:, None] + dist.amplitude[:, None] * np.sin(dist.omega * mid)[None, :])
    d[:, 0] = d[:, 1] if grid.size > 1 else 0.0
    return d


def setpoint_inputs(ref: Reference, grid: np.ndarray) -> np.ndarray:
    """Set-point r per interval, shape (6, len(grid)), m and rad.

    Parameters
    ----------
    ref : Reference
    grid : ndarray
        output times, s
    """
    mid = np.r_[grid[0], grid[:-1] + np.diff(grid) / 2]
    index = np.searchsorted(ref.times, mid, side="right") - 1
    return ref.setpoints[np.clip(index, 0, None)].T
