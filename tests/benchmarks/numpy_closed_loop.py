"""The closed loop written by hand in NumPy, integrated with scipy's solve_ivp.

What a user would write without auvrac: the plant from Fossen's formulas
(tests/fossen_numpy.py), the Theorem 2 / Remark 5 law from the paper, the
regressor from H's linearity in Theta_p (p + 1 evaluations of the nominal
model), piecewise-constant inputs looked up by interval. It takes its numbers
from an assembled :class:`auvrac.runtime.closed_loop.ClosedLoop`, so that the
two implementations integrate the same problem.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fossen_numpy import FossenNumpy, J  # noqa: E402


def smoothstep(r, eps, width):
    if r <= eps:
        return 0.0
    if r >= eps + width:
        return 1.0
    u = (r - eps) / width
    return 3 * u**2 - 2 * u**3


class NumpyClosedLoop:
    """RHS of the Remark 5 (or Theorem 2) closed loop without a current."""

    def __init__(self, loop, U, dt):
        sc = loop.scenario
        if np.any(sc.disturbance.current != 0):
            raise ValueError("the hand-written loop has no current")
        v = loop.vehicle
        values = {**v.added_mass, **v.damping}
        scaled = {k: values[k] * sc.uncertainty.scale.get(k, 1.0) for k in values}
        plant_vehicle = type(v)(**{**v.__dict__, "added_mass": {k: scaled[k] for k in v.added_mass},
                                   "damping": {k: scaled[k] for k in v.damping}})
        self.plant = FossenNumpy(plant_vehicle)
        self.M_inv = np.linalg.inv(loop.M_plant)
        self.vehicle = v
        self.adapted = loop.adapted
        self.coefficients = list(v.controller.coefficients)
        self.p = len(self.adapted)
        self.models = []  # nominal model with Theta_p = 0 and with unit vectors
        for j in range(-1, self.p):
            vals = {k: values[k] for k in self.coefficients}
            for a in self.adapted:
                vals[a] = 0.0
            if j >= 0:
                vals[self.adapted[j]] = 1.0
            mv = type(v)(**{**v.__dict__, "added_mass": {k: vals[k] for k in v.added_mass if k in vals},
                            "damping": {k: vals[k] for k in v.damping if k in vals}})
            self.models.append(FossenNumpy(mv, self.coefficients, cross_flow=False))
        c = sc.controller
        self.K, self.M0, self.Gamma = loop.K, loop.M0, loop.Gamma
        self.c = c
        self.dead_zone = c.law.startswith("remark5")
        self.W, self.Z = np.diag(sc.reference.omega), np.diag(sc.reference.zeta)
        self.U, self.dt = U, dt

    def regressor(self, eta, nu):
        H0 = self.models[0].earth(eta, nu)[1]
        zeta = np.column_stack([m.earth(eta, nu)[1] - H0 for m in self.models[1:]])
        return H0, zeta

    def __call__(self, t, x):
        p = self.p
        eta, nu = x[:6], x[6:12]
        th, a_hat, b_hat = x[12:12 + p], x[12 + p], x[13 + p]
        ed, ed_dot, ed_ddot = x[14 + p:20 + p], x[20 + p:26 + p], x[26 + p:32 + p]
        k = min(max(int(np.ceil(t / self.dt - 1e-9)), 1), self.U.shape[1] - 1)
        d_eta, r = self.U[:6, k], self.U[6:, k]
        Jm = J(eta)
        eta_dot = Jm @ nu
        H0, zeta = self.regressor(eta, nu)
        c = self.c
        e, e_dot = ed - eta, ed_dot - eta_dot
        S, S_r = e_dot + e, ed_ddot + e_dot
        cc = c.delta * np.exp(-c.sigma * t)
        nS, nSr = np.linalg.norm(S), np.linalg.norm(S_r)
        tau_a = zeta @ th + a_hat * (S / 2 + a_hat * S * nSr**2 / (a_hat * nSr * nS + cc))
        tau_a += b_hat**2 * S / (nS * b_hat + cc)
        tau_eta = self.K @ S + self.M0 @ S_r + H0 + tau_a
        th_dot = self.Gamma @ zeta.T @ S
        a_dot = c.gamma_alpha * (S @ S / 2 + nSr * nS)
        w = smoothstep(np.linalg.norm(e), c.epsilon, c.dead_zone_width) if self.dead_zone else 1.0
        b_dot = c.gamma_beta * w * nS
        tau = Jm.T @ tau_eta
        pl = self.plant
        rhs = tau + Jm.T @ d_eta - pl.CRB_nu(nu) - pl.CA_nu(nu) + pl.hydro_force(nu) - pl.g(eta)
        nu_dot = self.M_inv @ rhs
        I6 = np.eye(6)
        ed_dddot = self.W**3 @ (r - ed) - (2 * self.Z + I6) @ self.W @ ed_ddot \
            - (2 * self.Z + I6) @ self.W**2 @ ed_dot
        return np.concatenate([eta_dot, nu_dot, th_dot, [a_dot, b_dot], ed_dot, ed_ddot, ed_dddot])
