"""Structural checks of a derived model, exact where SymPy decides them cheaply.

Each check returns a :class:`CheckResult`; :func:`run_checks` runs them all
for one vehicle. Numeric checks use seeded random points inside the model's
domain (|theta| < pi/2) and a relative tolerance; identities are scaled by
the sum of the magnitudes of their terms, so that round-off passes and any
modelling error fails.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from auvrac.core.vehicle import Vehicle

from .model import BodyModel, EarthModel, body_model, earth_model
from .regressor import Regressor, regressor
from .to_casadi import SympyToCasadi

__all__ = ["CheckResult", "NumericModel", "run_checks", "DEFAULT_POINTS", "DEFAULT_RTOL"]

DEFAULT_POINTS = 200
DEFAULT_RTOL = 1e-9
#: Largest |pitch| sampled, rad (inside the domain |theta| < pi/2).
MAX_SAMPLED_PITCH = np.deg2rad(80.0)


@dataclass(frozen=True)
class CheckResult:
    """Outcome of one structural check.

    Attributes
    ----------
    name : str
        What was checked, e.g. ``"C(nu) = -C(nu)^T"``.
    model : str
        ``"plant"`` or ``"controller"``.
    passed : bool
    method : str
        ``"exact"`` or ``"N random points"``.
    error : float
        Largest relative error found (0.0 for an exact check).
    info : str
        Extra information worth showing (e.g. the smallest eigenvalue).
    where : str
        The state of the largest error (worth showing when the check fails).
    """

    name: str
    model: str
    passed: bool
    method: str
    error: float
    info: str = ""
    where: str = ""


class NumericModel:
    """NumPy evaluation of an earth model's matrices (via lambdify, for checks).

    Parameters
    ----------
    earth : EarthModel
    reg : Regressor, optional
        Include H0 and zeta.
    with_M_eta_dot : bool
        Also differentiate M_eta symbolically along eta_dot = J nu.
    """

    def __init__(self, earth: EarthModel, reg: Regressor | None = None,
                 with_M_eta_dot: bool = False) -> None:
        body = earth.body
        self.body = body
        self.names = ["J", "J_inv", "J_dot", "M", "C", "D", "g", "M_eta", "C_eta", "D_eta",
                      "g_eta", "H"]
        exprs = [body.J, body.J_inv, earth.J_dot, body.M, body.C, body.D, body.g, earth.M_eta,
                 earth.C_eta, earth.D_eta, earth.g_eta, earth.H]
        if reg is not None:
            self.names += ["H0", "zeta"]
            exprs += [reg.H0, reg.zeta]
            self.adapted = [p.name for p in reg.adapted]
        if with_M_eta_dot:
            M_eta_dot = sp.zeros(6, 6)
            for i in (3, 4, 5):
                M_eta_dot += earth.M_eta.diff(body.eta[i]) * earth.eta_dot[i]
            self.names.append("M_eta_dot")
            exprs.append(M_eta_dot)
        symbols = list(body.eta) + list(body.nu) + [p.symbol for p in body.parameters]
        # CasADi's virtual machine, not sympy.lambdify: the same numbers (IEEE double, the
        # expressions translated term by term), and 5 s less for a vehicle's checks
        x = ca.SX.sym("x", len(symbols))
        translate = SympyToCasadi({sym: x[k] for k, sym in enumerate(symbols)})
        self._shapes = [e.shape for e in exprs]
        self._f = ca.Function("numeric_model", [x], [translate.matrix(e) for e in exprs])
        self.nominal = np.array([p.value for p in body.parameters])

    def __call__(self, eta: np.ndarray, nu: np.ndarray, params: np.ndarray | None = None
                 ) -> dict[str, np.ndarray]:
        """Evaluate every matrix at one state; ``params`` defaults to the nominal values."""
        params = self.nominal if params is None else params
        out = self._f(np.concatenate([np.ravel(eta), np.ravel(nu), np.ravel(params)]).astype(float))
        out = out if isinstance(out, list | tuple) else [out]
        return {n: np.array(v, dtype=float).reshape(shape)
                for n, v, shape in zip(self.names, out, self._shapes, strict=True)}


def _random_states(rng: np.random.Generator, n: int):
    """Seeded states inside the domain: attitudes |theta| <= 80 deg, moderate speeds."""
    for _ in range(n):
        eta = np.concatenate([rng.normal(0, 10, 3),
                              [rng.uniform(-np.pi, np.pi), rng.uniform(-MAX_SAMPLED_PITCH, MAX_SAMPLED_PITCH),
                               rng.uniform(-np.pi, np.pi)]])
        nu = np.concatenate([rng.normal(0, 1.5, 3), rng.normal(0, 0.3, 3)])
        yield eta, nu


def _rel(residual: np.ndarray, *terms: np.ndarray) -> float:
    scale = sum(np.abs(t).sum() for t in terms) + 1e-300
    return float(np.abs(residual).max() / scale) if residual.size else 0.0


def _exact_zero(matrix: sp.Matrix) -> bool:
    return all(sp.expand(e) == 0 for e in matrix)


def _exact_checks(body: BodyModel) -> list[CheckResult]:
    part = body.part
    results = []
    results.append(CheckResult("M = M^T", part, _exact_zero(body.M - body.M.T), "exact", 0.0))
    skew = _exact_zero(body.C + body.C.T)
    results.append(CheckResult("C(nu) = -C(nu)^T", part, skew, "exact", 0.0))
    quad = sp.expand((body.nu.T * body.C * body.nu)[0]) == 0
    results.append(CheckResult("nu^T C(nu) nu = 0", part, quad, "exact", 0.0))
    eig = np.linalg.eigvalsh(np.array(body.M.subs(body.values()), dtype=float))
    results.append(CheckResult("M > 0 (nominal values)", part, bool(eig.min() > 0), "exact", 0.0,
                               info=f"smallest eigenvalue {eig.min():.6g}"))
    return results


def _numeric_checks(num: NumericModel, part: str, points: int, rtol: float,
                    seed: int) -> list[CheckResult]:
    rng = np.random.default_rng(seed)
    worst = {k: (0.0, "") for k in ("JJinv", "Meta_spd", "skew_eta", "H_def", "frames", "split")}
    min_eig = np.inf
    has_split = "zeta" in num.names

    def note(key: str, err: float, where: str) -> None:
        if err > worst[key][0]:
            worst[key] = (err, where)

    for eta, nu in _random_states(rng, points):
        # Identities hold for any parameter values: perturb them too.
        params = num.nominal * rng.uniform(0.5, 1.5, num.nominal.size)
        m = num(eta, nu)
        mp = num(eta, nu, params)
        at = f"eta={np.array2string(eta, precision=3)}, nu={np.array2string(nu, precision=3)}"
        note("JJinv", float(np.abs(m["J"] @ m["J_inv"] - np.eye(6)).max()), at)
        sym_err = _rel(m["M_eta"] - m["M_eta"].T, m["M_eta"])
        note("Meta_spd", sym_err, at)
        min_eig = min(min_eig, np.linalg.eigvalsh(0.5 * (m["M_eta"] + m["M_eta"].T)).min())
        eta_dot = mp["J"] @ nu
        if "M_eta_dot" in num.names:
            s = rng.normal(size=6)
            a, b = s @ mp["M_eta_dot"] @ s, 2 * s @ mp["C_eta"] @ s
            note("skew_eta", abs(a - b) / (abs(a) + abs(b) + 1e-300), at)
        H_def = mp["C_eta"] @ eta_dot + mp["D_eta"] @ eta_dot
        note("H_def", _rel(mp["H"].ravel() - H_def, mp["C_eta"] @ eta_dot, mp["D_eta"] @ eta_dot), at)
        tau = rng.normal(size=6) * np.abs(np.diag(mp["M"]))
        nu_dot = np.linalg.solve(mp["M"], tau - mp["C"] @ nu - mp["D"] @ nu - mp["g"].ravel())
        eta_dd_body = mp["J"] @ nu_dot + mp["J_dot"] @ nu
        rhs = mp["J_inv"].T @ tau - mp["C_eta"] @ eta_dot - mp["D_eta"] @ eta_dot - mp["g_eta"].ravel()
        eta_dd_earth = np.linalg.solve(mp["M_eta"], rhs)
        note("frames", _rel(eta_dd_earth - eta_dd_body, mp["J"] @ nu_dot, mp["J_dot"] @ nu), at)
        if has_split:
            index = {p.name: i for i, p in enumerate(num.body.parameters)}
            theta = np.array([params[index[a]] for a in num.adapted])
            zt = mp["zeta"] @ theta
            note("split", _rel(mp["H"].ravel() - mp["H0"].ravel() - zt, mp["H0"], zt), at)

    method = f"{points} random points"
    out = [
        CheckResult("J J^-1 = I", part, worst["JJinv"][0] <= rtol, method, worst["JJinv"][0],
                    where=worst["JJinv"][1]),
        CheckResult("M_eta = M_eta^T > 0", part, worst["Meta_spd"][0] <= rtol and min_eig > 0, method,
                    worst["Meta_spd"][0], info=f"smallest eigenvalue {min_eig:.6g}",
                    where=worst["Meta_spd"][1]),
        CheckResult("H = C_eta eta_dot + D_eta eta_dot", part, worst["H_def"][0] <= rtol, method,
                    worst["H_def"][0], where=worst["H_def"][1]),
        CheckResult("eta_dd(earth) = J nu_dot + J_dot nu", part, worst["frames"][0] <= rtol, method,
                    worst["frames"][0], where=worst["frames"][1]),
    ]
    if "M_eta_dot" in num.names:
        out.append(CheckResult("s^T (M_eta_dot - 2 C_eta) s = 0", part, worst["skew_eta"][0] <= rtol,
                               method, worst["skew_eta"][0], where=worst["skew_eta"][1]))
    if has_split:
        out.append(CheckResult("H = H0 + zeta Theta_p", part, worst["split"][0] <= rtol, method,
                               worst["split"][0], where=worst["split"][1]))
    return out


def run_checks(vehicle: Vehicle, points: int = DEFAULT_POINTS, rtol: float = DEFAULT_RTOL,
               seed: int = 0) -> tuple[list[CheckResult], dict[str, float]]:
    """Run every structural check on the plant and the controller model of ``vehicle``.

    Parameters
    ----------
    vehicle : Vehicle
    points : int
        Seeded random points per numeric check.
    rtol : float
        Relative tolerance of the numeric identities.
    seed : int
        Seed of the random points.

    Returns
    -------
    results : list of CheckResult
    timings : dict
        Seconds spent deriving and checking.
    """
    t0 = time.perf_counter()
    plant_body = body_model(vehicle, "plant")
    plant = earth_model(plant_body)
    ctrl_body = body_model(vehicle, "controller")
    ctrl = earth_model(ctrl_body)
    reg = regressor(ctrl, vehicle.controller.adapted)
    t1 = time.perf_counter()
    results = _exact_checks(plant_body) + _exact_checks(ctrl_body)
    results += _numeric_checks(NumericModel(plant, with_M_eta_dot=True), "plant", points, rtol, seed)
    results += _numeric_checks(NumericModel(ctrl, reg), "controller", points, rtol, seed + 1)
    return results, {"derive_s": t1 - t0, "check_s": time.perf_counter() - t1}
