"""Angles on the circle: the heading error is the smallest signed angle.

A heading of -179.4 deg and a reference of 179.4 deg are 1.2 deg apart, not
358.8: an error formed by subtraction alone commands a full spin. The laws
read e = eta_des - eta with the yaw component wrapped into (-pi, pi]
(:func:`angle_error`), and the reference filter is driven by the wrapped
distance to its set-point (:func:`wrap_angle` in
:mod:`~auvrac.derive.reference`), so that it takes the short way and its
state, eta_des, stays continuous (it may pass +-180 deg: only differences of
angles are wrapped). Pitch is not wrapped: it lives in (-90, 90) deg, where
T_zyx is regular. Nor is roll: the shipped vehicles are stable in roll (their
centre of gravity below the centre of buoyancy), so a roll error past 180 deg
is a vehicle turned over, which a run reports and stops at, not a set-point
to reach the short way.

wrap(x) = atan2(sin x, cos x) has derivative 1 wherever it is continuous, so
e_dot = eta_des_dot - eta_dot is unchanged and the Jacobians the integrator
uses are those of the unwrapped error. What the certificate covers across the
wrap: the closed loop in the wrapped error is the certified one (a constant
2 pi shift of e_psi changes neither its rate nor the law's equations), so V's
bound holds on every interval between two wraps; at a wrap, e_psi jumps from
pi to -pi (or back) and V with it. A run whose heading error stays below
180 deg, as a tracking run's does, never wraps after its set-points settle.
"""

from __future__ import annotations

import sympy as sp

__all__ = ["WRAPPED_AXES", "wrap_angle", "angle_error"]

#: Components of eta whose differences are wrapped: yaw (see the module docstring for roll and pitch).
WRAPPED_AXES = (5,)


def wrap_angle(x: sp.Expr) -> sp.Expr:
    """x wrapped into (-pi, pi], rad: atan2(sin x, cos x).

    Parameters
    ----------
    x : Expr
        An angle or a difference of angles, rad.
    """
    return sp.atan2(sp.sin(x), sp.cos(x))


def angle_error(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    """a - b for poses (m, rad), the yaw component the smallest signed angle.

    Parameters
    ----------
    a, b : Matrix (6, 1)
        Positions (m) and Euler angles (rad), NED / zyx.
    """
    d = a - b
    return sp.Matrix([wrap_angle(d[i]) if i in WRAPPED_AXES else d[i] for i in range(d.rows)])
