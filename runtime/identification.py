"""Hydrodynamic coefficients from logged motion: equation-error weighted least squares.

The rigid-body and restoring parts of the model are known; the hydrodynamic coefficients
theta (added mass, damping, cross-flow drag) enter the body-frame equations linearly
(Fossen 2021 eq. 6.2 with M_A, C_A and D linear in them):

    tau = M(theta) nu_dot + C(nu, theta) nu + D(nu, theta) nu + g(eta) = tau_0 + Phi(eta, nu, nu_dot) theta

The regressor Phi is read off the generated model itself, column by column: the inverse
dynamics tau = M (nu_dot - f(eta, nu, tau=0)) evaluated with theta = e_j and with theta = 0
(:func:`regressor`), so it is the same model the simulations run, and its linearity is
checked on the data (:data:`LINEARITY_TOLERANCE`). nu_dot comes from a Savitzky-Golay
differentiator (:func:`smooth_derivative`: a cubic over a window, the derivative of the fit).

:func:`least_squares` gives the estimates, their standard errors and 95 % intervals, the
condition of the problem and the directions in coefficient space the data do not excite.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from auvrac.core.errors import BadInputError

if TYPE_CHECKING:
    from .loader import LoadedBundle

__all__ = ["smooth_derivative", "inverse_dynamics", "regressor", "integral_regressor", "least_squares", "Estimate",
           "nrmse",
           "LINEARITY_TOLERANCE", "EXCITED_BELOW"]

#: |tau(theta) - tau_0 - Phi theta| relative to |tau| above which the model is not linear in theta.
LINEARITY_TOLERANCE = 1e-8
#: A singular value of the scaled regressor below this fraction of the largest marks a direction the data
#: do not excite.
EXCITED_BELOW = 1e-3


def smooth_derivative(t_s: np.ndarray, y: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """y smoothed and its time derivative, by a Savitzky-Golay cubic over ``window_s``.

    Parameters
    ----------
    t_s : ndarray (N,)
        Uniformly spaced times, s.
    y : ndarray (k, N)
        Signals (rows).
    window_s : float
        Width of the fitting window, s (rounded to an odd number of samples, at least 5).

    Returns
    -------
    (ndarray (k, N), ndarray (k, N))
        The smoothed signal and its derivative per second.
    """
    from scipy.signal import savgol_filter

    dt = float(np.median(np.diff(t_s)))
    n = max(5, int(round(window_s / dt)) | 1)
    if n > t_s.size:
        raise BadInputError(f"the log has {t_s.size} samples, fewer than the {n} of one smoothing window "
                            f"({window_s:g} s)", "give a longer log or a shorter --window")
    smooth = savgol_filter(y, n, 3, axis=-1, mode="interp")
    return smooth, savgol_filter(y, n, 3, deriv=1, delta=dt, axis=-1, mode="interp")


def inverse_dynamics(model: LoadedBundle, p: np.ndarray, eta: np.ndarray, nu: np.ndarray,
                     nu_dot: np.ndarray) -> np.ndarray:
    """tau = M(p) (nu_dot - f(eta, nu, 0, p)) along a log, from the generated functions.

    Parameters
    ----------
    model : LoadedBundle
        The vehicle's model bundle.
    p : ndarray
        Its parameter vector.
    eta, nu, nu_dot : ndarray (6, N)
        m and rad; m/s and rad/s; per second.

    Returns
    -------
    ndarray (6, N)
        N, N m.
    """
    n = eta.shape[1]
    fd = model.function("forward_dynamics").map(n)
    _, free = fd(eta, nu, np.zeros((6, n)), np.tile(np.asarray(p, float)[:, None], (1, n)))
    M = np.array(model.function("M")(p))
    return M @ (nu_dot - np.array(free))


def _affine_columns(evaluate, values: dict, coefficients: list[str], unit: str,
                    check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(f(0), Phi) of f(theta) = f(0) + Phi theta, read column by column: f with one coefficient 1, the others 0.

    ``evaluate(values) -> ndarray`` is the model's quantity with the given parameter values. With
    ``check``, f at the vehicle's own values must equal f(0) + Phi theta (:data:`LINEARITY_TOLERANCE`),
    else a BadInputError names the coefficients.
    """
    zero = {**values, **{c: 0.0 for c in coefficients}}
    base = evaluate(zero)
    Phi = np.stack([evaluate({**zero, c: 1.0}) - base for c in coefficients], axis=1)
    if check:
        full = evaluate(values)
        gap = np.abs(full - base - Phi @ np.array([values[c] for c in coefficients])).max()
        if gap > LINEARITY_TOLERANCE * (1.0 + np.abs(full).max()):
            raise BadInputError(f"the model is not linear in {', '.join(coefficients)} along the log (gap "
                                f"{gap:.3g} {unit})", "identify the added-mass, damping and cross-flow drag "
                                "coefficients only")
    return base, Phi


