"""The Lyapunov claims checked against the real model and real runs (NumPy only).

- :func:`inertia_mismatch`: how large M_eta(eta) - M0 is over an attitude
  envelope, and how fast it changes per unit angular rate, so that the
  paper's alpha (eq. 4) is a number for a given vehicle.
- :func:`integrated_inequality`: eq. (19) for Theorem 1, and its Theorem 2 /
  Remark 5 analogue, evaluated at every output time of a simulated run with
  the true alpha, beta and Theta_p.
"""

from __future__ import annotations

import numpy as np

from auvrac.bundles import c_name

from .result import Result
from .scenario import Scenario

__all__ = ["inertia_mismatch", "integrated_inequality"]


def inertia_mismatch(model, p_model: np.ndarray, vehicle_name: str, M0: np.ndarray,
                     roll_pitch_deg: float = 30.0, steps: int = 13, seed: int = 0) -> dict:
    """Sizes of M_Delta = M_eta(eta) - M0 and of dM_eta/dt over an attitude envelope.

    Parameters
    ----------
    model : LoadedBundle
        The vehicle's model bundle (uses ``{vehicle}_M_eta_model``).
    p_model : ndarray
        Nominal model parameters.
    vehicle_name : str
    M0 : ndarray (6, 6)
    roll_pitch_deg : float
        Envelope |phi|, |theta| <= this, any yaw (deg).
    steps : int
        Grid points per angle.
    seed : int

    Returns
    -------
    dict
        ``alpha1`` = max ||M_eta - M0||_2 over the envelope, and ``alpha2_per_rad_s`` =
        max ||dM_eta/dt||_2 per unit ||(phi_dot, theta_dot, psi_dot)|| (rad/s), with
        the attitudes where they occur.
    """
    f = model[f"{c_name(vehicle_name)}_M_eta_model"]
    lim = np.deg2rad(roll_pitch_deg)
    grid = [(a, b, c) for a in np.linspace(-lim, lim, steps) for b in np.linspace(-lim, lim, steps)
            for c in np.linspace(-np.pi, np.pi, steps)]
    rng = np.random.default_rng(seed)
    directions = rng.standard_normal((64, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    h = 1e-6
    best1, best2, at1, at2 = 0.0, 0.0, None, None
    for att in grid:
        eta = np.r_[0.0, 0.0, 0.0, att]
        M = np.array(f(eta, p_model))
        n1 = np.abs(np.linalg.eigvalsh((M + M.T) / 2 - M0)).max()
        if n1 > best1:
            best1, at1 = n1, att
        D = []
        for i in range(3):
            dp, dm = eta.copy(), eta.copy()
            dp[3 + i] += h
            dm[3 + i] -= h
            D.append((np.array(f(dp, p_model)) - np.array(f(dm, p_model))) / (2 * h))
        for u in directions:
            Md = sum(u[i] * D[i] for i in range(3))
            n2 = np.abs(np.linalg.eigvalsh((Md + Md.T) / 2)).max()
            if n2 > best2:
                best2, at2 = n2, att
    return {"envelope_deg": roll_pitch_deg, "alpha1": float(best1),
            "alpha1_at_deg": np.rad2deg(at1).tolist() if at1 is not None else None,
            "alpha2_per_rad_s": float(best2),
            "alpha2_at_deg": np.rad2deg(at2).tolist() if at2 is not None else None}


def _cumtrapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.zeros_like(t)
    out[1:] = np.cumsum((y[1:] + y[:-1]) / 2 * np.diff(t))
    return out


def integrated_inequality(result: Result, scenario: Scenario) -> dict:
    """Margin of the integrated Lyapunov inequality at every output time.

    Theorem 1, eq. (19):
        V(0) + (delta/sigma)(1 - exp(-sigma T)) + rho/2 int ||d||^2 - int e^T K e - V(T) >= 0,
    with d = d_eta - g_eta - H_Delta the equivalent disturbance of eq. (5), here the
    negative of the run's lumped ``Delta``. Theorem 2 (from eq. 28):
        U(0) + 2 (delta/sigma)(1 - exp(-sigma T)) - int (e^T K e + e_dot^T K e_dot) - U(T) >= 0,
    and with the Remark 5 dead zone the integral of (1 - w) beta_tilde ||S|| is added
    to the right side (what is lost inside the dead zone).

    Parameters
    ----------
    result : Result
        a simulated run
    scenario : Scenario
        its scenario (gains, law)

    Returns
    -------
    dict
        ``margin`` (array), ``smallest`` (over t > 0), ``at_t``, ``relative``
        (smallest margin over V(0) + the integrals) and ``holds`` (no margin below
        -1e-6 of that scale: the output grid's trapezoidal integrals).
    """
    t = result.t
    c = scenario.controller
    K = c.K
    e, e_dot, S = result["e"], result["e_dot"], result["S"]
    V = result["V"]
    eKe = np.einsum("in,ij,jn->n", e, K, e)
    decay = c.delta / c.sigma * (1 - np.exp(-c.sigma * t))
    if c.law == "theorem1":
        d = -result["Delta"]
        supply = decay + c.rho / 2 * _cumtrapz(np.sum(d**2, axis=0), t)
        dissipated = _cumtrapz(eKe, t)
    else:
        supply = 2 * decay
        dissipated = _cumtrapz(eKe + np.einsum("in,ij,jn->n", e_dot, K, e_dot), t)
        if c.law.startswith("remark5"):
            r = np.linalg.norm(e, axis=0)
            u = np.clip((r - c.epsilon) / c.dead_zone_width, 0, 1)
            w = 3 * u**2 - 2 * u**3
            beta = result.metadata["beta_true"]
            supply = supply + _cumtrapz((1 - w) * (beta - result["beta_hat"]) * np.linalg.norm(S, axis=0), t)
    margin = V[0] + supply - dissipated - V
    k = 1 + int(np.argmin(margin[1:])) if t.size > 1 else 0   # at t = 0 the margin is 0 by definition
    scale = V[0] + np.abs(supply).max() + np.abs(dissipated).max()
    return {"margin": margin, "smallest": float(margin[k]), "at_t": float(t[k]),
            "relative": float(margin[k] / scale), "holds": bool(np.all(margin >= -1e-6 * scale))}
