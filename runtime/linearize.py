"""The generated model linearised at a trim point, and the LQR gain of the LQR baseline.

- :func:`linearize`: (A, B, C, D) of x = [eta; nu], u = tau (body frame), y = x,
  from the CasADi Jacobians of the generated forward dynamics (Fossen 2021,
  eq. 7.190-7.191: eta_dot = J(eta) nu, M nu_dot + C nu + D nu + g = tau), exact
  to rounding (algorithmic differentiation, no finite differences). With
  ``gravity_compensated=True`` the input is instead an earth-frame force v with
  tau = J(eta)^T (g_eta(eta) + v): the restoring forces are cancelled by the
  nominal model, as the PD and LQR baselines do.
- :func:`lqr_feedback`: the LQR gain of the gravity-compensated model at a
  set-point, expressed on the laws' signals [e; e_dot] (e = eta_des - eta).
- :func:`frequency_response`: H(j omega) = C (j omega I - A)^-1 B + D at given frequencies.
- :func:`as_statespace`: a ``control.StateSpace`` when python-control is installed.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from auvrac.core.errors import BadInputError

from .loader import LoadedBundle

__all__ = ["linearize", "lqr_feedback", "frequency_response", "as_statespace"]

#: A trim's residual nu_dot, relative to 1 + max |nu|, above which it is not an equilibrium.
TRIM_TOLERANCE = 1e-9


def linearize(model: LoadedBundle, p: np.ndarray, eta: np.ndarray, nu: np.ndarray | None = None,
              tau: np.ndarray | str | None = None, gravity_compensated: bool = False, trim: bool = True
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the model at a trim point, x = [eta; nu] (12), y = x.

    Parameters
    ----------
    model : LoadedBundle
        The vehicle's loaded model bundle.
    p : ndarray
        Its parameter vector (``model.parameter_vector("p", values)``).
    eta : ndarray (6,)
        Trim position and attitude, m and rad (|pitch| < 90 deg).
    nu : ndarray (6,), optional
        Trim body velocities, m/s and rad/s (default 0).
    tau : ndarray (6,) or "hold", optional
        Trim body force, N and N m (default: the restoring forces g(eta), i.e.
        hovering; ignored when ``gravity_compensated``). ``"hold"``: the force that
        holds ``nu`` (drag, Coriolis and restoring forces balanced), e.g. for a
        forward-speed trim.
    gravity_compensated : bool
        Input v (earth frame, N and N m) with tau = J^T (g_eta + v), trimmed at v = 0.
    trim : bool
        Check that the point is an equilibrium (default). False: the Jacobians at any
        point, e.g. along a trajectory.

    Returns
    -------
    A : ndarray (12, 12)
    B : ndarray (12, 6)
    C : ndarray (12, 12)
        The identity.
    D : ndarray (12, 6)
        Zero.

    Raises
    ------
    BadInputError
        With ``trim``, for a point that is not an equilibrium: nu_dot != 0 there (the message gives the force
        that holds ``nu``), or an attitude that turns (angular rates not zero), or
        pitch at the Euler-angle singularity.
    """
    eta = np.asarray(eta, float)
    if eta.shape != (6,) or not np.all(np.isfinite(eta)):
        raise BadInputError(f"trim eta must be 6 finite numbers, got {eta!r}", "give x, y, z in m and angles in rad")
    if abs(eta[4]) >= np.deg2rad(89.0):
        raise BadInputError(f"trim pitch {np.rad2deg(eta[4]):.1f} deg is at the Euler-angle singularity",
                            "linearise at |pitch| < 89 deg")
    nu = np.zeros(6) if nu is None else np.asarray(nu, float)
    f, J, g_eta = (model.symbolic(q) for q in ("forward_dynamics", "J", "g_eta"))
    x, u = ca.MX.sym("x", 12), ca.MX.sym("u", 6)
    e, n = x[:6], x[6:]
    hold = isinstance(tau, str)
    if hold and tau != "hold":
        raise BadInputError(f"tau = {tau!r} is not a force", 'give 6 numbers (N, N m) or "hold"')
    if gravity_compensated:
        force = ca.mtimes(J(e).T, g_eta(e, p) + u)
        u0 = np.zeros(6)
    else:
        force = u
        u0 = (np.array(ca.mtimes(J(eta).T, g_eta(eta, p))).ravel() if tau is None or hold
              else np.asarray(tau, float))
    eta_dot, nu_dot = f(e, n, force, p)
    rhs = ca.vertcat(eta_dot, nu_dot)
    jac = ca.Function("linearization", [x, u], [ca.jacobian(rhs, x), ca.jacobian(rhs, u), rhs])
    A, B, residual = (np.array(m) for m in jac(np.r_[eta, nu], u0))
    residual = residual.ravel()
    # nu_dot is affine in the input: u0 - B_nu^-1 nu_dot holds nu
    holding = u0 - np.linalg.solve(B[6:], residual[6:])
    if hold:
        u0 = holding
        A, B, residual = (np.array(m) for m in jac(np.r_[eta, nu], u0))
        residual = residual.ravel()
    scale = TRIM_TOLERANCE * (1.0 + np.abs(nu).max())
    if trim and np.abs(residual[3:6]).max() > scale:
        raise BadInputError(f"the trim is not an equilibrium: its attitude turns (Euler-angle rates "
                            f"{np.array2string(residual[3:6], precision=4)} rad/s)",
                            "linearise with zero angular velocities nu[3:6]")
    if trim and np.abs(residual[6:]).max() > scale:
        what = "v (earth frame)" if gravity_compensated else "tau (body frame)"
        raise BadInputError(f"the trim is not an equilibrium: nu_dot = {np.array2string(residual[6:], precision=4)} "
                            f"there", f"give the input that holds nu, {what} = "
                            f"{np.array2string(holding, precision=6, separator=', ')} N and N m "
                            '(or tau="hold"), or nu = 0')
    return A, B, np.eye(12), np.zeros((12, 6))


