"""The desired trajectory: filtered set-points plus a multi-sine, as smooth functions of time.

eta_des = x_f + m(t), with

- x_f the state of a third-order reference filter per axis (Fossen 2021
  eq. 12.12): x_f''' = W^3 (r - x_f) - (2 Z + I) W x_f'' - (2 Z + I) W^2 x_f',
  driven by the set-point r (constant on each segment of the run), with r - x_f
  the short way round in yaw (derive/angles.py);
- m(t) = sum_k A_k sin(w_k t + phi_k) per axis (:data:`MULTISINE_COMPONENTS`
  components), zero by default, a persistently exciting reference when set.

Its derivatives are exact: eta_des_dot = x_f' + m'(t), eta_des_ddot = x_f'' + m''(t).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .angles import angle_error

__all__ = ["MULTISINE_COMPONENTS", "Reference", "reference"]

#: Sine components per axis of the multi-sine reference.
MULTISINE_COMPONENTS = 4


@dataclass(frozen=True)
class Reference:
    """Symbols and expressions of the desired trajectory.

    Attributes
    ----------
    x_f, x_f_dot, x_f_ddot : Matrix (6, 1)
        Filter states.
    setpoint, omega, zeta : Matrix (6, 1)
        Set-point (m, rad), bandwidth (rad/s) and damping ratio per axis.
    amplitude, frequency, phase : Matrix (6, K)
        Multi-sine amplitudes (m, rad), frequencies (rad/s), phases (rad).
    eta_des, eta_des_dot, eta_des_ddot : Matrix (6, 1)
        The trajectory and its derivatives.
    x_f_dddot : Matrix (6, 1)
        The filter's right-hand side.
    """

    x_f: sp.Matrix
    x_f_dot: sp.Matrix
    x_f_ddot: sp.Matrix
    setpoint: sp.Matrix
    omega: sp.Matrix
    zeta: sp.Matrix
    amplitude: sp.Matrix
    frequency: sp.Matrix
    phase: sp.Matrix
    eta_des: sp.Matrix
    eta_des_dot: sp.Matrix
    eta_des_ddot: sp.Matrix
    x_f_dddot: sp.Matrix


def reference(t: sp.Symbol, x_f: sp.Matrix, x_f_dot: sp.Matrix, x_f_ddot: sp.Matrix, setpoint: sp.Matrix,
              omega: sp.Matrix, zeta: sp.Matrix, amplitude: sp.Matrix, frequency: sp.Matrix,
              phase: sp.Matrix) -> Reference:
    """The desired trajectory over the given symbols (see the module docstring).

    Parameters
    ----------
    t : Symbol
        time of the run, s
    x_f, x_f_dot, x_f_ddot : Matrix (6, 1)
        filter states
    setpoint, omega, zeta : Matrix (6, 1)
        set-point, bandwidth, damping ratio
    amplitude, frequency, phase : Matrix (6, K)
        multi-sine
    """
    W, Z, I6 = sp.diag(*omega), sp.diag(*zeta), sp.eye(6)
    # The distance to the set-point, the heading the short way round (derive/angles.py).
    to_go = angle_error(setpoint, x_f)
    x_f_dddot = W**3 * to_go - (2 * Z + I6) * W * x_f_ddot - (2 * Z + I6) * W**2 * x_f_dot
    m = sp.zeros(6, 1)
    m_dot = sp.zeros(6, 1)
    m_ddot = sp.zeros(6, 1)
    for i in range(6):
        for k in range(amplitude.shape[1]):
            A, w, phi = amplitude[i, k], frequency[i, k], phase[i, k]
            arg = w * t + phi
            m[i] += A * sp.sin(arg)
            m_dot[i] += A * w * sp.cos(arg)
            m_ddot[i] += -A * w**2 * sp.sin(arg)
    return Reference(x_f, x_f_dot, x_f_ddot, setpoint, omega, zeta, amplitude, frequency, phase,
                     x_f + m, x_f_dot + m_dot, x_f_ddot + m_ddot, x_f_dddot)
