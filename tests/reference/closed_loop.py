"""The closed loop written by hand in NumPy, from the raw vehicle and scenario files.

What a user would write without auvrac, and independent of it: the plant from
Fossen's formulas (:mod:`fossen`) on values read by :mod:`raw_vehicle`, the
corrected laws of the paper (shared/paper/CORRECTIONS.md) written out again,
the regressor from H's linearity in Theta_p (exact differences of the nominal
model), the scenario read with tomllib (degrees converted here), disturbances
and currents as smooth functions of time. The only thing taken from the
documentation rather than re-derived is the recipe of the unstructured
inertia perturbation (docs/formats.md): M_plant = M^1/2 (I + E) M^1/2 with E
the symmetric part of a seeded standard-normal 6 x 6 matrix scaled to
||E||_2 = size.

Plant with a current v_c (NED), Fossen 2021 eq. 10.x:
    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g = tau + J^T d_eta,
    nu_r = nu - [R^T v_c; 0].
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np

from fossen import FossenNumpy, J, Rzyx, S, kinematics_of
from raw_vehicle import read_raw_vehicle

ROWS, VELS = "XYZKMN", "uvwpqr"


def smoothstep(r, eps, width):
    """Remark 5's switch, made C^1: 0 for r <= eps, 1 for r >= eps + width."""
    if r <= eps:
        return 0.0
    if r >= eps + width:
        return 1.0
    u = (r - eps) / width
    return 3 * u**2 - 2 * u**3


def inertia_perturbation(M, size, seed):
    """The documented recipe: M^1/2 (I + E) M^1/2, E = sym(randn(6, 6)) scaled to ||E||_2 = size."""
    if size == 0:
        return M.copy()
    A = np.random.default_rng(seed).standard_normal((6, 6))
    E = (A + A.T) / 2
    E *= size / np.linalg.norm(E, 2)
    w, V = np.linalg.eigh(M)
    root = V @ np.diag(np.sqrt(w)) @ V.T
    out = root @ (np.eye(6) + E) @ root
    return (out + out.T) / 2


def _with_value(vehicle, name, value):
    out = copy.deepcopy(vehicle)
    if name.endswith("dot"):
        i, j = ROWS.index(name[0]), VELS.index(name[2])
        out.M_A[i, j] = out.M_A[j, i] = -value
    else:
        out.damping = [(r, m, value if w == name else v, w) for r, m, v, w in out.damping]
    return out


def _short_way(d):
    """A pose difference with its yaw wrapped into (-pi, pi]: the heading error is the smallest signed angle."""
    out = np.array(d, float)
    out[5] = np.arctan2(np.sin(out[5]), np.cos(out[5]))
    return out