def lqr_feedback(model: LoadedBundle, p: np.ndarray, setpoint: np.ndarray, Q: np.ndarray,
                 R: np.ndarray) -> np.ndarray:
    """K_lin with v = K_lin [e; e_dot] the LQR law of the gravity-compensated model at ``setpoint``.

    The LQR gain K minimises the integral of x~^T Q x~ + v^T R v for x~ = [eta -
    eta_sp; nu] (continuous algebraic Riccati equation, scipy). On the laws'
    signals, with a constant set-point (e = -(eta - eta_sp), e_dot = -J nu):
    v = -K x~ = K_1 e + K_2 J^-1 e_dot, so K_lin = [K_1, K_2 J(eta_sp)^-1].

    Parameters
    ----------
    model, p : see :func:`linearize`
    setpoint : ndarray (6,)
        m and rad.
    Q : ndarray (12,) or (12, 12)
        State weights on [eta - eta_sp; nu] (SI units squared, inverse).
    R : ndarray (6,) or (6, 6)
        Weights on v (1/N^2, 1/(N m)^2).

    Returns
    -------
    ndarray (6, 12)
    """
    from scipy.linalg import solve_continuous_are

    Q = np.diag(Q) if np.ndim(Q) == 1 else np.asarray(Q, float)
    R = np.diag(R) if np.ndim(R) == 1 else np.asarray(R, float)
    A, B, _, _ = linearize(model, p, setpoint, gravity_compensated=True)
    try:
        P = solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise BadInputError(f"the LQR Riccati equation has no stabilising solution ({exc})",
                            "give positive weights lqr_Q (12) and lqr_R (6)") from exc
    K = np.linalg.solve(R, B.T @ P)
    closed = np.linalg.eigvals(A - B @ K)
    if closed.real.max() >= 0:      # CARE's solution stabilises; rounding on a badly scaled problem may not
        raise BadInputError(f"the LQR gain does not stabilise the linearised vehicle (closed-loop eigenvalues "
                            f"with real parts up to {closed.real.max():.3g} 1/s)",
                            "scale lqr_Q and lqr_R to the vehicle (e.g. Q = K_ii^2 on positions and velocities, "
                            "R = 1)")
    J_inv = np.linalg.inv(np.array(model.function("J")(setpoint)))
    return np.hstack([K[:, :6], K[:, 6:] @ J_inv])


def frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                       omega: np.ndarray) -> np.ndarray:
    """H(j omega) = C (j omega I - A)^-1 B + D.

    Parameters
    ----------
    A, B, C, D : ndarray
        A state-space model (:func:`linearize`).
    omega : ndarray (k,)
        Frequencies, rad/s.

    Returns
    -------
    ndarray (k, ny, nu), complex
        Output per input (for :func:`linearize`: m or rad per N or N m).
    """
    A, B, C, D = (np.asarray(m, float) for m in (A, B, C, D))
    eye = np.eye(A.shape[0])
    return np.stack([C @ np.linalg.solve(1j * w * eye - A, B) + D for w in np.asarray(omega, float)])


def as_statespace(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> object:
    """``control.StateSpace(A, B, C, D)`` (python-control, optional).

    Parameters
    ----------
    A : np.ndarray
    B : np.ndarray
    C : np.ndarray
    D : np.ndarray
    """
    try:
        import control
    except ImportError as exc:
        raise ImportError("python-control is not installed: `pip install control`, or use the "
                          "(A, B, C, D) arrays directly") from exc
    return control.StateSpace(A, B, C, D)
