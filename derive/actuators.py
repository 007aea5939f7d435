"""Actuators in the closed loop: the allocation matrix and the actuator dynamics, symbolically.

The generalized force the actuators produce is tau = B f (Fossen 2021 eq. 11.4,
the thrust configuration matrix), f the m actuator forces:

- thrusters at r_i with unit directions e_i: column i of B is [e_i; r_i x e_i];
- per-axis actuators (a vehicle without a thruster layout): B = I, f = tau.

Each actuator follows its command with a first-order lag, T f_dot = f_cmd - f,
or at once (f = f_cmd). The command comes from the allocation inside the
right-hand side (:func:`in_loop_allocation`): per axis a clip to the limits,
for thrusters the box-constrained least-squares problem of
:mod:`~auvrac.derive.active_set`, so the solver sees the actuators'
limits continuously and is not restarted. With ``act.held = 1`` the commands
come instead from the input u, held over each output interval (a digital
allocator at the output rate, or an exported controller in the loop).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .active_set import EPS
from .functions import Let

#: The command counts as not attainable (the saturation indicator is 1) when the allocation misses
#: it by more than this on some axis, in units of the actuators' capacity on that axis. Above the
#: miss of the least-effort term of active_set (~1e-6), below what a vehicle notices.
SATURATION_MISS = 1e-4

__all__ = ["allocation_matrix", "ActuatorModel", "actuator_model", "InLoopAllocation", "in_loop_allocation",
           "SATURATION_MISS"]


def allocation_matrix(positions: sp.Matrix, directions: sp.Matrix) -> sp.Matrix:
    """B = [e_1 ... e_m; r_1 x e_1 ... r_m x e_m] (Fossen 2021 eq. 11.4), 6 x m.

    Parameters
    ----------
    positions : Matrix (m, 3)
        Thruster positions r_i in body axes, m.
    directions : Matrix (m, 3)
        Unit thrust directions e_i in body axes.
    """
    columns = []
    for i in range(positions.rows):
        r, e = positions[i, :].T, directions[i, :].T
        columns.append(sp.Matrix.vstack(e, r.cross(e)))
    return sp.Matrix.hstack(*columns)


@dataclass(frozen=True)
class ActuatorModel:
    """The actuators' part of the closed loop.

    Attributes
    ----------
    B : Matrix (6, m)
        Allocation matrix.
    force : Matrix (m, 1)
        Actuator forces acting on the vehicle.
    force_dot : Matrix (m, 1)
        Rate of the lag states.
    tau : Matrix (6, 1)
        The generalized force they produce, body frame.
    """

    B: sp.Matrix
    force: sp.Matrix
    force_dot: sp.Matrix
    tau: sp.Matrix


def actuator_model(B: sp.Matrix, command: sp.Matrix, state: sp.Matrix, lag: sp.Symbol,
                   rate: sp.Symbol) -> ActuatorModel:
    """Forces and lag dynamics: f = lag x + (1 - lag) f_cmd, x_dot = lag (f_cmd - x) / T.

    Parameters
    ----------
    B : Matrix (6, m)
    command : Matrix (m, 1)
        Allocated commands f_cmd, held over an output interval, N.
    state : Matrix (m, 1)
        Lag states x (the forces when lag = 1), N.
    lag : Symbol
        1: first-order lag; 0: the force follows the command at once.
    rate : Symbol
        1/T, 1/s.
    """
    force = lag * state + (1 - lag) * command
    force_dot = lag * rate * (command - state)
    return ActuatorModel(B, force, force_dot, B * force)


@dataclass(frozen=True)
class InLoopAllocation:
    """The in-loop allocation's symbols.

    Attributes
    ----------
    lets : tuple of Let
        To evaluate after the commanded force, in order.
    command : Matrix (m, 1)
        Actuator commands within their limits (after the deadband), N.
    saturation : Expr
        1 while the command is not attainable (missed by more than
        :data:`SATURATION_MISS` on some axis), else 0.
    saturated : Matrix (m, 1)
        1 for an actuator at a limit, else 0.
    residual : Expr
        Optimality residual of the solution (scaled units; 0 for per-axis actuators).
    """

    lets: tuple
    command: sp.Matrix
    saturation: sp.Expr
    saturated: sp.Matrix
    residual: sp.Expr


# Unevaluated: SymPy's own Abs, Min and Max try to simplify their arguments (signsimp, pairwise
# comparisons), which takes minutes on the allocation's expressions and gains nothing in C.
def _abs(e) -> sp.Expr:
    return sp.Abs(e, evaluate=False)


def _max(*args) -> sp.Expr:
    return sp.Max(*args, evaluate=False)


def _min(*args) -> sp.Expr:
    return sp.Min(*args, evaluate=False)


def _indicator(condition) -> sp.Expr:
    return sp.Piecewise((1, condition), (0, True))


def in_loop_allocation(B: sp.Matrix, tau: sp.Matrix, forward: sp.Matrix, reverse: sp.Matrix,
                       deadband: sp.Matrix, per_axis: bool) -> InLoopAllocation:
    """The allocation of a commanded body force ``tau`` inside the right-hand side.

    Per axis (B = I): f_j = clip(tau_j, -reverse_j, forward_j), the closest
    attainable force in any norm. Thrusters: in the units of
    :mod:`auvrac.runtime.allocation` (each force by its largest limit fmax_i,
    each axis by the capacity c_j = sum_i |B_ji| fmax_i), the solution of
    :mod:`~auvrac.derive.active_set`'s problem (1): the attainable force
    closest to tau in ||diag(1/c)(B f - tau)||, then the least
    ||diag(1/fmax) f|| (both up to O(EPS)). A command below an actuator's
    deadband is zeroed.

    Parameters
    ----------
    B : Matrix (6, m)
    tau : Matrix (6, 1)
        Commanded body force, N and N m.
    forward, reverse : Matrix (m, 1)
        Limits (magnitudes), N (N m for moment axes).
    deadband : Matrix (m, 1)
        N (N m).
    per_axis : bool
        B is the identity (one actuator per axis).
    """
    m = B.shape[1]
    if per_axis:
        raw = sp.Matrix([_min(_max(tau[j], -reverse[j]), forward[j]) for j in range(m)])
        lets = ()
        saturation = _indicator(sp.Or(*(sp.Or(tau[j] > forward[j], tau[j] < -reverse[j]) for j in range(m))))
        residual = sp.S.Zero
    else:
        scale = [_max(forward[i], reverse[i]) for i in range(m)]                          # fmax_i
        capacity = [sum(_abs(B[j, i]) * scale[i] for i in range(m)) for j in range(6)]   # c_j
        Bs = sp.Matrix(6, m, lambda j, i: B[j, i] * scale[i] / capacity[j])
        t_s = sp.Matrix([tau[j] / capacity[j] for j in range(6)])
        lo = sp.Matrix([-reverse[i] / scale[i] for i in range(m)])
        hi = sp.Matrix([forward[i] / scale[i] for i in range(m)])
        f_s = sp.Matrix([sp.Symbol(f"act.f_s[{i}]", real=True) for i in range(m)])
        miss = sp.Matrix([sp.Symbol(f"act.miss[{j}]", real=True) for j in range(6)])
        g = sp.Matrix([sp.Symbol(f"act.gradient[{i}]", real=True) for i in range(m)])
        lets = (Let(f_s, allocate=(Bs, t_s, lo, hi)),
                Let(miss, value=Bs * f_s - t_s),
                Let(g, value=Bs.T * miss + EPS * f_s))          # gradient of problem (1), halved
        raw = sp.Matrix([f_s[i] * scale[i] for i in range(m)])
        saturation = _indicator(_max(*(_abs(e) for e in miss)) > SATURATION_MISS)
        residual = _max(*(_abs(f_s[i] - _min(_max(f_s[i] - g[i], lo[i]), hi[i])) for i in range(m)))
    command = sp.Matrix([sp.Piecewise((0, _abs(raw[i]) < deadband[i]), (raw[i], True)) for i in range(m)])
    tol = 1e-9
    saturated = sp.Matrix([_indicator(sp.Or(raw[i] >= forward[i] * (1 - tol), raw[i] <= -reverse[i] * (1 - tol)))
                           for i in range(m)])
    return InLoopAllocation(lets, command, saturation, saturated, residual)