class ReferenceClosedLoop:
    """RHS and outputs of a scenario's closed loop, from the files alone.

    Parameters
    ----------
    scenario_path : path
        A scenario file; its vehicle may be a shipped name (looked up in
        auvrac/vehicles/, read raw) or a path relative to the scenario.
    """

    def __init__(self, scenario_path, noise=None):
        scenario_path = Path(scenario_path)
        doc = tomllib.loads(scenario_path.read_text())
        self.doc = doc
        name = doc["plant"]["vehicle"]
        root = Path(__file__).resolve().parents[2]
        shipped = root / "auvrac" / "vehicles" / f"{name}.toml"
        vpath = (scenario_path.parent / name) if name.endswith(".toml") else shipped
        nominal = read_raw_vehicle(vpath)
        self.nominal = nominal
        # Plant: the nominal values scaled per coefficient.
        plant = nominal
        for key, factor in doc.get("uncertainty", {}).get("scale", {}).items():
            plant = _with_value(plant, key, nominal.value(key) * factor)
        self.plant_vehicle = plant
        self.plant = FossenNumpy(plant)
        unc = doc.get("uncertainty", {})
        self.M_plant = inertia_perturbation(self.plant.M, unc.get("inertia", 0.0), unc.get("inertia_seed", 0))
        self.M_plant_inv = np.linalg.inv(self.M_plant)
        # Controller: its own coefficient set, Theta_p = the adapted values.
        model = nominal.subset(nominal.controller_coefficients)
        self.adapted = list(nominal.adapted)
        self.theta_nominal = np.array([nominal.value(a) for a in self.adapted])
        self.theta_true = np.array([plant.value(a) for a in self.adapted])
        zero = model
        for a in self.adapted:
            zero = _with_value(zero, a, 0.0)
        self.model_zero = FossenNumpy(zero, cross_flow=False)
        # One model per adapted coefficient holding only that coefficient at 1 (no rigid body):
        # H is linear in each coefficient, so its column of zeta is that model's H.
        massless = copy.deepcopy(zero)
        massless.m, massless.I_b, massless.M_A, massless.damping = 0.0, np.zeros((3, 3)), np.zeros((6, 6)), []
        massless.damping = [(r, m, 0.0, w) for r, m, _, w in zero.damping if w in self.adapted]
        self.model_unit = [FossenNumpy(_with_value(massless, a, 1.0), cross_flow=False) for a in self.adapted]
        self.model_nominal = FossenNumpy(model, cross_flow=False)
        self._read_controller(doc["controller"])
        self._read_environment(doc, noise)

    def _read_controller(self, c):
        """The law's gains and initial estimates, as the scenario gives them."""
        self.law = c["law"]
        K = np.asarray(c["K"], float)
        self.K = np.diag(K) if K.ndim == 1 else K
        p = self.p = len(self.adapted)
        G = np.asarray(c["Gamma"], float)
        self.Gamma = np.diag(np.broadcast_to(G, (p,)).astype(float))
        self.gamma_alpha = c["gamma_alpha"]
        self.gamma_beta = c.get("gamma_beta", 1.0)
        self.rho = c.get("rho", 1.0)
        self.delta, self.sigma = c["delta"], c["sigma"]
        self.epsilon = c.get("epsilon", 1.0)
        self.width = c.get("dead_zone_width", 1.0)
        self.kappa_g = 1.0 if c.get("g_eta_in_H0", False) else 0.0
        att = np.deg2rad(c.get("M0_attitude_deg", [0.0, 0.0, 0.0]))
        self.M0 = self.model_nominal.earth(np.r_[0, 0, 0, att], np.zeros(6))[0]
        self.M0 = (self.M0 + self.M0.T) / 2
        self.theta0 = self.theta_nominal if c.get("theta_hat0", "nominal") == "nominal" else np.array(c["theta_hat0"])
        self.alpha0, self.beta0 = c.get("alpha_hat0", 0.0), c.get("beta_hat0", 0.0)

    def _read_environment(self, doc, noise):
        """Disturbance and current (smooth functions of time), the white noise, the reference, the start."""
        d = doc.get("disturbance", {})
        sn = d.get("sinusoid", {})
        self.bias = np.asarray(sn.get("bias", np.zeros(6)), float)
        self.amp = np.asarray(sn.get("amplitude", np.zeros(6)), float)
        self.omega_d = sn.get("omega", 0.0)
        self.onset = sn.get("onset", 0.0)
        self.ramp = sn.get("ramp", 0.0)          # a linear onset over this many seconds (0: a step)
        self.v_c = np.asarray(d.get("current", {}).get("velocity", np.zeros(3)), float)
        # White noise: a (6, N) array of samples, column k acting on (t_{k-1}, t_k] (the runtime's
        # convention); the loop is then integrated interval by interval.
        self.noise = None if noise is None else np.asarray(noise, float)
        self.output_step = doc["simulation"]["output_step"]
        if "white_noise" in d and self.noise is None:
            raise ValueError("the scenario has white noise: pass its samples as noise=")
        r = doc["reference"]
        self.W, self.Z = np.diag(r["omega"]), np.diag(r["zeta"])
        self.times = np.array([s["t"] for s in r["setpoints"]])
        self.setpoints = np.array([np.r_[s["position"], np.deg2rad(s["attitude_deg"])] for s in r["setpoints"]])
        ini = doc.get("initial", {})
        self.eta0 = np.r_[ini.get("position", [0, 0, 0]), np.deg2rad(ini.get("attitude_deg", [0, 0, 0]))]
        self.nu0 = np.asarray(ini.get("nu", np.zeros(6)), float)

    # ----------------------------------------------------------------- pieces
    def x0(self):
        return np.concatenate([self.eta0, self.nu0, self.theta0, [self.alpha0, self.beta0],
                               self.eta0, np.zeros(6), np.zeros(6)])

    def breakpoints(self, t_end):
        """Times where an input jumps: set-point switches and the disturbance onset."""
        pts = {float(t) for t in self.times if 0 < t < t_end}
        if (np.any(self.bias) or np.any(self.amp)) and 0 < self.onset < t_end:
            pts.add(float(self.onset))
        return sorted(pts)

    def d_eta(self, t):
        """Earth-frame disturbance, N and N m (zero before the onset), with the noise sample of t's interval."""
        d = np.zeros(6)
        if self.noise is not None and t > 0:
            d = d + self.noise[:, min(int(np.ceil(t / self.output_step - 1e-9)), self.noise.shape[1] - 1)]
        if t < self.onset or not (np.any(self.bias) or np.any(self.amp)):
            return d
        gate = 1.0 if self.ramp == 0 else min((t - self.onset) / self.ramp, 1.0)
        return d + gate * (self.bias + self.amp * np.sin(self.omega_d * t))

    def setpoint(self, t):
        """The set-point in force on (t_k, t_k+1]: the last switch strictly before t (t_0 = 0 at t = 0)."""
        k = max(int(np.searchsorted(self.times, t, side="left")) - 1, 0)
        return self.setpoints[k]

    def regressor(self, eta, nu):
        kin = kinematics_of(eta, nu)
        H0 = self.model_zero.earth(eta, nu, kin)[1]
        zeta = np.column_stack([m.earth(eta, nu, kin)[1] for m in self.model_unit])
        g_eta = kin[0].T @ self.model_zero.g(eta)
        return H0 + self.kappa_g * g_eta, zeta

    def control(self, t, x):
        """tau (body frame) and the estimates' rates, from the paper's laws (corrected)."""
        p = self.p
        eta, nu = x[:6], x[6:12]
        th, a_hat, b_hat = x[12:12 + p], x[12 + p], x[13 + p]
        ed, ed_dot, ed_ddot = x[14 + p:20 + p], x[20 + p:26 + p], x[26 + p:32 + p]
        Jm = J(eta)
        H0, zeta = self.regressor(eta, nu)
        e, e_dot = _short_way(ed - eta), ed_dot - Jm @ nu
        S_, S_r = e_dot + e, ed_ddot + e_dot
        c = self.delta * np.exp(-self.sigma * t)
        nS, nSr = np.linalg.norm(S_), np.linalg.norm(S_r)
        tau_a = zeta @ th + a_hat * (S_ / 2 + a_hat * S_ * nSr**2 / (a_hat * nSr * nS + c))
        if self.law == "theorem1":
            tau_s = S_ / (2 * self.rho)
        else:
            tau_s = np.zeros(6)
            tau_a = tau_a + b_hat**2 * S_ / (nS * b_hat + c)
        tau_eta = self.K @ S_ + self.M0 @ S_r + H0 + tau_a + tau_s
        th_dot = self.Gamma @ zeta.T @ S_
        a_dot = self.gamma_alpha * (S_ @ S_ / 2 + nSr * nS)
        w_a = smoothstep(np.linalg.norm(e), self.epsilon, self.width) if self.law.endswith("alpha-dz") else 1.0
        a_dot *= w_a
        if self.law == "theorem1":
            b_dot = 0.0
        else:
            w = smoothstep(np.linalg.norm(e), self.epsilon, self.width) if self.law.startswith("remark5") else 1.0
            b_dot = self.gamma_beta * w * nS
        return Jm.T @ tau_eta, tau_eta, th_dot, a_dot, b_dot, e

    def nu_dot(self, t, eta, nu, tau):
        pl = self.plant
        R = Rzyx(*eta[3:])
        nu_c = np.r_[R.T @ self.v_c, np.zeros(3)]
        nu_r = nu - nu_c
        nu_c_dot = np.r_[-S(nu[3:]) @ R.T @ self.v_c, np.zeros(3)]
        rhs = (tau + J(eta).T @ self.d_eta(t) - pl.CRB_nu(nu) - pl.CA_nu(nu_r) + pl.hydro_force(nu_r)
               - pl.g(eta) + pl.MA @ nu_c_dot)
        return self.M_plant_inv @ rhs

    def __call__(self, t, x):
        p = self.p
        eta, nu = x[:6], x[6:12]
        ed, ed_dot, ed_ddot = x[14 + p:20 + p], x[20 + p:26 + p], x[26 + p:32 + p]
        tau, _, th_dot, a_dot, b_dot, _ = self.control(t, x)
        r = self.setpoint(t)
        I6 = np.eye(6)
        # Third-order reference filter, Fossen 2021 eq. 12.12.
        ed_dddot = (self.W**3 @ _short_way(r - ed) - (2 * self.Z + I6) @ self.W @ ed_ddot
                    - (2 * self.Z + I6) @ self.W**2 @ ed_dot)
        return np.concatenate([J(eta) @ nu, self.nu_dot(t, eta, nu, tau), th_dot, [a_dot, b_dot],
                               ed_dot, ed_ddot, ed_dddot])

    def simulate(self, t_eval, rtol=1e-10, atol=1e-10, method="DOP853"):
        """Integrate with scipy, split at the breakpoints; returns states at t_eval (n_x, N)."""
        from scipy.integrate import solve_ivp

        t_end = float(t_eval[-1])
        edges = [0.0, *self.breakpoints(t_end), t_end]
        if self.noise is not None:       # the input jumps at every output time
            edges = sorted(set(edges) | {float(t) for t in t_eval})
        x = self.x0()
        out = np.empty((x.size, t_eval.size))
        self.stats = {"nfev": 0, "njev": 0, "calls": 0}
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            mask = (t_eval >= a) & (t_eval <= b)
            sol = solve_ivp(self, (a, b), x, method=method, rtol=rtol, atol=atol, dense_output=True)
            if not sol.success:
                raise RuntimeError(sol.message)
            out[:, mask] = sol.sol(t_eval[mask])
            x = sol.y[:, -1]
            self.stats["nfev"] += sol.nfev
            self.stats["njev"] += sol.njev
            self.stats["calls"] += 1
        return out
