"""Added mass M_A and hydrodynamic damping D(nu) from SNAME derivatives."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import sympy as sp

from auvrac.core.sname import parse_added_mass, parse_damping

__all__ = ["M_added", "D_listed", "D_cross_flow"]


def M_added(derivatives: Mapping[str, sp.Expr]) -> sp.Matrix:
    """M_A = -[[X_udot, X_vdot, ...], ..., [N_udot, ..., N_rdot]], symmetric (Fossen eq. 6.x).

    Parameters
    ----------
    derivatives : mapping of str to Expr
        Canonical added-mass names (row <= column, e.g. ``Y_rdot``) to
        symbols or values, kg, kg m or kg m^2.

    Returns
    -------
    Matrix, shape (6, 6)
        Symmetric; absent derivatives are zero.
    """
    M = sp.zeros(6, 6)
    for name, value in derivatives.items():
        d = parse_added_mass(name)
        M[d.row, d.col] = -value
        M[d.col, d.row] = -value
    return M


def D_listed(derivatives: Mapping[str, sp.Expr], nu: sp.Matrix) -> sp.Matrix:
    """D(nu) such that D(nu) nu = -sum of the listed velocity-derivative forces.

    A derivative ``F_abc`` contributes ``F_abc * a * b * c`` to row F of the
    hydrodynamic force; it is carried by the column named by
    :attr:`~auvrac.core.sname.DampingName.column` with the other factors in
    the entry, e.g. ``Y_ur`` gives ``D[1, 5] = -Y_ur * u``.

    Parameters
    ----------
    derivatives : mapping of str to Expr
        Velocity-derivative names (``X_u|u|``, ``N_ur``, ...) to symbols, SI.
    nu : Matrix, shape (6, 1)
        Body velocities [u, v, w, p, q, r].

    Returns
    -------
    Matrix, shape (6, 6)
    """
    D = sp.zeros(6, 6)
    for name, coefficient in derivatives.items():
        d = parse_damping(name)
        col = d.column
        remaining = list(d.factors)
        remaining.remove((col, False))
        entry = -coefficient
        for index, is_abs in remaining:
            entry *= sp.Abs(nu[index]) if is_abs else nu[index]
        D[d.row, col] += entry
    return D


def D_cross_flow(nu: sp.Matrix, rho: sp.Expr, Cd_y: sp.Expr, Cd_z: sp.Expr, x_tail: sp.Expr,
                 x_nose: sp.Expr, height: sp.Expr, width: sp.Expr, points: int) -> sp.Matrix:
    """Strip-theory cross-flow drag as a damping matrix (Fossen 2021 sec. 6.7).

    Sway and heave drag of a hull of constant section, integrated over
    x in [x_tail, x_nose] by Gauss-Legendre quadrature:

        Y = -(rho/2) Cd_y h  int |v + x r| (v + x r) dx,
        N = -(rho/2) Cd_y h  int x |v + x r| (v + x r) dx,
        Z = -(rho/2) Cd_z b  int |w - x q| (w - x q) dx,
        M = +(rho/2) Cd_z b  int x |w - x q| (w - x q) dx,

    written as D(nu) nu = -[0, Y, Z, 0, M, N] with D symmetric positive
    semi-definite.

    Parameters
    ----------
    nu : Matrix, shape (6, 1)
        Body velocities.
    rho : Expr
        Water density, kg/m^3.
    Cd_y, Cd_z : Expr
        Cross-flow drag coefficients (dimensionless).
    x_tail, x_nose : Expr
        Hull extent along body x, m.
    height, width : Expr
        Section height (sway) and width (heave), m.
    points : int
        Number of Gauss-Legendre points (structure, not a parameter).

    Returns
    -------
    Matrix, shape (6, 6)
    """
    xi, wi = np.polynomial.legendre.leggauss(points)
    half, mid = (x_nose - x_tail) / 2, (x_nose + x_tail) / 2
    v, w, q, r = nu[1], nu[2], nu[4], nu[5]
    D = sp.zeros(6, 6)
    ky, kz = rho / 2 * Cd_y * height * half, rho / 2 * Cd_z * width * half
    for node, weight in zip(xi, wi, strict=True):
        x = mid + half * sp.Float(node, 17)
        a_y = sp.Float(weight, 17) * sp.Abs(v + x * r)
        a_z = sp.Float(weight, 17) * sp.Abs(w - x * q)
        D[1, 1] += ky * a_y
        D[1, 5] += ky * a_y * x
        D[5, 1] += ky * a_y * x
        D[5, 5] += ky * a_y * x**2
        D[2, 2] += kz * a_z
        D[2, 4] -= kz * a_z * x
        D[4, 2] -= kz * a_z * x
        D[4, 4] += kz * a_z * x**2
    return D
