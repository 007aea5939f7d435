"""An independent, short NumPy implementation of Fossen's 6-DOF model.

Written from the textbook formulas (Fossen 2021) on values read by
:mod:`raw_vehicle` (its own TOML reading and unit conversion), with
parametrisations that differ from auvrac.derive where the book offers one,
so that agreement is not circular:

- C_RB nu from the velocity-independent form (Fossen eq. 3.57), not m2c;
- C_A nu as Kirchhoff cross products nu2 x p1, nu1 x p1 + nu2 x p2;
- g(eta) from the rotated weight and buoyancy forces (Fossen eq. 4.3),
  not the expanded eq. 4.6;
- J from elementary rotations, J^-1 by numerical inversion, J_dot by
  central differences;
- damping as the sum of the listed monomial forces, not a D(nu) matrix.
"""

from __future__ import annotations

import numpy as np

from raw_vehicle import RawVehicle


def S(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def cross(a, b):
    """a x b for 3-vectors, written out (numpy.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def Rx(a):
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def Ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def Rz(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def Rzyx(phi, theta, psi):
    return Rz(psi) @ Ry(theta) @ Rx(phi)


def Tzyx(phi, theta):
    # omega = Tinv Theta_dot: the body rates of unit Euler-angle rates (zyx), inverted numerically.
    Tinv = np.column_stack([[1, 0, 0], Rx(phi).T @ [0, 1, 0], Rx(phi).T @ Ry(theta).T @ [0, 0, 1]])
    return np.linalg.inv(Tinv)


def J(eta):
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(*eta[3:])
    out[3:, 3:] = Tzyx(eta[3], eta[4])
    return out


class FossenNumpy:
    """The body-frame and earth-frame model of a RawVehicle, numerically.

    Parameters
    ----------
    vehicle : RawVehicle
    cross_flow : bool
        Include the strip-theory cross-flow drag block, if the file has one.
    """

    def __init__(self, vehicle: RawVehicle, cross_flow: bool = True):
        self.v = vehicle
        self.cross_flow = vehicle.cross_flow if cross_flow else None
        self.MRB = vehicle.M_RB
        self.MA = vehicle.M_A
        self.M = self.MRB + self.MA

    def CRB_nu(self, nu):
        m, rg, Ib = self.v.m, self.v.r_g, self.v.I_b
        n1, n2 = nu[:3], nu[3:]
        # [m S(n2), -m S(n2) S(rg); m S(rg) S(n2), -S(Ib n2)] nu (Fossen eq. 3.57), applied block by block.
        top = m * cross(n2, n1) - m * cross(n2, cross(rg, n2))
        bottom = m * cross(rg, cross(n2, n1)) - cross(Ib @ n2, n2)
        return np.concatenate([top, bottom])

    def CA_nu(self, nu):
        p1 = self.MA[:3, :3] @ nu[:3] + self.MA[:3, 3:] @ nu[3:]
        p2 = self.MA[3:, :3] @ nu[:3] + self.MA[3:, 3:] @ nu[3:]
        return np.concatenate([cross(nu[3:], p1), cross(nu[:3], p1) + cross(nu[3:], p2)])

    def hydro_force(self, nu):
        """Sum of the listed velocity-derivative forces plus cross-flow drag."""
        f = np.zeros(6)
        for row, monomial, value, _ in self.v.damping:
            term = value
            for i, a in monomial:
                term *= abs(nu[i]) if a else nu[i]
            f[row] += term
        cf = self.cross_flow
        if cf is not None:
            xi, wi = np.polynomial.legendre.leggauss(cf["points"])
            x = (cf["x_nose"] + cf["x_tail"]) / 2 + (cf["x_nose"] - cf["x_tail"]) / 2 * xi
            w = wi * (cf["x_nose"] - cf["x_tail"]) / 2
            vy = nu[1] + x * nu[5]
            vz = nu[2] - x * nu[4]
            k = self.v.rho / 2
            f[1] -= k * cf["Cd_y"] * cf["height"] * np.sum(w * np.abs(vy) * vy)
            f[5] -= k * cf["Cd_y"] * cf["height"] * np.sum(w * x * np.abs(vy) * vy)
            f[2] -= k * cf["Cd_z"] * cf["width"] * np.sum(w * np.abs(vz) * vz)
            f[4] += k * cf["Cd_z"] * cf["width"] * np.sum(w * x * np.abs(vz) * vz)
        return f

    def g(self, eta):
        R = Rzyx(*eta[3:])
        fg = R.T @ [0, 0, self.v.W]
        fb = R.T @ [0, 0, -self.v.B]
        return -np.concatenate([fg + fb, cross(self.v.r_g, fg) + cross(self.v.r_b, fb)])

    def nu_dot(self, eta, nu, tau):
        rhs = tau - self.CRB_nu(nu) - self.CA_nu(nu) + self.hydro_force(nu) - self.g(eta)
        return np.linalg.solve(self.M, rhs)

    def J_dot(self, eta, nu, h=1e-6):
        eta_dot = J(eta) @ nu
        return (J(eta + h * eta_dot) - J(eta - h * eta_dot)) / (2 * h)

    def earth(self, eta, nu, kinematics=None):
        """M_eta and H = C_eta eta_dot + D_eta eta_dot, numerically.

        ``kinematics`` = (J^-1, J^-1 J_dot nu) may be passed to share them between models.
        """
        Ji, a = kinematics if kinematics is not None else kinematics_of(eta, nu)
        M_eta = Ji.T @ self.M @ Ji
        body = self.CRB_nu(nu) + self.CA_nu(nu) - self.hydro_force(nu)
        H = Ji.T @ (body - self.M @ a)
        return M_eta, H


def kinematics_of(eta, nu, h=1e-6):
    """J^-1 (numerical inverse) and J^-1 J_dot nu (J_dot by central differences)."""
    Ji = np.linalg.inv(J(eta))
    eta_dot = J(eta) @ nu
    J_dot = (J(eta + h * eta_dot) - J(eta - h * eta_dot)) / (2 * h)
    return Ji, Ji @ J_dot @ nu
