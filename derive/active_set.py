"""The in-loop thrust allocation: a box-constrained least-squares problem solved inside the right-hand side.

With the allocation matrix B (6 x m), actuator limits lo <= f <= hi and a
commanded generalized force tau, all in the scaled units of
:mod:`auvrac.runtime.allocation` (each force by its largest limit, each axis
of tau by the actuators' capacity along it: B_s, t_s), the allocation is

    f* = argmin_{lo <= f <= hi}  ||B_s f - t_s||^2 + eps ||f||^2        (1)

a strictly convex quadratic program (Fossen 2021 sec. 11.2.3, constrained
control allocation; eps = :data:`EPS`). Its achieved force B f* is the point
of the attainable set nearest to tau in the scaled Euclidean norm
||diag(1/c)(B f - tau)|| up to O(eps), and among the forces that achieve it,
the one of least ||diag(1/fmax) f||: the weighted pseudo-inverse
(eps -> 0 of (B_s^T B_s + eps I)^-1 B_s^T t_s) when no limit is active, with
the saturated actuators clipped and the rest redistributed when some are.

It is solved by a fixed number of passes of a primal active-set method
(Nocedal & Wright 2006, "Numerical Optimization", alg. 16.3), from the
clipped pseudo-inverse with the actuators at a limit held there. Each pass
either steps towards the minimiser over the free actuators until one meets a
limit (the ratio test; that one is then held), or, once at that minimiser,
releases the held actuator whose multiplier has the wrong sign (the objective
decreases inward). Passes after convergence change nothing. Every branch is
an ``if_else`` over comparisons, so the expression is straight-line code for
the generated C.

Derivatives: the passes only decide which actuators are at which limit
(comparisons, whose derivatives are 0). The returned forces are one more
solve of (1) with that active set held, so the Jacobian CVODES uses is the
exact derivative of the solution, D B_s^T-type, and costs one solve.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["EPS", "passes_for", "allocate", "passes_taken", "kkt_residual"]

#: Weight of the least-effort term in (1), scaled units: the achieved force misses the
#: closest attainable one by O(EPS) relative, and (1) is well posed for m > 6 actuators.
EPS = 1e-6
#: A pass is at the free set's minimiser when no force moves by more than this (scaled units); above
#: the solve's rounding (~1e-10 for the conditioning EPS gives), below any physical resolution.
STATIONARY = 1e-9
#: Guards of the ratio test (their branches are evaluated but not taken).
TINY, BIG = 1e-300, 1e300


def passes_for(m: int) -> int:
    """The number of active-set passes for m actuators: m + 4.

    Each pass adds one actuator to the held set or releases one. Measured
    (tests/benchmarks/bench_allocation.py, 20,000 random commands from 1 % to
    30 times the capacity): the shipped eight-thruster layout needs at most
    14 passes, 0.03 % more than 12, 99 % 6 or fewer. Of 20,000 commands with
    entries from {0, +-0.5, +-1, +-2.5, +-5, +-10} times 0.3, 1 or 3 (the
    boundary values a property test draws), 0.1 % need more than 12 and at
    most 17 (t_s = [2.5, 0, 10, 0, -10, 0] needs 16). A command that needs more
    gets a feasible force whose achieved force is still the closest to ~1e-5
    (scaled), the split between redundant thrusters not the least-effort one:
    its optimality residual shows it in the run's ``allocation_residual`` (the
    run warns above 1e-6; 3e-6 for the command above). Each pass costs about
    1,400 instructions in every function that allocates: 16 passes would make
    the thruster loops' right-hand side a third larger for those 0.03 %.

    Parameters
    ----------
    m : int
        Number of actuators.
    """
    return m + 4


def _clip(f: ca.SX, lo: ca.SX, hi: ca.SX) -> ca.SX:
    return ca.fmin(ca.fmax(f, lo), hi)


def _spd_solve(A: list, b: ca.SX) -> ca.SX:
    """x = A^-1 b for a symmetric positive definite A, by LDL^T without pivoting (Golub & Van Loan alg. 4.1.2).

    Backward stable for SPD matrices, and about 40 % of the instructions of ``casadi.solve``'s
    general QR for 6 x 6. ``A[i][j]`` is read for j <= i only.
    """
    n = len(A)
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        D[j] = A[j][j] - sum((L[j][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))
        for i in range(j + 1, n):
            L[i][j] = (A[i][j] - sum((L[i][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))) / D[j]
    y = [None] * n
    for i in range(n):                                    # L y = b
        y[i] = b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x = [None] * n
    for i in reversed(range(n)):                          # D L^T x = y
        x[i] = y[i] / D[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    return ca.vertcat(*x)


class _FreeMinimiser:
    """The minimiser of (1) over the free actuators, the others held at ``bound`` (0 on the free set).

    min ||B_F f_F - r||^2 + eps ||f_F||^2, r = t_s - B_s bound, is f_F = B_F^T (B_F B_F^T + eps I)^-1 r
    (the push-through identity): a 6 x 6 solve whatever m is. Its matrix is singular but for eps when
    fewer than six free columns span, and the solve's error then lies in the null space of B_F^T,
    which the product with B_F^T removes (the m x m normal equations would amplify it by 1/eps).
    The products B_ik B_jk (i >= j) are formed once; each pass sums them over the free set.
    """

    def __init__(self, Bs: ca.SX) -> None:
        self.Bs = Bs
        n = Bs.shape[0]
        self.outer = [[Bs[i, :].T * Bs[j, :].T for j in range(i + 1)] for i in range(n)]

    def __call__(self, t: ca.SX, bound: ca.SX, free: ca.SX) -> ca.SX:
        n = self.Bs.shape[0]
        gram = [[ca.dot(self.outer[i][j], free) + (EPS if i == j else 0.0) for j in range(i + 1)]
                for i in range(n)]
        y = _spd_solve(gram, t - self.Bs @ bound)
        return free * (self.Bs.T @ y)


def allocate(Bs: ca.SX, t: ca.SX, lo: ca.SX, hi: ca.SX, passes: int) -> ca.SX:
    """The solution f* of (1) as an SX expression, scaled units.

    Parameters
    ----------
    Bs : SX (6, m)
        Scaled allocation matrix.
    t : SX (6, 1)
        Scaled commanded force.
    lo, hi : SX (m, 1)
        Scaled limits, lo <= 0 <= hi, hi > lo.
    passes : int
        Active-set passes (:func:`passes_for`).

    Returns
    -------
    SX (m, 1)
        The forces, within [lo, hi].
    """
    return _solve(Bs, t, lo, hi, passes)[0]


def passes_taken(Bs: ca.SX, t: ca.SX, lo: ca.SX, hi: ca.SX, passes: int) -> ca.SX:
    """How many of ``passes`` changed the iterate or the held set (the passes a command needs).

    Parameters
    ----------
    Bs, t, lo, hi : SX
        As for :func:`allocate`.
    passes : int
        Passes to run; a result equal to it means they did not suffice.
    """
    return _solve(Bs, t, lo, hi, passes)[1]


def _solve(Bs: ca.SX, t: ca.SX, lo: ca.SX, hi: ca.SX, passes: int) -> tuple[ca.SX, ca.SX]:
    """The forces after ``passes`` active-set passes, and the number of passes that changed something."""
    m = Bs.shape[1]
    index = ca.SX(ca.DM(range(m)))
    minimiser = _FreeMinimiser(Bs)
    f = _clip(minimiser(t, ca.SX.zeros(m, 1), ca.SX.ones(m, 1)), lo, hi)  # pseudo-inverse, clipped
    held = ca.logic_or(f <= lo, f >= hi)
    changed = ca.SX(0)
    for _ in range(passes):
        free = 1 - held
        d = free * (minimiser(t, held * f, free) - f)
        # (a) not yet at the minimiser on the free set: step towards it until an actuator meets a limit
        ratio = ca.if_else(free * (d < 0), (lo - f) / ca.fmin(d, -TINY),
                           ca.if_else(free * (d > 0), (hi - f) / ca.fmax(d, TINY), BIG))
        alpha = ca.fmin(1.0, ca.mmin(ratio))
        blocking = ratio <= alpha
        f_step = ca.if_else(blocking * (alpha < 1.0), ca.if_else(d < 0, lo, hi), _clip(f + alpha * d, lo, hi))
        held_step = ca.logic_or(held, blocking * (alpha < 1.0))
        # (b) at it: release the held actuator whose gradient points inward most (its multiplier's sign)
        g = Bs.T @ (Bs @ f - t) + EPS * f
        pull = held * ca.if_else(f <= lo, -g, g)         # > 0: the objective decreases inward
        best = ca.mmax(pull)
        first = ca.mmin(ca.if_else(pull >= best, index, m))     # one actuator, the first of the best
        held_release = ca.logic_and(held, ca.logic_or(best <= 0, index != first))
        at_minimiser = ca.mmax(ca.fabs(d)) <= STATIONARY
        # (only the counter reads this; the generated functions do not contain it)
        changed += ca.logic_not(at_minimiser) + at_minimiser * (best > 0)
        f = ca.if_else(at_minimiser, f, f_step)
        held = ca.if_else(at_minimiser, held_release, held_step)
    # The active set of the last pass, held; the free forces from one more solve (its derivative is
    # the solution's: the comparisons above have none).
    bound = held * ca.if_else(f <= lo, lo, hi)
    return _clip(bound + minimiser(t, bound, 1 - held), lo, hi), changed


def kkt_residual(Bs: ca.SX, t: ca.SX, lo: ca.SX, hi: ca.SX, f: ca.SX) -> ca.SX:
    """max_i |f_i - clip(f_i - g_i)|, g the gradient of (1): 0 exactly at its solution, scaled units.

    Parameters
    ----------
    Bs, t, lo, hi : SX
        As for :func:`allocate`.
    f : SX (m, 1)
        Forces within [lo, hi].
    """
    g = Bs.T @ (Bs @ f - t) + EPS * f
    return ca.mmax(ca.fabs(f - _clip(f - g, lo, hi)))
