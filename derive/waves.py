"""Linear (Airy) wave kinematics of an irregular sea, derived from the velocity potential.

The sea is a sum of :data:`WAVE_COMPONENTS` long-crested components, each with
amplitude a_i (m), frequency omega_i (rad/s), wave-number vector (kx_i, ky_i)
(rad/m, NED, pointing where the component travels) of magnitude k_i, and phase
eps_i (rad); the water depth is h (m). With NED coordinates (z positive down,
the still surface at z = 0) and theta_i = omega_i t - kx_i x - ky_i y + eps_i::

    zeta   = sum_i a_i cos(theta_i)                                  (surface elevation, up)
    phi    = sum_i -(a_i omega_i / (k_i tanh(k_i h))) F_i(z) sin(theta_i)
    F_i(z) = cosh(k_i (h - z)) / cosh(k_i h)
           = (exp(-k_i z) + exp(-k_i (2 h - z))) / (1 + exp(-2 k_i h))

(Faltinsen 1990, table 2.1, with omega^2 = g k tanh(k h) used to write
g k / omega = omega / tanh(k h); the exponential form of F_i stays finite in
deep water, where h is large and F_i -> exp(-k_i z)). The fluid velocity is the
gradient of phi, taken here symbolically; its time derivative and its gradient
in space follow by differentiation, so the generated right-hand side carries
the exact derivatives of the field it integrates.

Above the still surface (z < 0) the field is held at its z = 0 value (constant
extrapolation): linear theory says nothing there, and a vehicle at the surface
must not meet exponentially growing velocities.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from auvrac.core.bundle_names import SEA_COMPONENTS

__all__ = ["WAVE_COMPONENTS", "SeaSymbols", "WaveField", "wave_field"]

#: Components of the irregular sea in the generated code (unused ones have a_i = 0).
WAVE_COMPONENTS = SEA_COMPONENTS


@dataclass(frozen=True)
class SeaSymbols:
    """The run-time parameters of the sea, one entry per component (columns of K symbols).

    Attributes
    ----------
    amplitude : Matrix (K, 1)
        a_i, m.
    omega : Matrix (K, 1)
        omega_i, rad/s.
    k : Matrix (K, 1)
        |k_i|, rad/m.
    kx, ky : Matrix (K, 1)
        Wave-number vector, NED, rad/m.
    phase : Matrix (K, 1)
        eps_i, rad.
    depth : Symbol
        Water depth h, m.
    """

    amplitude: sp.Matrix
    omega: sp.Matrix
    k: sp.Matrix
    kx: sp.Matrix
    ky: sp.Matrix
    phase: sp.Matrix
    depth: sp.Symbol


@dataclass(frozen=True)
class WaveField:
    """The undisturbed wave field at a point.

    Attributes
    ----------
    velocity : Matrix (3, 1)
        Fluid velocity, NED, m/s.
    velocity_t : Matrix (3, 1)
        Its partial time derivative (the Eulerian acceleration), m/s^2.
    gradient : Matrix (3, 3)
        d velocity / d (x, y, z), 1/s.
    elevation : Expr
        Surface elevation above the point's (x, y), m (up).
    """

    velocity: sp.Matrix
    velocity_t: sp.Matrix
    gradient: sp.Matrix
    elevation: sp.Expr


def potential(t: sp.Symbol, x: sp.Symbol, y: sp.Symbol, z: sp.Symbol, sea: SeaSymbols) -> sp.Expr:
    """The velocity potential phi(t, x, y, z) of the module docstring, m^2/s.

    Parameters
    ----------
    t : Symbol
        s
    x, y, z : Symbol
        NED position, m (z down)
    sea : SeaSymbols
    """
    h = sea.depth
    phi = sp.S.Zero
    for i in range(sea.amplitude.shape[0]):
        a, w, k = sea.amplitude[i], sea.omega[i], sea.k[i]
        theta = w * t - sea.kx[i] * x - sea.ky[i] * y + sea.phase[i]
        F = (sp.exp(-k * z) + sp.exp(-k * (2 * h - z))) / (1 + sp.exp(-2 * k * h))
        phi += -(a * w / (k * sp.tanh(k * h))) * F * sp.sin(theta)
    return phi


def wave_field(t: sp.Expr, position: sp.Matrix, sea: SeaSymbols) -> WaveField:
    """The wave field at ``position`` (NED, m) and time ``t`` (s): v = grad phi and its derivatives.

    Parameters
    ----------
    t : Expr
        time, s
    position : Matrix (3, 1)
        NED position, m
    sea : SeaSymbols
    """
    T, X, Y, Z = sp.symbols("wave_t wave_x wave_y wave_z", real=True)
    phi = potential(T, X, Y, Z, sea)
    coords = (X, Y, Z)
    v = sp.Matrix([phi.diff(c) for c in coords])
    v_t = v.diff(T)
    grad = v.jacobian(sp.Matrix(coords))
    elevation = sum((sea.amplitude[i] * sp.cos(sea.omega[i] * T - sea.kx[i] * X - sea.ky[i] * Y + sea.phase[i])
                     for i in range(sea.amplitude.shape[0])), sp.S.Zero)
    # held at its surface value above z = 0 (see the module docstring)
    at = {T: t, X: position[0], Y: position[1], Z: sp.Max(position[2], 0)}
    above = sp.Piecewise((0, position[2] < 0), (1, True))
    grad = grad.xreplace(at)
    grad[:, 2] = grad[:, 2] * above
    return WaveField(v.xreplace(at), v_t.xreplace(at), grad, elevation.xreplace(at))
