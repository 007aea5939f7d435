"""Readers of a scenario's ``[sea]`` and ``[guidance]`` tables (docs/formats.md has every key)."""

from __future__ import annotations

import math

import numpy as np

from auvrac.core.bundle_names import SEA_COMPONENTS as MAX_SEA_COMPONENTS
from auvrac.core.strict_toml import TableReader

from .guidance_legs import GUIDANCE_KINDS, Guidance
from .sea_state import SPECTRA, Sea

__all__ = ["read_sea", "read_guidance", "MAX_SEA_COMPONENTS"]

def read_sea(r: TableReader | None) -> Sea | None:
    """The ``[sea]`` table: spectrum, Hs, Tp, gamma, direction, spreading, components, seed, depth, band.

    Parameters
    ----------
    r : TableReader or None
    """
    if r is None:
        return None
    spectrum = r.string("spectrum", "wave spectrum", choices=SPECTRA)
    Hs = r.number("Hs", "significant wave height, m", positive=True)
    Tp = r.number("Tp", "peak period, s", positive=True)
    gamma = r.number("gamma", "JONSWAP peak enhancement", required=False, positive=True)
    if gamma is not None and spectrum != "jonswap":
        raise r.fail("gamma", "is set for a Pierson-Moskowitz sea", "remove it, or use spectrum = \"jonswap\"")
    if gamma is not None and not 1.0 <= gamma <= 7.0:
        raise r.fail("gamma", f"is {gamma}; the spectrum's normalisation holds for 1 <= gamma <= 7",
                     "use a value in [1, 7] (3.3 is the JONSWAP mean)")
    direction = math.radians(r.number("direction_deg", "mean direction the waves travel toward, from north, "
                                      "deg", required=False) or 0.0)
    spreading = r.number("spreading", "exponent n of cos^n directional spreading", required=False, positive=True)
    n = r.integer("components", "number of wave components", required=False, minimum=1) or MAX_SEA_COMPONENTS
    if n > MAX_SEA_COMPONENTS:
        raise r.fail("components", f"is {n}; the generated code has {MAX_SEA_COMPONENTS}",
                     f"use at most {MAX_SEA_COMPONENTS}")
    seed = r.integer("seed", "seed of the frequencies, directions and phases", required=False, minimum=0) or 0
    depth = _depth(r)
    band = r.vector("band", 2, "frequency band as multiples of the peak frequency", required=False) or (0.6, 3.0)
    if not 0 < band[0] < 1 < band[1]:
        raise r.fail("band", f"is {list(band)}; it must bracket the peak: 0 < low < 1 < high",
                     "use e.g. [0.6, 3.0]")
    r.finish()
    return Sea(spectrum, Hs, Tp, 1.0 if spectrum == "pierson-moskowitz" else (gamma or 3.3), direction, spreading,
               n, seed, depth, (float(band[0]), float(band[1])))


def _depth(r: TableReader) -> float:
    """``water_depth``: a number of metres or the string "deep"."""
    if r.has("water_depth") and isinstance(r.table["water_depth"], str):
        r.string("water_depth", "water depth", choices=("deep",))
        return math.inf
    return r.number("water_depth", "water depth, m, or \"deep\"", required=False, positive=True) or math.inf


def read_guidance(r: TableReader | None) -> Guidance | None:
    """The ``[guidance]`` table: kind, waypoints, speed, lookahead, kappa.

    Parameters
    ----------
    r : TableReader or None
    """
    if r is None:
        return None
    kind = r.string("kind", "guidance law", choices=GUIDANCE_KINDS)
    waypoints = np.array(r.matrix("waypoints", 3, "waypoints x, y, z (NED), m"))
    if waypoints.shape[0] < 2:
        raise r.fail("waypoints", "has one waypoint; a leg needs two", "give at least two [x, y, z] rows")
    lengths = np.hypot(*np.diff(waypoints[:, :2], axis=0).T)
    if np.any(lengths < 1e-6):
        k = int(np.flatnonzero(lengths < 1e-6)[0])
        raise r.fail("waypoints", f"rows {k} and {k + 1} have the same x, y: the leg between them has no course",
                     "remove the repeated waypoint (depth changes go with a horizontal leg)")
    speed = r.number("speed", "speed of the along-path point, m/s", positive=True)
    lookahead = r.number("lookahead", "LOS lookahead distance Delta, m", positive=True)
    kappa = r.number("kappa", "ILOS integral gain", required=False, nonnegative=True)
    if kind == "los" and kappa:
        raise r.fail("kappa", "is set for plain LOS", "remove it, or use kind = \"ilos\"")
    if kind == "ilos" and not kappa:
        raise r.fail("kappa", "is missing or 0 for ILOS (required: the integral gain)",
                     "add e.g. `kappa = 0.5`, or use kind = \"los\"")
    r.finish()
    return Guidance(kind, waypoints, speed, lookahead, kappa or 0.0)