def regressor(model: LoadedBundle, values: dict, coefficients: list[str], eta: np.ndarray, nu: np.ndarray,
              nu_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, tau_0) of tau = tau_0 + Phi theta along a log, theta the named coefficients.

    Parameters
    ----------
    model : LoadedBundle
    values : dict of str to float
        Every parameter of the vehicle (SI); those in ``coefficients`` are what is estimated.
    coefficients : list of str
    eta, nu, nu_dot : ndarray (6, N)

    Returns
    -------
    Phi : ndarray (6 N, n_c)
        Rows in the order of ``tau.T.ravel()`` (sample by sample, six forces each).
    tau_0 : ndarray (6 N,)

    Raises
    ------
    BadInputError
        When the model is not linear in the coefficients along the log (one of them enters it
        otherwise, e.g. a geometric length).
    """
    def evaluate(p: dict) -> np.ndarray:
        return inverse_dynamics(model, model.parameter_vector("p", p), eta, nu, nu_dot).T.ravel()

    tau_0, Phi = _affine_columns(evaluate, values, coefficients, "N")
    return Phi, tau_0


def _window_integrals(model: LoadedBundle, t: np.ndarray, eta: np.ndarray, nu: np.ndarray, width: int):
    """``integrals(p, starts)``: M(p) (nu(t_k + T) - nu(t_k)) + int_{t_k}^{t_k + T} (C nu + D nu + g) dt, (6, windows).

    The log is converted for CasADi once and p is broadcast, not copied per sample.
    """
    import casadi as ca

    n = eta.shape[1]
    fd = model.function("forward_dynamics").map("forward_dynamics_log", "serial", n, [3], [])
    eta_dm, nu_dm, zero = ca.DM(eta), ca.DM(nu), ca.DM.zeros(6, n)
    M_of = model.function("M")

    def integrals(p: np.ndarray, starts: np.ndarray) -> np.ndarray:
        _, free = fd(eta_dm, nu_dm, zero, ca.DM(np.asarray(p, float)))
        M = np.array(M_of(p))
        forces = -M @ np.array(free)                          # C nu + D nu + g = -M f(eta, nu, 0)
        cumulative = np.concatenate([np.zeros((6, 1)), np.cumsum((forces[:, 1:] + forces[:, :-1]) / 2 * np.diff(t),
                                                                 axis=1)], axis=1)
        return M @ (nu[:, starts + width] - nu[:, starts]) + cumulative[:, starts + width] - cumulative[:, starts]

    return integrals


def integral_regressor(model: LoadedBundle, values: dict, coefficients: list[str], t: np.ndarray, eta: np.ndarray,
                       nu: np.ndarray, tau: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, b) of the equations of motion integrated over consecutive windows: no derivative of the data.

    Over each window [t_k, t_k + T] (Fossen 2021 eq. 6.2 integrated; the "integral method" of
    equation-error identification), M (nu(t_k + T) - nu(t_k)) + int (C nu + D nu + g) dt =
    int tau dt, affine in the coefficients: b = int tau dt - (the same with theta = 0) = Phi theta.
    Noise in nu enters through two samples per window instead of through a differentiator, which is
    what biases the pointwise form (:func:`regressor`) under realistic sensor noise. The noise at a
    window's two ends is in both Phi (through M's added mass times the velocity change) and b, which
    still biases least squares a little (errors in the variables); the instruments Z are the same
    regressor on the window moved by one sample, whose end samples carry independent noise, so the
    instrumental-variable estimate (:func:`least_squares` with ``instruments``) is free of that bias.
    Windows are two samples apart: no sample is shared, residuals are independent for white noise.

    Parameters
    ----------
    model : LoadedBundle
    values : dict of str to float
    coefficients : list of str
    t : ndarray (N,)
        s, uniform.
    eta, nu, tau : ndarray (6, N)
    window_s : float
        T, s.

    Returns
    -------
    Phi : ndarray (6 W, n_c)
    b : ndarray (6 W,)
    Z : ndarray (6 W, n_c)
        Instruments: Phi on the windows moved by one sample.

    Raises
    ------
    BadInputError
        For a window longer than the log, or a model not linear in the coefficients.
    """
    width = int(round(window_s / float(np.median(np.diff(t)))))
    if width < 1 or width >= t.size:
        raise BadInputError(f"a window of {window_s:g} s does not fit a log of {t[-1] - t[0]:g} s",
                            "give a window shorter than the log (e.g. --window 2)")
    if width + 3 > t.size:
        raise BadInputError(f"a window of {window_s:g} s does not fit a log of {t[-1] - t[0]:g} s",
                            "give a window shorter than the log (e.g. --window 2)")
    starts = np.arange(0, t.size - width - 1, width + 2)   # windows two samples apart; +1 is the instruments'
    cumulative = np.concatenate([np.zeros((6, 1)), np.cumsum((tau[:, 1:] + tau[:, :-1]) / 2 * np.diff(t), axis=1)],
                                axis=1)
    rhs = (cumulative[:, starts + width] - cumulative[:, starts]).T.ravel()

    integrals = _window_integrals(model, t, eta, nu, width)
    # the windows and the instruments' windows (moved by one sample) from the same forces along the log
    both = np.concatenate([starts, starts + 1])
    base, columns = _affine_columns(lambda p: integrals(model.parameter_vector("p", p), both).T.ravel(),
                                    values, coefficients, "N s")
    rows = 6 * starts.size
    return columns[:rows], rhs - base[:rows], columns[rows:]


