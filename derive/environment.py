"""Disturbance and ocean current as smooth functions of time inside the generated code.

- Earth-frame disturbance (paper eq. 2):
  d_eta(t) = g(t) (b + a o sin(omega t + phi)) + n, with the onset gate
  g(t) = g0 + g1 (t - t0) affine on each segment of the run (0 before the
  onset, 1 after, a ramp in between: the run is split at its kinks), and n
  white noise, piecewise constant on the output grid (the integrator's input u).
- The fluid's velocity, NED: the current v0 + a_c sin(omega_c t), plus, in a
  sea, the waves' orbital velocity v_w(t, p) at the vehicle's position p
  (derive/waves.py). With v_c the sum,
  nu_c = [R^T v_c; 0] and nu_c_dot = [-S(omega_b) R^T v_c + R^T dv_c/dt; 0]
  (omega_b the body rates, d/dt R^T = -S(omega_b) R^T; Fossen 2021 sec. 10.3),
  dv_c/dt the rate along the vehicle's path, dv_w/dt = d_t v_w + (grad v_w) p_dot.
- The Froude-Krylov force of the fluid's (Eulerian) acceleration a = d_t v_c:
  tau_FK = [m_d R^T a; r_b x m_d R^T a], m_d = rho V the displaced mass, acting at
  the centre of buoyancy (the undisturbed pressure gradient, uniform over a hull
  small against the wavelength; Faltinsen 1990 ch. 4). With the added-mass term
  M_A nu_c_dot of the relative-velocity model it makes the Morison inertia force
  rho V (1 + C_a) a on a vehicle held in the flow.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .kinematics import Smtrx
from .waves import WaveField

__all__ = ["Disturbance", "disturbance", "Current", "current", "froude_krylov"]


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
    a_c : Matrix (3, 1)
        The fluid's Eulerian acceleration at the vehicle, NED, m/s^2.
    v_w : Matrix (3, 1)
        The waves' part of v_c (zero in calm water), m/s.
    elevation : Expr
        Surface elevation above the vehicle, m (0 in calm water).
    """

    v_c: sp.Matrix
    nu_c: sp.Matrix
    nu_c_dot: sp.Matrix
    a_c: sp.Matrix
    v_w: sp.Matrix
    elevation: sp.Expr


def current(t: sp.Symbol, R: sp.Matrix, omega_b: sp.Matrix, v0: sp.Matrix, amplitude: sp.Matrix,
            omega_c: sp.Symbol, waves: WaveField | None = None, p_dot: sp.Matrix | None = None) -> Current:
    """nu_c and nu_c_dot of the current v0 + a_c sin(omega_c t), plus waves (see the module docstring).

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
    waves : WaveField, optional
        The waves' field at the vehicle's position (derive/waves.py).
    p_dot : Matrix (3, 1), optional
        The vehicle's NED velocity, m/s (with ``waves``: the convective part of dv_w/dt).
    """
    v_c = v0 + amplitude * sp.sin(omega_c * t)
    a_c = amplitude * omega_c * sp.cos(omega_c * t)
    v_c_dot = a_c
    v_w, elevation = sp.zeros(3, 1), sp.S.Zero
    if waves is not None:
        v_w, elevation = waves.velocity, waves.elevation
        v_c = v_c + v_w
        a_c = a_c + waves.velocity_t
        v_c_dot = a_c + waves.gradient * p_dot
    body = R.T * v_c
    nu_c = sp.Matrix.vstack(body, sp.zeros(3, 1))
    nu_c_dot = sp.Matrix.vstack(-Smtrx(omega_b) * body + R.T * v_c_dot, sp.zeros(3, 1))
    return Current(v_c, nu_c, nu_c_dot, a_c, v_w, elevation)


def froude_krylov(R: sp.Matrix, a_c: sp.Matrix, displaced_mass: sp.Expr, r_b: sp.Matrix) -> sp.Matrix:
    """tau_FK = [m_d R^T a; r_b x m_d R^T a], body axes (see the module docstring).

    Parameters
    ----------
    R : Matrix (3, 3)
        body -> NED rotation
    a_c : Matrix (3, 1)
        the fluid's Eulerian acceleration, NED, m/s^2
    displaced_mass : Expr
        rho V, kg
    r_b : Matrix (3, 1)
        centre of buoyancy, body axes, m
    """
    force = displaced_mass * (R.T * a_c)
    return sp.Matrix.vstack(force, r_b.cross(force))
