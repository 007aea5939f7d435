"""Actuators in the closed loop: the allocation matrix and the actuator dynamics, symbolically.

The generalized force the actuators produce is tau = B f (Fossen 2021 eq. 11.4,
the thrust configuration matrix), f the m actuator forces:

- thrusters at r_i with unit directions e_i: column i of B is [e_i; r_i x e_i];
- per-axis actuators (a vehicle without a thruster layout): B = I, f = tau.

Each actuator follows its command with a first-order lag, T f_dot = f_cmd - f,
or at once (f = f_cmd). The command comes from the allocation
(:mod:`auvrac.runtime.allocation`), which runs at the output rate and holds
its commands over each output interval, as a digital allocator does.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["allocation_matrix", "ActuatorModel", "actuator_model"]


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
