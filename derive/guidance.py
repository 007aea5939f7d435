"""Line-of-sight guidance along straight legs between waypoints: LOS and integral LOS (ILOS).

A leg runs from waypoint p_k = (x_k, y_k) with course pi_p (rad, from north
toward east). The vehicle's along-track and cross-track positions on it are
(Fossen 2021 eq. 12.55)

    s = (x - x_k) cos(pi_p) + (y - y_k) sin(pi_p)
    e = -(x - x_k) sin(pi_p) + (y - y_k) cos(pi_p)        (e > 0: right of the leg)

and the desired heading is the lookahead-based LOS law (Fossen 2021 eq. 12.79),
with the integral term of ILOS (Borhaug, Pavlov and Pettersen 2008; Fossen 2021
eq. 12.108-12.109) that lets the vehicle crab into a current:

    psi_d = pi_p - atan((e + kappa e_int) / Delta)
    e_int_dot = Delta e / (Delta^2 + (e + kappa e_int)^2)

(kappa = 0 is plain LOS). The along-path point moves along the leg at the
speed U: s_d(t) = s0 + U t. While guidance is on, the set-point of the reference
filter (derive/reference.py) is the point at s_d *beside the vehicle*,

    r = (x_k, y_k) + s_d (cos pi_p, sin pi_p) + e (-sin pi_p, cos pi_p),

at the leg's depth, level, heading psi_d: the law tracks the along-path point and
the heading, and the cross-track error is left to the heading, as line-of-sight
guidance means (a set-point on the path itself would have the fully actuated law
push the vehicle sideways onto it, and the guidance would not matter). The filter
turns r into the smooth eta_des and its two derivatives that the laws take; its
yaw error is taken the short way round, so the course needs no unwrapping.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["GuidanceSymbols", "Guidance", "guidance"]


@dataclass(frozen=True)
class GuidanceSymbols:
    """The guidance's parameters (run constants) and its leg (segment parameters).

    Attributes
    ----------
    lookahead : Symbol
        Delta, m.
    kappa : Symbol
        ILOS integral gain, - (0: LOS).
    speed : Symbol
        U, speed of the along-path point, m/s.
    on : Symbol
        1 while guidance sets the reference, 0 for the scenario's set-points.
    x_k, y_k : Symbol
        The leg's first waypoint, NED, m.
    course : Symbol
        pi_p, rad.
    along0 : Symbol
        s0, the along-path point's distance along the leg at the segment's start, m.
    depth : Symbol
        The leg's depth, m.
    e_int : Symbol
        The ILOS integral state, m.
    """

    lookahead: sp.Symbol
    kappa: sp.Symbol
    speed: sp.Symbol
    on: sp.Symbol
    x_k: sp.Symbol
    y_k: sp.Symbol
    course: sp.Symbol
    along0: sp.Symbol
    depth: sp.Symbol
    e_int: sp.Symbol


@dataclass(frozen=True)
class Guidance:
    """The guidance's expressions.

    Attributes
    ----------
    setpoint : Matrix (6, 1)
        The reference filter's set-point (the scenario's, or the guidance's while on).
    e_int_dot : Expr
        m/s.
    along, cross : Expr
        s and e of the vehicle on the leg, m.
    along_error : Expr
        The along-path point's s minus the vehicle's, m.
    heading : Expr
        psi_d, rad.
    """

    setpoint: sp.Matrix
    e_int_dot: sp.Expr
    along: sp.Expr
    cross: sp.Expr
    along_error: sp.Expr
    heading: sp.Expr


def guidance(g: GuidanceSymbols, eta: sp.Matrix, t_segment: sp.Symbol, setpoint: sp.Matrix) -> Guidance:
    """LOS/ILOS on the current leg (see the module docstring).

    Parameters
    ----------
    g : GuidanceSymbols
    eta : Matrix (6, 1)
        the vehicle's position and attitude, m and rad
    t_segment : Symbol
        time since the segment's start, s
    setpoint : Matrix (6, 1)
        the scenario's set-point, used while guidance is off, m and rad
    """
    c, s = sp.cos(g.course), sp.sin(g.course)
    dx, dy = eta[0] - g.x_k, eta[1] - g.y_k
    along = dx * c + dy * s                                        # Fossen 2021 eq. 12.55
    cross = -dx * s + dy * c
    offset = cross + g.kappa * g.e_int
    heading = g.course - sp.atan(offset / g.lookahead)             # eq. 12.79 / 12.108
    e_int_dot = g.on * g.lookahead * cross / (g.lookahead**2 + offset**2)   # eq. 12.109
    point = g.along0 + g.on * g.speed * t_segment
    ahead = point - along                       # how far the along-path point is ahead of the vehicle
    guided = sp.Matrix([eta[0] + ahead * sp.cos(eta[5]), eta[1] + ahead * sp.sin(eta[5]), g.depth, 0, 0, heading])
    blended = setpoint + g.on * (guided - setpoint)
    return Guidance(blended, e_int_dot, along, cross, point - along, heading)
