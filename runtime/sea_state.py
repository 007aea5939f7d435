"""An irregular sea from a spectrum: JONSWAP and Pierson-Moskowitz, discretised into seeded components.

- Spectra (DNV-RP-C205, 2010, sec. 3.5.5), S(omega) in m^2 s/rad:
  S_PM(w) = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4), wp = 2 pi / Tp;
  S_J(w) = A_g S_PM(w) gamma^exp(-(w - wp)^2 / (2 s^2 wp^2)), A_g = 1 - 0.287 ln(gamma),
  s = 0.07 for w <= wp, 0.09 above (Pierson-Moskowitz is gamma = 1).
- Directional spreading D(b) proportional to cos^n(b - b0) for |b - b0| < pi/2
  (DNV-RP-C205 eq. 3.5.23), or long-crested (all components at b0).
- Discretisation: the band [band[0], band[1]] x wp is cut into equal bins; each
  component takes a frequency drawn uniformly inside its bin (the record does not
  repeat after 2 pi / d_omega), a direction drawn from D by its inverse
  distribution, a uniform phase, and the amplitude a_i = sqrt(2 m0_i), m0_i the
  spectrum's integral over the bin (Faltinsen 1990 eq. 2.60 with the bin's energy
  rather than S at one point: the components carry the band's energy exactly,
  whatever the draw); one seed fixes all three draws.
- Wave numbers solve the dispersion relation w^2 = g k tanh(k h) (Newton's method);
  k = w^2 / g in deep water.

The spectra are written here (a dozen lines of NumPy) rather than taken from
wavespectra, which the tests use as the independent reference: that library's
spectra are xarray objects in Hz, and the run time needs only these two formulas.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SPECTRA", "Sea", "spectrum", "wave_numbers", "components", "sea_values", "elevation_statistics"]

#: The spectra a scenario may name.
SPECTRA = ("jonswap", "pierson-moskowitz")
#: Water depth that stands for deep water in the generated code, m (exp(-2 k h) underflows to 0).
DEEP = 1.0e6


@dataclass(frozen=True)
class Sea:
    """A sea state (the scenario's ``[sea]`` table; docs/formats.md).

    Attributes
    ----------
    spectrum : str
        ``"jonswap"`` or ``"pierson-moskowitz"``.
    Hs : float
        Significant wave height, m.
    Tp : float
        Peak period, s.
    gamma : float
        JONSWAP peak enhancement, - (1 for Pierson-Moskowitz).
    direction : float
        Mean direction the waves travel toward, from north toward east, rad.
    spreading : float or None
        Exponent n of cos^n spreading; None: long-crested.
    components : int
        Number of components.
    seed : int
    depth : float
        Water depth, m (math.inf: deep water).
    band : tuple of float
        Frequency band, as multiples of the peak frequency.
    """

    spectrum: str
    Hs: float
    Tp: float
    gamma: float = 3.3
    direction: float = 0.0
    spreading: float | None = None
    components: int = 24
    seed: int = 0
    depth: float = math.inf
    band: tuple[float, float] = (0.6, 3.0)


def spectrum(omega: np.ndarray, sea: Sea) -> np.ndarray:
    """S(omega), m^2 s/rad (see the module docstring).

    Parameters
    ----------
    omega : ndarray
        rad/s, > 0
    sea : Sea
    """
    w = np.asarray(omega, dtype=float)
    wp = 2 * np.pi / sea.Tp
    pm = 5.0 / 16.0 * sea.Hs**2 * wp**4 * w**-5 * np.exp(-1.25 * (w / wp) ** -4)   # DNV-RP-C205 eq. 3.5.4
    if sea.spectrum == "pierson-moskowitz" or sea.gamma == 1.0:
        return pm
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = sea.gamma ** np.exp(-((w - wp) ** 2) / (2 * sigma**2 * wp**2))
    return (1 - 0.287 * np.log(sea.gamma)) * pm * peak                             # DNV-RP-C205 eq. 3.5.5


def wave_numbers(omega: np.ndarray, depth: float, g: float) -> np.ndarray:
    """k solving omega^2 = g k tanh(k h), rad/m (deep water: omega^2 / g).

    Parameters
    ----------
    omega : ndarray
        rad/s
    depth : float
        m (math.inf: deep)
    g : float
        m/s^2
    """
    w = np.asarray(omega, dtype=float)
    k = w**2 / g
    if not math.isfinite(depth):
        return k
    k = np.maximum(k, w / np.sqrt(g * depth))             # a start above the root for Newton
    for _ in range(50):
        t = np.tanh(k * depth)
        f = g * k * t - w**2
        df = g * t + g * k * depth * (1 - t**2)
        step = f / df
        k = k - step
        if np.all(np.abs(step) <= 1e-14 * k):
            break
    return k


def _directions(sea: Sea, rng: np.random.Generator, n: int) -> np.ndarray:
    """Component directions drawn from cos^n spreading (inverse distribution on a fine grid), rad."""
    if sea.spreading is None:
        return np.full(n, sea.direction)
    grid = np.linspace(-np.pi / 2, np.pi / 2, 4001)
    cdf = np.cumsum(np.cos(grid) ** sea.spreading)
    cdf = (cdf - cdf[0]) / (cdf[-1] - cdf[0])
    return sea.direction + np.interp(rng.uniform(size=n), cdf, grid)


def _bin_energy(edges: np.ndarray, sea: Sea, points: int = 33) -> np.ndarray:
    """The spectrum's integral over each bin, m^2 (Simpson's rule on ``points`` points per bin)."""
    u = np.linspace(0.0, 1.0, points)
    w = edges[:-1, None] + u[None, :] * np.diff(edges)[:, None]
    weights = np.ones(points)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    return (spectrum(w, sea) @ weights) * np.diff(edges) / (3 * (points - 1))


def components(sea: Sea, g: float) -> dict[str, np.ndarray]:
    """The sea's components (see the module docstring): a (m), omega (rad/s), k, kx, ky (rad/m), phase (rad).

    Parameters
    ----------
    sea : Sea
    g : float
        m/s^2
    """
    wp = 2 * np.pi / sea.Tp
    edges = np.linspace(sea.band[0] * wp, sea.band[1] * wp, sea.components + 1)
    d_omega = np.diff(edges)
    rng = np.random.default_rng(sea.seed)
    omega = edges[:-1] + rng.uniform(size=sea.components) * d_omega
    beta = _directions(sea, rng, sea.components)
    phase = rng.uniform(0.0, 2 * np.pi, size=sea.components)
    a = np.sqrt(2 * _bin_energy(edges, sea))                              # Faltinsen 1990 eq. 2.60
    k = wave_numbers(omega, sea.depth, g)
    return {"amplitude": a, "omega": omega, "k": k, "kx": k * np.cos(beta), "ky": k * np.sin(beta),
            "phase": phase}


def sea_values(sea: Sea | None, g: float, slots: int) -> dict[str, np.ndarray | float]:
    """The ``sea.*`` parameter blocks of a closed loop with ``slots`` components (unused: a = 0).

    Parameters
    ----------
    sea : Sea or None
        None: calm water (every amplitude 0).
    g : float
        m/s^2
    slots : int
        the generated code's component count
    """
    out = {"amplitude": np.zeros(slots), "omega": np.ones(slots), "k": np.ones(slots), "kx": np.ones(slots),
           "ky": np.zeros(slots), "phase": np.zeros(slots)}
    depth = DEEP
    if sea is not None:
        if sea.components > slots:
            raise ValueError(f"the sea has {sea.components} components; the generated code has {slots}")
        for key, values in components(sea, g).items():
            out[key][:sea.components] = values
        depth = sea.depth if math.isfinite(sea.depth) else DEEP
    return {**{f"sea.{k}": v for k, v in out.items()}, "sea.depth": depth}


def elevation_statistics(t: np.ndarray, elevation: np.ndarray, segment_s: float = 512.0) -> dict:
    """Hs and Tp of a surface-elevation record, from its Welch spectrum.

    Hs = 4 sqrt(m0) with m0 the spectrum's integral (the record's variance), Tp
    the period of the spectrum's highest bin.

    Parameters
    ----------
    t : ndarray
        uniform times, s
    elevation : ndarray
        m
    segment_s : float
        Welch segment length, s (the bin width is 2 pi / segment_s rad/s)

    Returns
    -------
    dict
        ``Hs`` (m), ``Tp`` (s), ``omega`` (rad/s), ``S`` (m^2 s/rad), ``d_omega`` (rad/s).
    """
    from scipy.signal import welch  # only here: a run of up-to-date code imports no more than it needs

    dt = float(t[1] - t[0])
    nper = min(elevation.size, int(round(segment_s / dt)))
    f, Pf = welch(elevation - np.mean(elevation), fs=1.0 / dt, nperseg=nper)
    omega, S = 2 * np.pi * f, Pf / (2 * np.pi)
    d_omega = float(omega[1] - omega[0])
    m0 = float(np.sum(S) * d_omega)
    peak = int(np.argmax(S[1:])) + 1
    return {"Hs": 4 * np.sqrt(m0), "Tp": 2 * np.pi / omega[peak], "omega": omega, "S": S, "d_omega": d_omega}
