"""Closed-loop simulation with CasADi's CVODES, segment by segment, dense output.

A run is split only where its inputs jump (:func:`~auvrac.runtime.inputs.segments`);
each segment is one integrator call over its output times (CVODES
interpolates them, no restart), with the segment's parameters. CVODES gets
the Jacobian with respect to the state alone (``jacF`` of the generated
code). The outputs are computed in one batched call per group of signals.

Every output is checked, whatever path the run took: a non-finite value,
|pitch| beyond the limit, an attitude error beyond 180 deg, or a force,
moment or velocity beyond a physical sanity bound for the vehicle ends the
run at the first output past the limit, with that status; nothing past it is
kept. With actuators, ``command`` (the allocated commands), ``saturated``
(per actuator, 1 at a limit), ``attainable`` (1 where the allocation met
the command) and ``allocation_residual`` join the signals. An integrator
failure is located to the output interval where it happened; Ctrl-C ends the
run at the last output reached, marked interrupted.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable

import casadi as ca
import numpy as np

from auvrac import __version__

from .closed_loop import ClosedLoop, build_closed_loop, guard_limits
from .evaluate import BatchEvaluator
from .held_steps import OPTIONS as HELD_OPTIONS
from .inputs import segments
from .integration import METHODS, Integration, integrate, tolerances
from .interrupt import interruptible
from .norms import largest_spectral_norm
from .result import Result
from .scenario import Scenario

__all__ = ["simulate"]


def _segment_matrix(loop: ClosedLoop, grid: np.ndarray, keep: int) -> np.ndarray:
    """Segment parameters in force at each output time (right-continuous, the last at the end).

    The outputs are evaluated at the run's time itself, so the time offset is 0.
    """
    segs = segments(loop.scenario, grid)
    S = np.empty((loop.bundle.layout("s").size, keep))
    for seg in segs:
        hi = min(seg.k1 + (1 if seg is segs[-1] else 0), keep)
        if hi <= seg.k0:
            continue
        # The generated gate is gate0 + gate_rate * t_int, and here t_int is the run's time t (offset
        # 0): gate0 = gate(t_k0) - gate_rate * t_k0 makes it gate(t_k0) + gate_rate (t - t_k0).
        S[:, seg.k0:hi] = loop.segment_vector(0.0, seg.gate - seg.gate_rate * grid[seg.k0], seg.gate_rate,
                                              seg.setpoint, seg.leg_block(0.0))[:, None]
    return S


def _noise_at_outputs(U: np.ndarray, keep: int) -> tuple[np.ndarray, np.ndarray]:
    """The noise in force just after each output time (just before, at the last one), and just before.

    Column k of U acts on (t_{k-1}, t_k]: just before t_k that is U[:, k], just after U[:, k + 1].
    """
    left = U[:, :keep].copy()
    right = np.empty_like(left)
    right[:, :keep - 1] = U[:, 1:keep]
    right[:, keep - 1] = U[:, keep - 1]
    return right, left


def _evaluate(loop: ClosedLoop, name: str, t: np.ndarray, X: np.ndarray, S: np.ndarray, U: np.ndarray,
              p_true: np.ndarray, wanted: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """One batched call of a generated function of the loop at every output time."""
    N = t.size
    key = ("map", name, N, wanted)
    if key not in loop.functions:
        # p and p_true are the same at every output time; s, u, x and t are not.
        bundle = loop.bundle
        source = str(bundle.library) if bundle.compiled else None  # the library's name carries its hash
        loop.functions[key] = BatchEvaluator(bundle.function(name), N, {"p", "p_true"},
                                             list(wanted) if wanted is not None else None, source)
    return loop.functions[key](t=t, x=X, p=loop.p, s=S, u=U, p_true=p_true)


#: Above this optimality residual (scaled units) at an output, the in-loop allocation did not reach its
#: solution in its passes (derive/active_set.py): the run warns.
ALLOCATION_RESIDUAL = 1e-6


def _allocation_residual(signals: dict) -> float:
    """The largest optimality residual of the in-loop allocation over the outputs; warns past the bound."""
    r = signals.get("allocation_residual")
    worst = float(np.nanmax(r)) if r is not None and r.size else 0.0
    if worst > ALLOCATION_RESIDUAL:
        warnings.warn(f"the in-loop thrust allocation did not converge at some outputs (optimality residual "
                      f"{worst:.2g} > {ALLOCATION_RESIDUAL:g}, scaled units): the thrust there is feasible but "
                      "not the closest to the command; report the vehicle's thruster layout", RuntimeWarning,
                      stacklevel=3)
    return worst


_AXES = ("x (surge)", "y (sway)", "z (heave)", "roll", "pitch", "yaw")
_FORCE_AXES = ("X (surge)", "Y (sway)", "Z (heave)", "K (roll)", "M (pitch)", "N (yaw)")


def _largest(v: np.ndarray, k: int, names: tuple, offset: int, unit: str) -> str:
    """The component of v[:, k] of largest magnitude, named: ``"N (yaw) = -1.01e+06 N m"``."""
    col = np.nan_to_num(v[:, k], nan=np.inf)
    i = int(np.argmax(np.abs(col)))
    return f"{names[offset + i]} = {v[i, k]:.3g} {unit}"


def _guard(loop: ClosedLoop, X: np.ndarray, signals: dict, keep: int) -> tuple[int, int, str]:
    """The first output index past a limit, its status and a message naming the axis (keep, 0, '' if none)."""
    layout = loop.bundle.layout("x")
    eta, nu = layout.get(X, "eta"), layout.get(X, "nu")
    g = guard_limits(loop.scenario, loop.vehicle)
    tau, e = signals.get("tau_cmd", signals["tau"]), signals["e"]   # the law's force, before any limits
    with np.errstate(over="ignore", invalid="ignore"):  # norms of 1e300 overflow to inf: past the bound
        norms = {k: np.linalg.norm(v, axis=0) for k, v in (("force", tau[:3]), ("moment", tau[3:]),
                                                           ("speed", nu[:3]), ("rate", nu[3:]))}
    bad_state = ~np.all(np.isfinite(X), axis=0) | ~np.all(np.isfinite(tau), axis=0)
    checks = [
        (2, bad_state, lambda k: "the state became non-finite" + (
            f" ({', '.join(n for n, v in zip(_AXES, X[:6, k], strict=True) if not np.isfinite(v))} first)"
            if not np.all(np.isfinite(X[:6, k])) else "")),
        (1, np.abs(eta[4]) > g["pitch"], lambda k: f"|pitch| passed the limit of {np.rad2deg(g['pitch']):.1f} deg "
                                                   f"({np.rad2deg(eta[4, k]):.1f} deg; T_zyx is singular at 90 deg)"),
        (3, np.any(np.abs(e[3:]) > g["attitude_error"], axis=0),
         lambda k: f"the {_largest(np.rad2deg(e[3:]), k, _AXES, 3, 'deg')} error passed 180 deg (the vehicle "
                   "turned over or spun away from its reference)"),
        (4, norms["force"] > g["force"], lambda k: f"the control force passed {g['force']:.3g} N (1000 times the "
                                                   f"weight): {_largest(tau[:3], k, _FORCE_AXES, 0, 'N')}"),
        (4, norms["moment"] > g["moment"], lambda k: f"the control moment passed {g['moment']:.3g} N m: "
                                                     f"{_largest(tau[3:], k, _FORCE_AXES, 3, 'N m')}"),
        (4, (norms["speed"] > g["speed"]) | (norms["rate"] > g["rate"]),
         lambda k: f"a velocity passed {g['speed']:g} m/s or {g['rate']:g} rad/s: "
                   f"{_largest(nu[:3], k, ('u', 'v', 'w'), 0, 'm/s')}, "
                   f"{_largest(nu[3:], k, ('p', 'q', 'r'), 0, 'rad/s')}"),
    ]
    first, status, describe = keep, 0, None
    for code, bad, text in checks:
        hits = np.flatnonzero(bad[:keep])
        if hits.size and hits[0] < first:
            first, status, describe = int(hits[0]), code, text
    return first, status, describe(first) if describe is not None else ""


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
        ``progress(t_reached, t_end)`` (s), called after each integrator call. With it,
        a run that would take more than a few seconds is split into more calls so that
        progress shows (the results agree with an unsplit run to the integration tolerance).
    closed_loop : ClosedLoop, optional
        Reuse an assembled closed loop (e.g. for repeated runs).

    Returns
    -------
    Result
        ``status`` 0 when the end was reached; otherwise the run stopped early
        and ``failure`` holds the time, state and status (see
        :data:`~auvrac.runtime.result.STATUS`).

    Raises
    ------
    StaleCodeError
        If the compiled code for the scenario's vehicle and law is missing or stale.
    """
    wall = time.perf_counter()
    loop = closed_loop or build_closed_loop(scenario, cache)
    if closed_loop is not None and closed_loop.scenario is not scenario:
        loop = ClosedLoop(**{**closed_loop.__dict__, "scenario": scenario})
    with interruptible() as flag:
        run = Integration(loop, flag)
        try:
            integrate(run, progress)
        except KeyboardInterrupt:
            run.stop(-2, f"Interrupted (Ctrl-C) at t = {run.grid[run.reached]:.6g} s; the results up to there "
                         "are kept.")
    keep = run.reached + 1
    if loop.held:                          # the held allocation at the last output, for the record
        last = next(seg for seg in segments(scenario, run.grid) if seg.k0 <= run.reached <= seg.k1)
        run.allocate(last, run.reached)
    t, X = run.grid[:keep], run.X[:, :keep]
    S = _segment_matrix(loop, run.grid, keep)
    U, U_left = _noise_at_outputs(run.U, keep)
    signals = _evaluate(loop, "outputs", t, X, S, U, loop.p_true)
    for name in ("attainable", "allocation_residual"):     # one number per output, like the scalar states
        if name in signals:
            signals[name] = signals[name].reshape(-1)
    first, code, text = _guard(loop, X, signals, keep)
    if code:
        keep = first + 1
        run.status, run.message = code, f"Stopped at t = {t[first]:.6g} s: {text}."
        t, X, S, U, U_left = t[:keep], X[:, :keep], S[:, :keep], U[:, :keep], U_left[:, :keep]
        signals = {k: v[..., :keep] if v.ndim <= 2 else v[:keep] for k, v in signals.items()}
    failure = None if run.status == 0 else {"t": float(t[-1]), "state": X[:, -1].tolist(),
                                            "status": run.status}
    layout = loop.bundle.layout("x")
    for block in layout.names:
        signals[block] = layout.get(X, block)
    signals["theta_true"], signals["theta_nominal"] = loop.theta_true, loop.theta_nominal
    metadata = {
        "scenario": {"name": scenario.name, "path": scenario.path, "description": scenario.description,
                     "document": scenario.document},
        "vehicle": {"name": loop.vehicle.name, "path": loop.vehicle.path, "source": loop.vehicle.source},
        "versions": {"auvrac": __version__, "casadi": ca.__version__, "numpy": np.__version__},
        "code": {b.manifest["bundle"]: {"hash": b.manifest["hash"], "compiled": b.compiled}
                 for b in (loop.model, loop.bundle)},
        "integrator": _integrator_metadata(scenario, run),
        "adapted": loop.adapted, "law": loop.law,
    }
    if loop.allocator is not None:      # the limits that ``thrust`` and ``command`` respect, N (N m per axis)
        metadata["actuators"] = {"forward": loop.allocator.hi.tolist(), "reverse": (-loop.allocator.lo).tolist(),
                                 "allocation": "held" if loop.held else "in-loop",
                                 "max_residual": _allocation_residual(signals)}
    stats = {**run.stats, "wall_time": time.perf_counter() - wall}
    result = Result(t, X, run.status, run.message, signals, stats, metadata, loop.state_names(), failure)
    _attach_lazy(result, loop, S, U, U_left)
    return result


