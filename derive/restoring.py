"""Gravity and buoyancy: the restoring-force vector g(eta)."""

from __future__ import annotations

import sympy as sp

__all__ = ["g_restoring"]


def g_restoring(eta: sp.Matrix, W: sp.Expr, B: sp.Expr, r_g: sp.Matrix, r_b: sp.Matrix) -> sp.Matrix:
    """g(eta) for a submerged vehicle (Fossen 2021 eq. 4.6).

    Parameters
    ----------
    eta : Matrix, shape (6, 1)
        Only phi = eta[3] and theta = eta[4] enter, rad.
    W, B : Expr
        Weight and buoyancy, N.
    r_g, r_b : Matrix, shape (3, 1)
        Centres of gravity and buoyancy, m.

    Returns
    -------
    Matrix, shape (6, 1)
        Enters the body-frame equation as M nu_dot + C nu + D nu + g = tau.
    """
    phi, theta = eta[3], eta[4]
    cf, sf, ct, st = sp.cos(phi), sp.sin(phi), sp.cos(theta), sp.sin(theta)
    xg, yg, zg = r_g
    xb, yb, zb = r_b
    return sp.Matrix([
        (W - B) * st,
        -(W - B) * ct * sf,
        -(W - B) * ct * cf,
        -(yg * W - yb * B) * ct * cf + (zg * W - zb * B) * ct * sf,
        (zg * W - zb * B) * st + (xg * W - xb * B) * ct * cf,
        -(xg * W - xb * B) * ct * sf - (yg * W - yb * B) * st,
    ])
