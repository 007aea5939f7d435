"""Frequency and step responses of a linearised vehicle, and their figures (``auvrac plot --bode``).

The model is the state-space (A, B, C, D) of :func:`~auvrac.runtime.linearize.linearize`:
x = [eta; nu] (12), u = tau (body frame). The figures show each degree of freedom's
velocity per its own force, nu_i / tau_i, the diagonal the designer reads first
(surge speed per surge force, yaw rate per yaw moment):

- Bode: magnitude (dB of m/s per N, rad/s per N m) and phase (deg) of
  H(j omega) = C (j omega I - A)^-1 B + D;
- step: the response to a unit step of each tau_i alone, from the trim,
  x(t) = int_0^t e^{A s} ds B u (the augmented-matrix exponential, Van Loan 1978),
  which holds for singular A (the integrators of position and, at hover, of
  velocity when the damping is quadratic only).

python-control users get the same model as ``Linearization.as_statespace()``; the
responses here need only NumPy and SciPy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .linearize import frequency_response
from .plots import AXES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["step_response", "velocity_output", "fig_bode", "fig_step", "default_frequencies", "step_horizon",
           "growth_rate"]

#: nu_i / tau_i units per degree of freedom.
_GAIN_UNITS = ("m/s per N", "m/s per N", "m/s per N", "rad/s per N m", "rad/s per N m", "rad/s per N m")


def velocity_output(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C, D) that read nu out of x = [eta; nu].

    Parameters
    ----------
    A : ndarray (12, 12)
    B : ndarray (12, 6)
    """
    C = np.hstack([np.zeros((6, 6)), np.eye(6)])
    return C, np.zeros((6, np.asarray(B).shape[1]))


def step_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """y(t) for a unit step of each input alone, from x(0) = 0.

    Parameters
    ----------
    A, B, C, D : ndarray
        State space, (n, n), (n, m), (q, n), (q, m).
    t_s : ndarray (k,)
        Times, s, >= 0.

    Returns
    -------
    ndarray (k, q, m)
        Output i per unit of input j at each time.
    """
    from scipy.linalg import expm

    A, B, C, D = (np.asarray(m, float) for m in (A, B, C, D))
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A, B
    out = []
    for t in np.asarray(t_s, float):
        if t < 0:
            raise ValueError(f"step response at t = {t} s: times must be >= 0")
        x = expm(big * t)[:n, n:]                       # int_0^t e^{A s} ds B (Van Loan 1978)
        out.append(C @ x + D)
    return np.stack(out)


def default_frequencies(A: np.ndarray) -> np.ndarray:
    """Frequencies, rad/s: two decades either side of the model's nonzero modes (1e-3..1e2 without).

    Parameters
    ----------
    A : ndarray (n, n)
        State matrix, 1/s.
    """
    rates = np.abs(np.linalg.eigvals(np.asarray(A, float)))
    rates = rates[rates > 1e-9]
    lo, hi = (rates.min() / 100, rates.max() * 100) if rates.size else (1e-3, 1e2)
    return np.logspace(np.log10(max(lo, 1e-4)), np.log10(min(hi, 1e3)), 400)


def growth_rate(A: np.ndarray) -> float:
    """The largest real part of A's eigenvalues, 1/s (> 0: the linearised vehicle has an unstable mode).

    Parameters
    ----------
    A : ndarray (n, n)
        State matrix, 1/s.
    """
    return float(np.linalg.eigvals(np.asarray(A, float)).real.max())


def step_horizon(A: np.ndarray) -> float:
    """A length for the step response, s: four time constants of the median decaying mode
    (5 to 120 s), cut to three e-foldings of an unstable mode when there is one.

    Parameters
    ----------
    A : ndarray (n, n)
        State matrix, 1/s.
    """
    real = np.linalg.eigvals(np.asarray(A, float)).real
    decaying = -real[real < -1e-9]
    t_end = float(np.clip(4.0 / np.median(decaying), 5.0, 120.0)) if decaying.size else 60.0
    growth = growth_rate(A)
    return min(t_end, 3.0 / growth) if growth > 1e-9 else t_end


def _stability_note(A: np.ndarray) -> str:
    growth = growth_rate(A)
    return (f"; unstable mode, growth {growth:.3g} 1/s (time constant {1 / growth:.3g} s)" if growth > 1e-9
            else "")


def fig_bode(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, title: str,
             omega_rad_s: np.ndarray | None = None) -> Figure:
    """Bode plot of the diagonal nu_i / tau_i.

    Parameters
    ----------
    A, B, C, D : ndarray
        The linearised vehicle with the velocity output (:func:`velocity_output`).
    title : str
    omega_rad_s : ndarray, optional
        Frequencies, rad/s (default :func:`default_frequencies`).
    """
    import matplotlib.pyplot as plt

    omega = default_frequencies(A) if omega_rad_s is None else np.asarray(omega_rad_s, float)
    H = frequency_response(A, B, C, D, omega)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True, layout="constrained")
    for i, name in enumerate(AXES):
        h = H[:, i, i]
        ax[0].semilogx(omega, 20 * np.log10(np.maximum(np.abs(h), 1e-300)), lw=1.1, label=f"{name}: {_GAIN_UNITS[i]}")
        ax[1].semilogx(omega, np.rad2deg(np.unwrap(np.angle(h))), lw=1.1, label=name)
    ax[0].set_ylabel("|nu_i / tau_i|, dB")
    ax[1].set_ylabel("phase, deg")
    ax[1].set_xlabel("omega, rad/s")
    for a in ax:
        a.grid(alpha=0.3, which="both")
    ax[0].legend(fontsize=7, ncol=2)
    fig.suptitle(f"{title}: frequency response, velocity per force (linearised){_stability_note(A)}",
                 fontsize=10)
    return fig


def fig_step(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, title: str,
             t_end_s: float | None = None) -> Figure:
    """Step responses of nu_i to a unit tau_i, one panel per degree of freedom.

    Parameters
    ----------
    A, B, C, D : ndarray
        The linearised vehicle with the velocity output.
    title : str
    t_end_s : float, optional
        Length of the response, s (default :func:`step_horizon`).
    """
    import matplotlib.pyplot as plt

    t = np.linspace(0.0, step_horizon(A) if t_end_s is None else t_end_s, 301)
    Y = step_response(A, B, C, D, t)
    fig, axes = plt.subplots(2, 3, figsize=(11, 5), sharex=True, layout="constrained")
    for i, ax in enumerate(axes.ravel()):
        ax.plot(t, Y[:, i, i], lw=1.2)
        ax.set_ylabel(f"{AXES[i]}: {_GAIN_UNITS[i]}", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t, s")
    fig.suptitle(f"{title}: nu_i after a unit step of tau_i (linearised){_stability_note(A)}", fontsize=10)
    return fig