def _integrator_metadata(scenario: Scenario, run: Integration) -> dict:
    """What a result records of its integration: tolerances, the methods chosen and their options."""
    sim = scenario.simulation
    options = {m: {**(METHODS[m] if m in METHODS else HELD_OPTIONS), "reltol_abstol": tolerances(sim.rtol, sim.atol, m)}
               for m in sorted({c["method"] for c in run.choices})}
    solver = "cvodes" if set(options) & set(METHODS) or not options else HELD_OPTIONS["solver"]
    return {"solver": solver, "rtol": sim.rtol, "atol": sim.atol, "max_num_steps": sim.max_num_steps,
            "method": run.method, "choices": run.choices, "options": options}


DIAGNOSTICS = ("eta_dd", "nu_dot", "M_eta", "M_eta_dot", "Delta", "zeta")
LYAPUNOV = ("V", "bound", "dissipation", "supply", "extra", "bound_left")


def _attach_lazy(result: Result, loop: ClosedLoop, S: np.ndarray, U: np.ndarray, U_left: np.ndarray) -> None:
    """Register the diagnostic and Lyapunov groups, computed when first read."""
    def diagnostics(r: Result) -> dict:
        out = _evaluate(loop, "diagnostics", r.t, r.y, S, U, loop.p_true)
        out.update(_bounds(loop, r.t, out))
        r.metadata["alpha_true"] = {k: out.pop(k) for k in ("alpha", "alpha1", "alpha2")}
        r.metadata["beta_true"] = out.pop("beta")
        return out

    def lyapunov(r: Result) -> dict:
        r["M_eta"]  # measures alpha and beta
        p_true = loop.with_p_true(r.metadata["alpha_true"]["alpha"], r.metadata["beta_true"])
        out = _evaluate(loop, "lyapunov", r.t, r.y, S, U, p_true)
        out = {k: v.ravel() for k, v in out.items()}
        # With white noise the input jumps at every output time: the bound just before
        # each output (its left limit) completes the trapezoid of each interval.
        if np.any(U_left != U):
            out["bound_left"] = _evaluate(loop, "lyapunov", r.t, r.y, S, U_left, p_true, ("bound",))["bound"].ravel()
        else:
            out["bound_left"] = out["bound"]
        return out

    for name in DIAGNOSTICS:
        result.lazy[name] = diagnostics
    for name in LYAPUNOV:
        result.lazy[name] = lyapunov


def _bounds(loop: ClosedLoop, t: np.ndarray, out: dict) -> dict:
    """alpha1 = max ||M_eta - M0||, alpha2 = max ||dM_eta/dt||, beta = max ||Delta|| over the run.

    Their definitions after paper eq. 4 and 21, measured (spectral norms of
    symmetric matrices: largest |eigenvalue|).
    """
    if t.size == 0:
        return {"alpha": 0.0, "alpha1": 0.0, "alpha2": 0.0, "beta": 0.0}
    M_eta, M_dot = out["M_eta"], out["M_eta_dot"]
    alpha1 = largest_spectral_norm(M_eta - loop.M0)
    alpha2 = largest_spectral_norm((M_dot + M_dot.transpose(0, 2, 1)) / 2)
    beta = float(np.max(np.linalg.norm(out["Delta"], axis=0)))
    return {"alpha": max(alpha1, alpha2), "alpha1": alpha1, "alpha2": alpha2, "beta": beta}
