"""Closed-loop simulation with CasADi's CVODES over the output grid.

The run is split into a few integrator calls (``simulation.chunks``), each
over many output points in one call: no Python loop per step. One
integrator object serves every chunk (the closed loop's ``t_offset``
parameter shifts its clock). Between calls the run is checked: a
non-finite state or |pitch| beyond the limit ends it with a status, keeping
what was computed; an integrator failure is located to the output interval
where it happened.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import casadi as ca
import numpy as np

from auvrac import __version__

from .closed_loop import ClosedLoop, build_closed_loop
from .inputs import disturbance_inputs, setpoint_inputs, time_grid
from .result import Result
from .scenario import Scenario

__all__ = ["simulate", "INTEGRATOR_OPTIONS", "post_process"]

#: CVODES options besides the tolerances. Measured on the nps-auv2 Remark 5 closed loop
#: (100 s, rtol 1e-6, one call): dense LU 26.9 ms, csparse 34.5 ms, qr 31.6 ms.
INTEGRATOR_OPTIONS = {"linear_solver": "lapacklu"}
_STAT_KEYS = {"nsteps": "nsteps", "nfevals": "nfevals", "n_call_jacF": "njevals", "netfails": "netfails",
              "nniters": "nniters", "nncfails": "nncfails", "nlinsetups": "nlinsetups"}


def _integrator(loop: ClosedLoop, n_intervals: int, dt: float) -> ca.Function:
    run = loop.scenario.run
    key = ("integrator", n_intervals, dt, run.rtol, run.atol, run.max_num_steps)
    cache = loop.functions
    if key not in cache:
        local = np.arange(n_intervals + 1) * dt
        cache[key] = ca.integrator(
            "closed_loop", "cvodes", loop.loop.functions[f"{loop.loop.manifest['bundle']}_dae"], 0.0,
            local, {"abstol": run.atol, "reltol": run.rtol, "max_num_steps": run.max_num_steps,
                    **INTEGRATOR_OPTIONS})
    return cache[key]


def simulate(scenario: Scenario, cache: str | os.PathLike | None = None,
             progress: Callable[[float, float], None] | None = None,
             closed_loop: ClosedLoop | None = None) -> Result:
    """Simulate a scenario's closed loop.

    Parameters
    ----------
    scenario : Scenario
    cache : path, optional
        Cache of compiled libraries.
    progress : callable, optional
        ``progress(t_reached, t_end)``, called after each integrator call.
    closed_loop : ClosedLoop, optional
        Reuse an assembled closed loop (e.g. for repeated runs).

    Returns
    -------
    Result
        ``status`` 0 when the end was reached; otherwise the run stopped
        early and ``failure`` holds the time and state (see
        :data:`~auvrac.runtime.result.STATUS`).

    Raises
    ------
    StaleCodeError
        If the compiled code for the scenario's vehicle and law is missing or stale.
    """
    wall = time.perf_counter()
    loop = closed_loop or build_closed_loop(scenario, cache)
    run = scenario.run
    grid = time_grid(run.duration, run.output_step)
    U = np.vstack([disturbance_inputs(scenario.disturbance, grid),
                   setpoint_inputs(scenario.reference, grid)])
    n = grid.size - 1
    per_chunk = int(np.ceil(n / run.chunks))
    X = np.empty((loop.x0.size, grid.size))
    X[:, 0] = loop.x0
    stats = dict.fromkeys(_STAT_KEYS.values(), 0)
    status, message, failure, reached = 0, "The run reached the end time.", None, 0
    p = loop.p.copy()
    k0 = 0
    while k0 < n and status == 0:
        length = min(per_chunk, n - k0)
        p[loop.t_offset_index] = grid[k0]
        F = _integrator(loop, length, run.output_step)
        try:
            out = np.array(F(x0=X[:, k0], p=p, u=U[:, k0:k0 + length + 1])["xf"])
            _add_stats(stats, F.stats())
        except RuntimeError as exc:
            good, text = _locate_failure(loop, X, U, p, grid, k0, length, stats)
            reached = k0 + good
            status, message = -1, (f"CVODES failed after t = {grid[reached]:.6g} s (within the next "
                                   f"{run.output_step} s): {text or str(exc).splitlines()[-1]}")
            failure = {"t": float(grid[reached]), "state": X[:, reached].tolist()}
            break
        X[:, k0 + 1:k0 + length + 1] = out[:, 1:]
        chunk = X[:, k0:k0 + length + 1]
        bad = np.flatnonzero(~np.all(np.isfinite(chunk), axis=0))
        over = np.flatnonzero(np.abs(chunk[4]) > run.pitch_limit)
        if bad.size and (not over.size or bad[0] <= over[0]):
            reached = k0 + bad[0] - 1
            status = 2
            message = f"The state became non-finite after t = {grid[reached]:.6g} s."
        elif over.size:
            reached = k0 + over[0]
            status = 1
            message = (f"|pitch| reached {np.rad2deg(abs(X[4, reached])):.1f} deg at "
                       f"t = {grid[reached]:.6g} s, beyond the limit of "
                       f"{np.rad2deg(run.pitch_limit):.1f} deg (T_zyx is singular at 90 deg).")
        else:
            reached = k0 + length
        if status:
            failure = {"t": float(grid[reached]), "state": X[:, reached].tolist()}
        k0 += length
        if progress is not None:
            progress(float(grid[reached]), float(grid[-1]))
    keep = reached + 1
    result_t, result_x, result_u = grid[:keep], X[:, :keep], U[:, :keep]
    signals, extra = post_process(loop, result_t, result_x, result_u)
    metadata = {
        "scenario": {"name": scenario.name, "path": scenario.path, "description": scenario.description,
                     "document": scenario.document},
        "vehicle": {"name": loop.vehicle.name, "path": loop.vehicle.path, "source": loop.vehicle.source},
        "versions": {"auvrac": __version__, "casadi": ca.__version__, "numpy": np.__version__},
        "code": {b.manifest["bundle"]: {"hash": b.manifest["hash"], "compiled": b.compiled}
                 for b in (loop.model, loop.loop)},
        "integrator": {"solver": "cvodes", "rtol": run.rtol, "atol": run.atol,
                       "max_num_steps": run.max_num_steps, **INTEGRATOR_OPTIONS},
        "adapted": loop.adapted, **extra,
    }
    stats["wall_time"] = time.perf_counter() - wall
    return Result(result_t, result_x, status, message, signals, stats, metadata, loop.state_names(),
                  failure)


def _add_stats(total: dict, stats: dict) -> None:
    for key, name in _STAT_KEYS.items():
        total[name] += int(stats.get(key, 0) or 0)


def _locate_failure(loop, X, U, p, grid, k0, length, stats) -> tuple[int, str]:
    """Integrate a failed chunk one output interval at a time; return the good intervals."""
    F1 = _integrator(loop, 1, loop.scenario.run.output_step)
    for j in range(length):
        p[loop.t_offset_index] = grid[k0 + j]
        try:
            out = np.array(F1(x0=X[:, k0 + j], p=p, u=U[:, k0 + j:k0 + j + 2])["xf"])
        except RuntimeError as exc:
            lines = [s for s in str(exc).splitlines() if s.strip()]
            return j, lines[-1] if lines else ""
        _add_stats(stats, F1.stats())
        if not np.all(np.isfinite(out[:, 1])):
            return j, "non-finite state"
        X[:, k0 + j + 1] = out[:, 1]
    return length, ""


def post_process(loop: ClosedLoop, t: np.ndarray, x: np.ndarray, u: np.ndarray
                 ) -> tuple[dict[str, np.ndarray], dict]:
    """Named signals from the state, and the true alpha, beta and V (paper eq. 11, 24).

    alpha = max(max ||M_eta - M0||, max ||d/dt M_eta||) and beta = max ||Delta||
    are measured over the run (their definitions after eq. 4 and 21); V uses
    them with the true Theta_p.

    Parameters
    ----------
    loop : ClosedLoop
    t : ndarray (N,)
        output times, s
    x : ndarray (n_x, N)
        states
    u : ndarray (12, N)
        inputs per interval
    """
    N = t.size
    bundle = loop.loop.manifest["bundle"]
    outputs = loop.loop.functions[f"{bundle}_outputs"]
    key = ("outputs", N)
    if key not in loop.functions:
        # p and p_out are the same at every output time: not repeated in the map.
        loop.functions[key] = outputs.map(N, [False, False, True, False, True], [False] * outputs.n_out())
    f = loop.functions[key]
    u_at = u.copy()
    if N > 1:
        u_at[:, 0] = u[:, 1]
    P = loop.p.copy()
    P[loop.t_offset_index] = 0.0
    names = [outputs.name_out(i) for i in range(outputs.n_out())]
    outs = f(t[None, :], x, P, u_at, loop.p_out)
    raw = dict(zip(names, (np.array(o) for o in outs), strict=True))
    p = loop.theta_true.size
    M_eta = raw["M_eta"].reshape(6, N, 6).transpose(1, 0, 2)
    zeta = raw["zeta"].reshape(6, N, p).transpose(1, 0, 2)
    # Spectral norms of symmetric matrices: largest |eigenvalue|, batched.
    alpha1 = float(np.abs(np.linalg.eigvalsh(M_eta - loop.M0)).max()) if N else 0.0
    M_dot = np.gradient(M_eta, t, axis=0) if N > 2 else np.zeros_like(M_eta)
    alpha2 = float(np.abs(np.linalg.eigvalsh((M_dot + M_dot.transpose(0, 2, 1)) / 2)).max()) if N else 0.0
    alpha = max(alpha1, alpha2)
    Delta = raw["Delta"]
    beta = float(np.max(np.linalg.norm(Delta, axis=0))) if N else 0.0
    ctl = loop.scenario.controller
    e, S = raw["e"], raw["S"]
    theta_hat = x[12:12 + p]
    alpha_hat, beta_hat = x[12 + p], x[13 + p]
    theta_err = loop.theta_true[:, None] - theta_hat
    Gamma_inv = np.linalg.inv(loop.Gamma)
    V = (np.einsum("in,ij,jn->n", e, loop.K, e) + 0.5 * np.einsum("ni,nij,nj->n", S.T, M_eta, S.T)
         + (alpha - alpha_hat) ** 2 / (2 * ctl.gamma_alpha)
         + 0.5 * np.einsum("in,ij,jn->n", theta_err, Gamma_inv, theta_err))
    if ctl.law != "theorem1":
        V = V + (beta - beta_hat) ** 2 / (2 * ctl.gamma_beta)
    signals = {
        "eta": x[:6], "nu": x[6:12], "eta_des": x[14 + p:20 + p], "eta_des_dot": x[20 + p:26 + p],
        "eta_des_ddot": x[26 + p:32 + p], "theta_hat": theta_hat, "alpha_hat": alpha_hat,
        "beta_hat": beta_hat, "theta_true": loop.theta_true, "theta_nominal": loop.theta_nominal,
        "tau": raw["tau"], "tau_eta": raw["tau_eta"], "d": u_at[:6], "setpoint": u_at[6:],
        "e": e, "e_dot": raw["e_dot"], "S": S, "S_r": raw["S_r"], "Delta": Delta, "V": V,
        "zeta": zeta, "M_eta": M_eta, "eta_dd": raw["eta_dd"],
    }
    extra = {"alpha_true": {"alpha": alpha, "alpha1": alpha1, "alpha2": alpha2},
             "beta_true": beta}
    return signals, extra