@dataclasses.dataclass
class Estimate:
    """A least-squares estimate of coefficients.

    Attributes
    ----------
    names : list of str
    theta : ndarray
        Estimates, SI.
    std : ndarray
        Standard errors, SI.
    interval : ndarray (n, 2)
        95 % intervals.
    condition : float
        Condition number of the column-scaled, weighted regressor.
    unexcited : list of dict
        Directions the data leave (nearly) undetermined: the singular value relative to the
        largest, and the coefficients it mixes (weights by name).
    excited : ndarray of bool
        Per coefficient: whether it lies (mostly) outside the unexcited directions.
    residual_rms : ndarray (6,)
        RMS of tau - tau_0 - Phi theta per degree of freedom, N and N m.
    samples : int
    """

    names: list[str]
    theta: np.ndarray
    std: np.ndarray
    interval: np.ndarray
    condition: float
    unexcited: list[dict]
    excited: np.ndarray
    residual_rms: np.ndarray
    samples: int


def _weights(residual: np.ndarray) -> np.ndarray:
    """1 / sigma_i per degree of freedom from a first fit's residual, (6,)."""
    sigma = np.sqrt(np.mean(residual.reshape(-1, 6) ** 2, axis=0))
    return 1.0 / np.maximum(sigma, 1e-12 * max(sigma.max(), 1e-300))


