"""Euler-angle kinematics: J(eta) = blockdiag(R_zyx, T_zyx) and its inverse.

Fossen (2021) Handbook of Marine Craft Hydrodynamics and Motion Control,
2nd ed., sec. 2.2. The zyx convention is singular at pitch theta = +-pi/2,
where T_zyx has 1/cos(theta) entries: the model's domain is
|theta| < pi/2 (:data:`PITCH_SINGULARITY`).
"""

from __future__ import annotations

import sympy as sp

__all__ = ["PITCH_SINGULARITY", "Smtrx", "R_zyx", "T_zyx", "T_zyx_inv", "J_matrix", "J_inverse"]

#: Pitch angle (rad, absolute value) at which T_zyx and J are singular.
PITCH_SINGULARITY = sp.pi / 2


def Smtrx(a: sp.Matrix) -> sp.Matrix:
    """Skew-symmetric cross-product matrix, S(a) b = a x b (Fossen eq. 2.10).

    Parameters
    ----------
    a : Matrix, shape (3, 1)

    Returns
    -------
    Matrix, shape (3, 3)
        S(a) = -S(a)^T.
    """
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def R_zyx(phi: sp.Expr, theta: sp.Expr, psi: sp.Expr) -> sp.Matrix:
    """Rotation body -> NED, R = Rz(psi) Ry(theta) Rx(phi) (Fossen eq. 2.18).

    Parameters
    ----------
    phi, theta, psi : Expr
        Roll, pitch, yaw, rad.

    Returns
    -------
    Matrix, shape (3, 3)
        Orthogonal: R^-1 = R^T.
    """
    cf, sf = sp.cos(phi), sp.sin(phi)
    ct, st = sp.cos(theta), sp.sin(theta)
    cp, spsi = sp.cos(psi), sp.sin(psi)
    return sp.Matrix([
        [cp * ct, -spsi * cf + cp * st * sf, spsi * sf + cp * cf * st],
        [spsi * ct, cp * cf + sf * st * spsi, -cp * sf + st * spsi * cf],
        [-st, ct * sf, ct * cf],
    ])


def T_zyx(phi: sp.Expr, theta: sp.Expr) -> sp.Matrix:
    """Euler-angle rate transformation, Theta_dot = T omega (Fossen eq. 2.29).

    Parameters
    ----------
    phi, theta : Expr
        Roll and pitch, rad; singular at theta = +-pi/2.

    Returns
    -------
    Matrix, shape (3, 3)
    """
    cf, sf = sp.cos(phi), sp.sin(phi)
    ct, tt = sp.cos(theta), sp.tan(theta)
    return sp.Matrix([[1, sf * tt, cf * tt], [0, cf, -sf], [0, sf / ct, cf / ct]])


def T_zyx_inv(phi: sp.Expr, theta: sp.Expr) -> sp.Matrix:
    """Closed-form inverse of :func:`T_zyx` (Fossen eq. 2.30), regular everywhere.

    Parameters
    ----------
    phi, theta : Expr
        Roll and pitch, rad.

    Returns
    -------
    Matrix, shape (3, 3)
        T_zyx^-1 = [[1, 0, -s(theta)], [0, c(phi), c(theta) s(phi)],
        [0, -s(phi), c(theta) c(phi)]].
    """
    cf, sf = sp.cos(phi), sp.sin(phi)
    ct, st = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[1, 0, -st], [0, cf, ct * sf], [0, -sf, ct * cf]])


def J_matrix(eta: sp.Matrix) -> sp.Matrix:
    """J(eta) = blockdiag(R_zyx, T_zyx), eta_dot = J nu (paper eq. 1, Fossen eq. 2.40).

    Parameters
    ----------
    eta : Matrix, shape (6, 1)
        [x, y, z, phi, theta, psi] (m, rad).

    Returns
    -------
    Matrix, shape (6, 6)
    """
    return sp.diag(R_zyx(eta[3], eta[4], eta[5]), T_zyx(eta[3], eta[4]))


def J_inverse(eta: sp.Matrix) -> sp.Matrix:
    """J^-1 = blockdiag(R_zyx^T, T_zyx^-1) in closed form (no symbolic inversion).

    Parameters
    ----------
    eta : Matrix, shape (6, 1)

    Returns
    -------
    Matrix, shape (6, 6)
    """
    return sp.diag(R_zyx(eta[3], eta[4], eta[5]).T, T_zyx_inv(eta[3], eta[4]))
