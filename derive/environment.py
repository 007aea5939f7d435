"""Disturbance and ocean current as smooth functions of time inside the generated code.

- Earth-frame disturbance (paper eq. 2):
  d_eta(t) = g(t) (b + a o sin(omega t + phi)) + n, with the onset gate
  g(t) = g0 + g1 (t - t0) affine on each segment of the run (0 before the
  onset, 1 after, a ramp in between: the run is split at its kinks), and n
  white noise, piecewise constant on the output grid (the integrator's input u).
- Current, NED: v_c(t) = v0 + a_c sin(omega_c t), so that
  nu_c = [R^T v_c; 0] and nu_c_dot = [-S(omega_b) R^T v_c + R^T v_c_dot; 0]
  (omega_b the body rates, d/dt R^T = -S(omega_b) R^T; Fossen 2021 sec. 10.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .kinematics import Smtrx

__all__ = ["Disturbance", "disturbance", "Current", "current"]


@dataclass(frozen=True)
class Disturbance:
    """The disturbance's expression and the symbols it is made of.

    Attributes
    ----------
    d_eta : Matrix (6, 1)
        N, N, N, N m, N m, N m.
    """

    d_eta: sp.Matrix


def disturbance(t: sp.Symbol, gate: sp.Expr, bias: sp.Matrix, amplitude: sp.Matrix, omega: sp.Symbol,
                phase: sp.Matrix, noise: sp.Matrix) -> Disturbance:
    """d_eta(t) (see the module docstring).

    Parameters
    ----------
    t : Symbol
        time of the run, s
    gate : Expr
        onset gate g(t), 0..1
    bias, amplitude : Matrix (6, 1)
        N, N m
    omega : Symbol
        rad/s
    phase : Matrix (6, 1)
        rad
    noise : Matrix (6, 1)
        white-noise sample of the current output interval
    """
    periodic = sp.Matrix([bias[i] + amplitude[i] * sp.sin(omega * t + phase[i]) for i in range(6)])
    return Disturbance(gate * periodic + noise)


@dataclass(frozen=True)
class Current:
    """Relative-velocity terms of a current.

    Attributes
    ----------
    v_c : Matrix (3, 1)
        Current velocity, NED, m/s.
    nu_c, nu_c_dot : Matrix (6, 1)
        Current in body axes and its derivative along the motion.
    """

    v_c: sp.Matrix
    nu_c: sp.Matrix
    nu_c_dot: sp.Matrix


def current(t: sp.Symbol, R: sp.Matrix, omega_b: sp.Matrix, v0: sp.Matrix, amplitude: sp.Matrix,
            omega_c: sp.Symbol) -> Current:
    """nu_c and nu_c_dot of v_c(t) = v0 + a_c sin(omega_c t) (see the module docstring).

    Parameters
    ----------
    t : Symbol
        time of the run, s
    R : Matrix (3, 3)
        body -> NED rotation
    omega_b : Matrix (3, 1)
        body rates p, q, r
    v0, amplitude : Matrix (3, 1)
        m/s, NED
    omega_c : Symbol
        rad/s
    """
    v_c = v0 + amplitude * sp.sin(omega_c * t)
    v_c_dot = amplitude * omega_c * sp.cos(omega_c * t)
    body = R.T * v_c
    nu_c = sp.Matrix.vstack(body, sp.zeros(3, 1))
    nu_c_dot = sp.Matrix.vstack(-Smtrx(omega_b) * body + R.T * v_c_dot, sp.zeros(3, 1))
    return Current(v_c, nu_c, nu_c_dot)
