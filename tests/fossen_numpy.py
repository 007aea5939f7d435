"""An independent, short NumPy implementation of Fossen's 6-DOF model.

Written from the textbook formulas (Fossen 2021), with parametrisations that
differ from auvrac.derive where the book offers one, so that agreement is
not circular:

- C_RB nu from the velocity-independent form (Fossen eq. 3.57), not m2c;
- C_A nu as Kirchhoff cross products nu2 x p1, nu1 x p1 + nu2 x p2;
- g(eta) from the rotated weight and buoyancy forces (Fossen eq. 4.3),
  not the expanded eq. 4.6;
- J^-1 by numerical inversion, J_dot by central differences.
"""

from __future__ import annotations

import numpy as np

from auvrac.sname import parse_added_mass, parse_damping


def S(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def Rzyx(phi, theta, psi):
    def Rx(a):
        return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])

    def Ry(a):
        return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])

    def Rz(a):
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

    return Rz(psi) @ Ry(theta) @ Rx(phi)


def Tzyx(phi, theta):
    # Columns: body rates that produce unit Euler-angle rates (Fossen eq. 2.28 inverted numerically).
    Tinv = np.column_stack([[1, 0, 0],
                            np.array([[1, 0, 0], [0, np.cos(phi), np.sin(phi)],
                                      [0, -np.sin(phi), np.cos(phi)]]) @ [0, 1, 0],
                            (np.array([[1, 0, 0], [0, np.cos(phi), np.sin(phi)],
                                       [0, -np.sin(phi), np.cos(phi)]])
                             @ np.array([[np.cos(theta), 0, -np.sin(theta)], [0, 1, 0],
                                         [np.sin(theta), 0, np.cos(theta)]]) @ [0, 0, 1])])
    return np.linalg.inv(Tinv)


def J(eta):
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(*eta[3:])
    out[3:, 3:] = Tzyx(eta[3], eta[4])
    return out


class FossenNumpy:
    """The body-frame and earth-frame model of a Vehicle, numerically."""

    def __init__(self, vehicle, coefficients=None, cross_flow=True):
        self.v = vehicle
        names = coefficients if coefficients is not None else (
            list(vehicle.added_mass) + list(vehicle.damping))
        self.added = {n: vehicle.added_mass[n] for n in names if n in vehicle.added_mass}
        self.damping = {n: vehicle.damping[n] for n in names if n in vehicle.damping}
        self.cross_flow = vehicle.cross_flow if cross_flow else None
        m, rg = vehicle.mass, np.array(vehicle.r_g)
        self.MRB = np.block([[m * np.eye(3), -m * S(rg)], [m * S(rg), vehicle.inertia_tensor()]])
        self.MA = np.zeros((6, 6))
        for n, val in self.added.items():
            d = parse_added_mass(n)
            self.MA[d.row, d.col] = self.MA[d.col, d.row] = -val
        self.M = self.MRB + self.MA

    def CRB_nu(self, nu):
        m, rg, Ib = self.v.mass, np.array(self.v.r_g), self.v.inertia_tensor()
        n2 = nu[3:]
        C = np.block([[m * S(n2), -m * S(n2) @ S(rg)], [m * S(rg) @ S(n2), -S(Ib @ n2)]])
        return C @ nu

    def CA_nu(self, nu):
        p1 = self.MA[:3, :3] @ nu[:3] + self.MA[:3, 3:] @ nu[3:]
        p2 = self.MA[3:, :3] @ nu[:3] + self.MA[3:, 3:] @ nu[3:]
        return np.concatenate([np.cross(nu[3:], p1), np.cross(nu[:3], p1) + np.cross(nu[3:], p2)])

    def hydro_force(self, nu):
        """Sum of the listed velocity-derivative forces plus cross-flow drag."""
        f = np.zeros(6)
        for n, val in self.damping.items():
            d = parse_damping(n)
            f[d.row] += val * np.prod([abs(nu[i]) if a else nu[i] for i, a in d.factors])
        cf = self.cross_flow
        if cf is not None:
            xi, wi = np.polynomial.legendre.leggauss(cf.points)
            x = (cf.x_nose + cf.x_tail) / 2 + (cf.x_nose - cf.x_tail) / 2 * xi
            w = wi * (cf.x_nose - cf.x_tail) / 2
            vy = nu[1] + x * nu[5]
            vz = nu[2] - x * nu[4]
            k = self.v.rho / 2
            f[1] -= k * cf.Cd_y * cf.height * np.sum(w * np.abs(vy) * vy)
            f[5] -= k * cf.Cd_y * cf.height * np.sum(w * x * np.abs(vy) * vy)
            f[2] -= k * cf.Cd_z * cf.width * np.sum(w * np.abs(vz) * vz)
            f[4] += k * cf.Cd_z * cf.width * np.sum(w * x * np.abs(vz) * vz)
        return f

    def g(self, eta):
        R = Rzyx(*eta[3:])
        fg = R.T @ [0, 0, self.v.weight]
        fb = R.T @ [0, 0, -self.v.buoyancy]
        rg, rb = np.array(self.v.r_g), np.array(self.v.r_b)
        return -np.concatenate([fg + fb, np.cross(rg, fg) + np.cross(rb, fb)])

    def nu_dot(self, eta, nu, tau):
        rhs = tau - self.CRB_nu(nu) - self.CA_nu(nu) + self.hydro_force(nu) - self.g(eta)
        return np.linalg.solve(self.M, rhs)

    def J_dot(self, eta, nu, h=1e-6):
        eta_dot = J(eta) @ nu
        return (J(eta + h * eta_dot) - J(eta - h * eta_dot)) / (2 * h)

    def earth(self, eta, nu):
        """M_eta and H = C_eta eta_dot + D_eta eta_dot, numerically."""
        Jm = J(eta)
        Ji = np.linalg.inv(Jm)
        M_eta = Ji.T @ self.M @ Ji
        body = self.CRB_nu(nu) + self.CA_nu(nu) - self.hydro_force(nu)
        H = Ji.T @ (body - self.M @ Ji @ self.J_dot(eta, nu) @ nu)
        return M_eta, H
