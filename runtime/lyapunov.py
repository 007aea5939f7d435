"""The Lyapunov claims checked against the real model and real runs (NumPy only).

- :func:`inertia_mismatch`: how large M_eta(eta) - M0 is over an attitude
  envelope, and how fast it changes per unit angular rate, so that the
  paper's alpha (eq. 4) is a number for a given vehicle.
- :func:`integrated_inequality`: eq. (19) for Theorem 1, and its Theorem 2 /
  Remark 5 analogue, evaluated at every output time of a simulated run with
  the true alpha, beta and Theta_p; V and the bound are generated code, the
  same expressions the verifier proves.
"""

from __future__ import annotations

import numpy as np

from auvrac.core.bundle_names import c_name

from .loader import LoadedBundle
from .result import Result
from .scenario import Scenario

__all__ = ["inertia_mismatch", "integrated_inequality"]


def inertia_mismatch(model: LoadedBundle, p_model: np.ndarray, vehicle_name: str, M0: np.ndarray,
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
    a, b, c = np.meshgrid(np.linspace(-lim, lim, steps), np.linspace(-lim, lim, steps),
                          np.linspace(-np.pi, np.pi, steps), indexing="ij")
    att = np.column_stack([a.ravel(), b.ravel(), c.ravel()])          # (G, 3), rad
    G = att.shape[0]
    rng = np.random.default_rng(seed)
    directions = rng.standard_normal((64, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    h = 1e-6
    # M_eta at every attitude and at +-h on each angle: one batched call of 7 G points.
    shifts = np.vstack([np.zeros(3), *(s * h * np.eye(3)[i] for i in range(3) for s in (1.0, -1.0))])
    eta = np.zeros((6, 7 * G))
    eta[3:] = (att[None, :, :] + shifts[:, None, :]).reshape(7 * G, 3).T
    M = np.array(f.map(7 * G)(eta, p_model)).reshape(6, 7, G, 6).transpose(1, 2, 0, 3)   # (7, G, 6, 6)
    M = (M + M.transpose(0, 1, 3, 2)) / 2
    n1 = np.abs(np.linalg.eigvalsh(M[0] - M0)).max(axis=1)
    D = np.stack([(M[1 + 2 * i] - M[2 + 2 * i]) / (2 * h) for i in range(3)])       # (3, G, 6, 6)
    Md = np.einsum("ui,igjk->ugjk", directions, D)                                # (64, G, 6, 6)
    n2 = np.abs(np.linalg.eigvalsh(Md)).max(axis=2).max(axis=0)                   # per attitude
    k1, k2 = int(np.argmax(n1)), int(np.argmax(n2))
    best1, best2, at1, at2 = n1[k1], n2[k2], att[k1], att[k2]
    return {"envelope_deg": roll_pitch_deg, "alpha1": float(best1),
            "alpha1_at_deg": np.rad2deg(at1).tolist() if at1 is not None else None,
            "alpha2_per_rad_s": float(best2),
            "alpha2_at_deg": np.rad2deg(at2).tolist() if at2 is not None else None}


def _interval_integrals(t: np.ndarray, right: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trapezoid integrals of a rate over each output interval, and a bound on their error.

    ``right[k]`` is the rate just after t_k and ``left[k]`` just before it (they
    differ where an input jumps at t_k); the error bound is dt^3/12 |f''| from
    second differences.
    """
    dt = np.diff(t)
    pieces = (right[:-1] + left[1:]) / 2 * dt
    second = np.zeros_like(pieces)
    if t.size > 2:
        d2 = np.abs(np.diff(right, 2))
        second[1:] = d2
        second[0] = d2[0]
    return pieces, dt * second / 12


def integrated_inequality(result: Result, scenario: Scenario | None = None) -> dict:
    """Margin of the integrated Lyapunov inequality at every output time.

    V(T) - V(0) <= int_0^T bound dt, with V and the bound generated from the
    declarations the verifier proves (:mod:`auvrac.derive.claims`), evaluated
    with the run's true Theta_p and its measured alpha and beta. For Theorem 1
    the bound is that of eq. (16), whose integral is eq. (19) with the squared
    term kept; for Theorem 2 that of eq. (28); with a dead zone its term is in
    the bound. Rates are integrated by the trapezoid rule over the output grid.

    Parameters
    ----------
    result : Result
        a simulated run
    scenario : Scenario, optional
        unused (kept for callers of auvrac 0.1)

    Returns
    -------
    dict
        ``margin`` (array: V(0) + int bound - V(t)), ``smallest`` (over t > 0), ``at_t``,
        ``relative`` (smallest margin over V(0) + the integrals of |dissipation| and
        |supply|), ``tolerance`` (the trapezoid rule's error bound plus 1e-9 of the scale)
        and ``holds`` (no margin below minus the tolerance).
    """
    t = result.t
    V, bound, left = result["V"], result["bound"], result["bound_left"]
    pieces, errors = _interval_integrals(t, bound, left)
    integral = np.r_[0.0, np.cumsum(pieces)]
    error = np.r_[0.0, np.cumsum(errors)]
    margin = V[0] + integral - V
    k = 1 + int(np.argmin(margin[1:])) if t.size > 1 else 0   # at t = 0 the margin is 0 by definition
    diss, sup = result["dissipation"], result["supply"]
    scale = V[0] + np.sum(np.abs(_interval_integrals(t, diss, diss)[0])) + np.sum(
        np.abs(_interval_integrals(t, sup, sup)[0])) + 1e-300
    tolerance = error + 1e-9 * scale
    return {"margin": margin, "smallest": float(margin[k]), "at_t": float(t[k]),
            "relative": float(margin[k] / scale), "tolerance": float(tolerance[k]),
            "holds": bool(np.all(margin >= -tolerance))}