def _solve(Phi: np.ndarray, b: np.ndarray, w: np.ndarray, typical: np.ndarray | None):
    """Weighted least squares on scaled columns: theta, (A^T A)^-1 in theta's units, singular values, V.

    Columns are scaled by the coefficients' typical sizes (each column then in N and N m, so
    singular values compare across coefficients), or to unit norm without them; a column that
    is rounding noise next to the others is left out of the solve and shows as unexcited.
    """
    rows = np.tile(w, Phi.shape[0] // 6)
    A = Phi * rows[:, None]
    norms = np.linalg.norm(A, axis=0)
    scale = np.asarray(typical, float) if typical is not None else np.where(norms > 0, 1.0 / np.maximum(norms, 1e-300),
                                                                            1.0)
    As = A * scale
    sizes = np.linalg.norm(As, axis=0) if typical is not None else norms
    dead = sizes < 1e-10 * sizes.max()
    As[:, dead] = 0.0
    U, s, Vt = np.linalg.svd(As, full_matrices=False)
    keep = s > s[0] * 1e-12
    x = Vt[keep].T @ ((U[:, keep].T @ (b * rows)) / s[keep])
    cov = (Vt[keep].T / s[keep] ** 2) @ Vt[keep]
    return x * scale, cov * np.outer(scale, scale), s, Vt


def _solve_iv(Phi: np.ndarray, Z: np.ndarray, b: np.ndarray, w: np.ndarray, typical: np.ndarray | None):
    """Weighted instrumental variables: theta = (Z^T Phi)^-1 Z^T b on scaled columns, and
    (Z^T Phi)^-1 Z^T Z (Phi^T Z)^-1 in theta's units (times sigma^2 the covariance)."""
    rows = np.tile(w, Phi.shape[0] // 6)
    A, Zw = Phi * rows[:, None], Z * rows[:, None]
    norms = np.linalg.norm(A, axis=0)
    scale = np.asarray(typical, float) if typical is not None else np.where(norms > 0, 1.0 / np.maximum(norms, 1e-300),
                                                                            1.0)
    As, Zs = A * scale, Zw * scale
    sizes = np.linalg.norm(As, axis=0) if typical is not None else norms
    live = sizes >= 1e-10 * sizes.max()
    G = np.linalg.pinv(Zs[:, live].T @ As[:, live], rcond=1e-12)
    x, cov = np.zeros(Phi.shape[1]), np.full((Phi.shape[1], Phi.shape[1]), 0.0)
    x[live] = G @ (Zs[:, live].T @ (b * rows))
    cov[np.ix_(live, live)] = G @ (Zs[:, live].T @ Zs[:, live]) @ G.T
    cov[~live, ~live] = np.inf
    _, s, Vt = np.linalg.svd(np.where(live, As, 0.0), full_matrices=False)
    return x * scale, cov * np.outer(scale, scale), s, Vt


def least_squares(Phi: np.ndarray, b: np.ndarray, names: list[str], typical: np.ndarray | None = None,
                  instruments: np.ndarray | None = None) -> Estimate:
    """Weighted least squares of b = Phi theta, each degree of freedom weighted by its residual's 1/sigma.

    Parameters
    ----------
    Phi : ndarray (6 N, n)
    b : ndarray (6 N,)
        tau - tau_0.
    names : list of str
    typical : ndarray (n,), optional
        Typical magnitudes of the coefficients, SI (e.g. a base vehicle's values): the
        excitation of each direction is judged in newtons of force it explains. Default:
        every column scaled to unit norm.
    instruments : ndarray (6 N, n), optional
        Z of :func:`integral_regressor`: instrumental variables instead of least squares, free
        of the bias that noise in Phi causes; the weights are then iterated on its residual.
    """
    typical = None if typical is None else np.where(np.abs(typical) > 0, np.abs(typical), 1.0)
    theta, _, _, _ = _solve(Phi, b, np.ones(6), typical)
    for _ in range(1 if instruments is None else 3):
        w = _weights(b - Phi @ theta)                    # per-DOF noise levels from the last fit
        theta, cov, s, Vt = (_solve(Phi, b, w, typical) if instruments is None
                             else _solve_iv(Phi, instruments, b, w, typical))
    residual = b - Phi @ theta
    dof = max(b.size - theta.size, 1)
    sigma2 = float(np.sum((residual * np.tile(w, Phi.shape[0] // 6)) ** 2) / dof)
    std = np.sqrt(np.diag(cov) * sigma2)
    weak = [k for k in range(s.size) if s[k] < EXCITED_BELOW * s[0]]
    unexcited = [{"relative_singular_value": float(s[k] / s[0]),
                  "mixes": {names[j]: float(Vt[k, j]) for j in np.argsort(-np.abs(Vt[k])) if abs(Vt[k, j]) > 0.1}}
                 for k in weak]
    share = np.sum(Vt[weak] ** 2, axis=0) if weak else np.zeros(len(names))
    return Estimate(names=list(names), theta=theta, std=std, interval=np.c_[theta - 1.96 * std, theta + 1.96 * std],
                    condition=float(s[0] / s[-1]) if s[-1] > 0 else float("inf"), unexcited=unexcited,
                    excited=(share < 0.5) & np.isfinite(std), samples=b.size // 6,
                    residual_rms=np.sqrt(np.mean(residual.reshape(-1, 6) ** 2, axis=0)))


def nrmse(measured: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """Normalised RMS error per row: RMS(measured - predicted) / (max - min of measured), (k,).

    Parameters
    ----------
    measured, predicted : ndarray (k, N)
    """
    span = np.ptp(measured, axis=1)
    return np.sqrt(np.mean((measured - predicted) ** 2, axis=1)) / np.where(span > 0, span, 1.0)
