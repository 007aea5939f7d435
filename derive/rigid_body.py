"""Rigid-body inertia and Fossen's m2c Coriolis-centripetal matrix."""

from __future__ import annotations

import sympy as sp

from .kinematics import Smtrx

__all__ = ["M_rigid_body", "m2c"]


def M_rigid_body(m: sp.Expr, r_g: sp.Matrix, I_b: sp.Matrix) -> sp.Matrix:
    """M_RB = [m I3, -m S(r_g); m S(r_g), I_b] about the body origin (Fossen eq. 3.44).

    Parameters
    ----------
    m : Expr
        Mass, kg.
    r_g : Matrix, shape (3, 1)
        Centre of gravity, m.
    I_b : Matrix, shape (3, 3)
        Inertia tensor about the body origin, kg m^2.

    Returns
    -------
    Matrix, shape (6, 6)
        Symmetric.
    """
    S = Smtrx(r_g)
    return sp.Matrix(sp.BlockMatrix([[m * sp.eye(3), -m * S], [m * S, I_b]]))


def m2c(M: sp.Matrix, nu: sp.Matrix) -> sp.Matrix:
    """Coriolis-centripetal matrix of a symmetric M (Fossen eq. 3.46, MSS m2c).

    C(nu) = [[0, -S(M11 nu1 + M12 nu2)], [-S(M11 nu1 + M12 nu2), -S(M21 nu1 + M22 nu2)]],
    skew-symmetric by construction, so that nu^T C(nu) nu = 0.

    Parameters
    ----------
    M : Matrix, shape (6, 6)
        Symmetric inertia matrix (M_RB or M_A).
    nu : Matrix, shape (6, 1)
        Body velocities [u, v, w, p, q, r].

    Returns
    -------
    Matrix, shape (6, 6)
    """
    nu1, nu2 = nu[:3, :], nu[3:, :]
    a = M[:3, :3] * nu1 + M[:3, 3:] * nu2
    b = M[3:, :3] * nu1 + M[3:, 3:] * nu2
    return sp.Matrix(sp.BlockMatrix([[sp.zeros(3), -Smtrx(a)], [-Smtrx(a), -Smtrx(b)]]))
