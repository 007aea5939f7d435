"""Whether a law survives being sampled: the gain its robust and adaptive terms put on S, against the hold's limit.

Near S = 0 the laws act on S = e_dot + e like a gain K + g(t) I, with

    g = alpha_hat / 2 + (alpha_hat^2 ||S_r||^2 + beta_hat^2) / c(t)

(the derivatives at S = 0 of alpha_hat (S/2 + alpha_hat S ||S_r||^2 / (alpha_hat
||S_r|| ||S|| + c)), paper eq. 7, and of beta_hat^2 S / (||S|| beta_hat + c),
eq. 22). On the nominal plant M0 S_dot = -(K + g I) S, a force held over a
period h (zero-order hold) gives S(k+1) = (I - h M0^-1 (K + g I)) S(k), which
is stable only while

    h lambda_max(M0^-1 (K + g I)) < 2.

That is the bound this module checks, derived from the hold, not tuned; its
only simplifications are the nominal inertia and S's linearisation at 0 (the
plant's own damping helps, a measurement delay hurts). With c(t) = delta
exp(-sigma t), g grows without bound, so every rate is passed eventually; with
the floor c >= c_min (the ``-floor`` laws) g stays below (alpha_hat^2
||S_r||^2 + beta_hat^2) / c_min + alpha_hat / 2, and the check is over the
scenario's run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SampledCheck", "gain_limit", "rate_needed", "gain_along", "check_sampled_gain"]


def _lam_max(M0: np.ndarray, K: np.ndarray, g: float) -> float:
    return float(np.max(np.linalg.eigvals(np.linalg.solve(M0, K + g * np.eye(K.shape[0]))).real))


def gain_limit(M0: np.ndarray, K: np.ndarray, rate_hz: float) -> float:
    """The largest g with h lambda_max(M0^-1 (K + g I)) < 2 at h = 1/rate (0 if K alone passes it), N/(m/s).

    Parameters
    ----------
    M0 : ndarray (6, 6)
        Nominal inertia, kg and kg m^2.
    K : ndarray (6, 6)
        The law's gain on S.
    rate_hz : float
        Sampling rate, Hz.
    """
    limit = 2.0 * rate_hz
    if _lam_max(M0, K, 0.0) >= limit:
        return 0.0
    lo, hi = 0.0, 1.0
    while _lam_max(M0, K, hi) < limit:
        lo, hi = hi, hi * 2.0
        if hi > 1e30:
            return float("inf")
    for _ in range(60):                      # lambda_max is increasing in g: bisection
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _lam_max(M0, K, mid) < limit else (lo, mid)
    return lo


def rate_needed(M0: np.ndarray, K: np.ndarray, g: float) -> float:
    """The slowest rate at which K + g I passes the hold's limit, Hz: lambda_max(M0^-1 (K + g I)) / 2.

    Parameters
    ----------
    M0, K : ndarray (6, 6)
    g : float
    """
    return _lam_max(M0, K, g) / 2.0


def gain_along(alpha_hat: np.ndarray, beta_hat: np.ndarray, S_r_norm: np.ndarray, c: np.ndarray) -> np.ndarray:
    """g(t) of the module docstring along a run, N/(m/s).

    Parameters
    ----------
    alpha_hat, beta_hat : ndarray (N,)
        The estimates, N m and N.
    S_r_norm : ndarray (N,)
        ||S_r||.
    c : ndarray (N,)
        c(t), W.
    """
    return alpha_hat / 2 + (alpha_hat**2 * S_r_norm**2 + beta_hat**2) / c


@dataclass(frozen=True)
class SampledCheck:
    """The sampled-gain check of one law at one rate.

    Attributes
    ----------
    ok : bool
        The run's largest g is within the limit.
    limit : float
        The largest g the hold allows at the rate.
    largest : float
        The run's largest g, and ``at_t`` where.
    at_t : float
    needed_hz : float
        The slowest rate for the run's largest g.
    floor : bool
        Whether the law's c has a floor.
    text : str
    """

    ok: bool
    limit: float
    largest: float
    at_t: float
    needed_hz: float
    floor: bool
    text: str


def check_sampled_gain(M0: np.ndarray, K: np.ndarray, rate_hz: float, t: np.ndarray, g: np.ndarray,
                       floor: bool) -> SampledCheck:
    """g along a (continuous) run of the scenario against the hold's limit at ``rate_hz``.

    Parameters
    ----------
    M0, K : ndarray (6, 6)
    rate_hz : float
    t, g : ndarray (N,)
        Times, s, and :func:`gain_along`.
    floor : bool
        Whether the law's c(t) has a floor.
    """
    limit = gain_limit(M0, K, rate_hz)
    k = int(np.nanargmax(g))
    largest, at = float(g[k]), float(t[k])
    needed = rate_needed(M0, K, largest)
    ok = largest < limit
    text = (f"at {rate_hz:g} Hz the hold allows a gain on S of at most {limit:.4g} (h lambda_max(M0^-1 (K + g I)) "
            f"< 2); over the scenario the law's robust and adaptive terms reach {largest:.4g} (t = {at:.4g} s), "
            f"which needs {needed:.4g} Hz or faster")
    if not floor:
        passed = np.flatnonzero(g >= limit)
        when = f"; here it passes at t = {t[passed[0]]:.4g} s" if passed.size else ""
        text += ("; c(t) decays to 0 without a floor, so this gain grows without bound and any rate is passed "
                 f"eventually{when} (use the law's -floor variant, c_min > 0)")
    return SampledCheck(ok, limit, largest, at, needed, floor, text)
