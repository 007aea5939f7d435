"""Allocation with limits: the closest reachable force, produced with the least effort.

Given the allocation matrix B (6 x m), the actuator limits -reverse <= f <= forward
and a commanded generalized force tau, the allocation returns actuator forces f
with, in scaled units (each force by its largest limit, each axis of tau by the
actuators' capacity along it, c_j = sum_i |B_ji| fmax_i):

1. closest: B f is the point of the attainable set {B f : f within its limits}
   nearest to tau in the scaled Euclidean norm ||diag(1/c) (B f - tau)||; when
   tau is attainable, B f = tau exactly;
2. least effort: among those f, the one of least ||diag(1/fmax) f||.

Stage 1 is a bounded-variable least-squares problem, solved by scipy's
active-set BVLS (exact in finitely many steps): it decides whether the command
is attainable and, if not, gives the closest attainable point. Stage 2 for an
attainable command is the dual of a strictly convex problem (a concave,
piecewise-quadratic function of a multiplier lambda in R^6; f(lambda) =
clip(B^T lambda) per actuator), maximised by a semismooth Newton method with a
backtracking line search, which terminates at the exact solution of a
piecewise-linear equation. For an unattainable command the target lies on the
attainable set's boundary, where that dual has no maximiser; stage 2 is then a
second BVLS with the constraint as a penalty (weight PENALTY, so B f misses
the target by a relative 1e-10 or less).

Runs allocate inside the generated right-hand side (derive/actuators.py,
derive/active_set.py), which solves a single-stage version of the same
problem; this exact allocation is the reference it is tested against, and the
allocator of runs with held commands (``[plant] allocation = "held"``: at
every output time, held over the interval, as a digital allocator does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Allocation", "Allocator"]

#: A command is attainable when stage 1 meets it to this, in scaled units (|tau_j| / c_j).
ATTAINABLE = 1e-11
#: Weight of B f = target in stage 2 for unattainable commands (scaled units): the miss is ~ 1 / PENALTY^2.
PENALTY = 1e5
#: Newton iterations before giving up (each is a 6 x 6 solve; a few suffice in practice).
MAX_ITERATIONS = 200


def _bvls(A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """argmin ||A x - b|| over lo <= x <= hi, by scipy's bounded-variable least squares.

    scipy.optimize is imported here, on the first held allocation: importing it costs 0.37 s,
    which every run without one (and every ``auvrac simulate``) would otherwise pay.
    """
    from scipy.optimize import lsq_linear

    return lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-14).x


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
        # One actuator per axis and one axis per actuator (per-axis limits on tau, B diagonal up to a
        # permutation): both stages decouple, and the allocation is a clip per axis, exactly.
        nonzero = self.B != 0
        self.axis_of = (np.argmax(nonzero, axis=0) if self.B.shape[0] == self.B.shape[1]
                        and np.all(nonzero.sum(axis=0) == 1) and np.all(nonzero.sum(axis=1) == 1) else None)

    # --------------------------------------------------------------------- dual
    def _f(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raw = self.Bs.T @ lam
        return np.clip(raw, self.lo_s, self.hi_s), (raw > self.lo_s) & (raw < self.hi_s)

    def _dual(self, lam: np.ndarray, tau: np.ndarray) -> float:
        """g(lambda) = lambda^T tau - sum_i phi_i((B_s^T lambda)_i): concave."""
        f, _ = self._f(lam)
        s = self.Bs.T @ lam
        return lam @ tau - np.sum(s * f - 0.5 * f**2)

    def _solve(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """Maximise the dual for an attainable ``tau`` (scaled): (least-effort f_s, converged)."""
        lam = np.zeros(6)
        for _ in range(MAX_ITERATIONS):
            f, free = self._f(lam)
            grad = tau - self.Bs @ f
            if np.max(np.abs(grad)) <= 1e-13 * max(1.0, np.max(np.abs(tau))):
                return f, True
            H = self.Bs[:, free] @ self.Bs[:, free].T + 1e-14 * np.eye(6)
            try:
                step = np.linalg.solve(H, grad)
            except np.linalg.LinAlgError:
                step = grad
            g0, alpha = self._dual(lam, tau), 1.0
            while alpha > 1e-12:
                if self._dual(lam + alpha * step, tau) >= g0 + 1e-4 * alpha * (grad @ step):
                    break
                alpha *= 0.5
            lam = lam + alpha * step
            if np.max(np.abs(lam)) > 1e12:          # on the attainable set's boundary: no maximiser
                break
        return self._f(lam)[0], False

    def _least_effort(self, target: np.ndarray) -> np.ndarray:
        """min ||f_s||^2 + PENALTY^2 ||B_s f_s - target||^2 on the box (scaled units), by BVLS."""
        m = self.Bs.shape[1]
        A = np.vstack([PENALTY * self.Bs, np.eye(m)])
        b = np.concatenate([PENALTY * target, np.zeros(m)])
        return _bvls(A, b, self.lo_s, self.hi_s)

    def __call__(self, tau: np.ndarray) -> Allocation:
        """Allocate ``tau`` (6,), N and N m, body frame.

        Returns
        -------
        Allocation
        """
        tau = np.asarray(tau, float)
        if self.axis_of is not None:
            return self._per_axis(tau)
        t_s = tau / self.capacity
        closest = _bvls(self.Bs, t_s, self.lo_s, self.hi_s)
        attainable = bool(np.max(np.abs(self.Bs @ closest - t_s)) <= ATTAINABLE * max(1.0, np.max(np.abs(t_s))))
        exact = False
        if attainable:
            f_s, exact = self._solve(t_s)                         # least effort, exactly
        if not exact:
            f_s = self._least_effort(self.Bs @ closest)
        return self._allocation(np.clip(f_s * self.scale, self.lo, self.hi), attainable)

    def _allocation(self, f: np.ndarray, attainable: bool) -> Allocation:
        """The Allocation of forces ``f`` within their limits: the deadband applied, the limits flagged."""
        f = np.where(np.abs(f) < self.deadband, 0.0, f)
        tol = 1e-9 * self.scale
        saturated = (f >= self.hi - tol) | (f <= self.lo + tol)
        return Allocation(f, self.B @ f, saturated, bool(attainable))

    def _per_axis(self, tau: np.ndarray) -> Allocation:
        """The decoupled case: f_i = clip(tau_j / B_ji) for the axis j of actuator i.

        Stage 1's scaled norm is a sum over the axes, each reached by one actuator, so its
        minimiser on the box is the clip per axis; stage 2 has a single feasible f.
        """
        b = self.B[self.axis_of, np.arange(self.B.shape[1])]
        wanted = tau[self.axis_of] / b
        f = np.clip(wanted, self.lo, self.hi)
        attainable = np.all(np.abs(f - wanted) * np.abs(b) / self.capacity[self.axis_of]
                            <= ATTAINABLE * max(1.0, float(np.max(np.abs(tau / self.capacity)))))
        return self._allocation(f, attainable)

