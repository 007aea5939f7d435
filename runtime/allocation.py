"""Allocation with limits: the closest reachable force, produced with the least effort.

Given the allocation matrix B (6 x m), the actuator limits -reverse <= f <= forward
and a commanded generalized force tau, the allocation returns actuator forces f
with, in scaled units (each force by its largest limit, each axis of tau by the
actuators' capacity along it, c_j = sum_i |B_ji| fmax_i):

1. closest: B f is the point of the attainable set {B f : f within its limits}
   nearest to tau in the scaled Euclidean norm ||diag(1/c) (B f - tau)||; when
   tau is attainable, B f = tau exactly;
2. least effort: among those f, the one of least ||diag(1/fmax) f||.

Both are the same problem's dual (a concave, piecewise-quadratic function of a
multiplier lambda in R^6; f(lambda) = clip(B^T lambda) per actuator), solved by
a semismooth Newton method with a backtracking line search, which terminates
at the exact solution of a piecewise-linear equation. An unattainable command
is detected by the dual's growth; the closest attainable force is then found
with a tiny regularisation (relative 1e-9) and allocated exactly. The
allocation runs at the output rate of a run and is held over each interval,
as a digital allocator does (derive/actuators.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Allocation", "Allocator"]

#: Regularisation of the closest-point problem for unattainable commands (scaled units).
REGULARISATION = 1e-9
#: Newton iterations before giving up (each is a 6 x 6 solve; a few suffice in practice).
MAX_ITERATIONS = 200


@dataclass(frozen=True)
class Allocation:
    """One allocation.

    Attributes
    ----------
    force : ndarray (m,)
        Actuator commands, within their limits, N (N m for moment axes).
    achieved : ndarray (6,)
        B force, the generalized force they produce.
    saturated : ndarray of bool (m,)
        Actuators at a limit.
    attainable : bool
        Whether the command itself could be produced (then achieved equals it).
    """

    force: np.ndarray
    achieved: np.ndarray
    saturated: np.ndarray
    attainable: bool


class Allocator:
    """Allocation for one actuator set.

    Parameters
    ----------
    B : ndarray (6, m)
        Allocation matrix (rank 6).
    forward, reverse : ndarray (m,)
        Limits: each force in [-reverse, forward], N.
    deadband : ndarray (m,), optional
        Commands of magnitude below it are zeroed after the allocation (the
        actuator does not respond to them), N.
    """

    def __init__(self, B: np.ndarray, forward: np.ndarray, reverse: np.ndarray,
                 deadband: np.ndarray | None = None) -> None:
        self.B = np.asarray(B, float)
        self.lo, self.hi = -np.asarray(reverse, float), np.asarray(forward, float)
        self.scale = np.maximum(self.hi, -self.lo)                       # fmax_i
        self.capacity = np.abs(self.B) @ self.scale                      # c_j
        if np.any(self.capacity <= 0):
            raise ValueError("an axis has no actuator: the allocation matrix has a zero row")
        self.Bs = self.B * self.scale[None, :] / self.capacity[:, None]  # scaled B
        self.lo_s, self.hi_s = self.lo / self.scale, self.hi / self.scale
        self.deadband = np.zeros(self.B.shape[1]) if deadband is None else np.asarray(deadband, float)

    # --------------------------------------------------------------------- dual
    def _f(self, lam: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
        raw = self.Bs.T @ lam / (1.0 if mu == 0 else mu)
        return np.clip(raw, self.lo_s, self.hi_s), (raw > self.lo_s) & (raw < self.hi_s)

    def _dual(self, lam: np.ndarray, tau: np.ndarray, mu: float) -> float:
        """g(lambda) = lambda^T tau - sum phi_i((B^T lambda)_i) [- mu-term]: concave."""
        f, _ = self._f(lam, mu)
        w = 1.0 if mu == 0 else mu
        s = self.Bs.T @ lam
        value = lam @ tau - np.sum(s * f - 0.5 * w * f**2)
        return value - (0.5 * lam @ lam if mu > 0 else 0.0)

    def _solve(self, tau: np.ndarray, mu: float, lam0: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """Maximise the dual; (f, converged). mu = 0: exact allocation of tau (if attainable)."""
        lam = np.zeros(6) if lam0 is None else lam0.copy()
        w = 1.0 if mu == 0 else mu
        for _ in range(MAX_ITERATIONS):
            f, free = self._f(lam, mu)
            grad = tau - self.Bs @ f - (lam if mu > 0 else 0.0)
            if np.max(np.abs(grad)) <= 1e-13 * max(1.0, np.max(np.abs(tau))):
                return f, True
            H = (self.Bs[:, free] @ self.Bs[:, free].T) / w + (np.eye(6) if mu > 0 else 1e-14 * np.eye(6))
            try:
                step = np.linalg.solve(H, grad)
            except np.linalg.LinAlgError:
                step = grad
            g0, alpha = self._dual(lam, tau, mu), 1.0
            while alpha > 1e-12:
                trial = lam + alpha * step
                if self._dual(trial, tau, mu) >= g0 + 1e-4 * alpha * (grad @ step):
                    break
                alpha *= 0.5
            lam = lam + alpha * step
            if np.max(np.abs(lam)) > 1e12:          # the dual grows without bound: unattainable
                return f, False
        f, _ = self._f(lam, mu)
        return f, False

    def __call__(self, tau: np.ndarray) -> Allocation:
        """Allocate ``tau`` (6,), N and N m, body frame.

        Returns
        -------
        Allocation
        """
        tau = np.asarray(tau, float)
        t_s = tau / self.capacity
        f_s, exact = self._solve(t_s, 0.0)
        attainable = exact and np.allclose(self.Bs @ f_s, t_s, rtol=0, atol=1e-11)
        if not attainable:
            g_s, _ = self._solve(t_s, REGULARISATION)            # nearly the closest attainable force
            target = self.Bs @ g_s
            f_s, exact = self._solve(target, 0.0)                 # least effort for it, exactly
            if not exact:
                f_s = g_s
        f = np.clip(f_s * self.scale, self.lo, self.hi)
        f = np.where(np.abs(f) < self.deadband, 0.0, f)
        tol = 1e-9 * self.scale
        saturated = (f >= self.hi - tol) | (f <= self.lo + tol)
        return Allocation(f, self.B @ f, saturated, bool(attainable))
