"""Integrating a closed loop over its output grid with CVODES: segments, the method, the fallback.

A run is split only where its inputs jump (:func:`~auvrac.runtime.inputs.segments`);
each segment is one integrator call over its output times (CVODES
interpolates them, no restart), with the segment's parameters. White noise is
the exception: its piecewise-constant input jumps at every output time, and
CVODES restarts there.

The method (:data:`METHODS`) is one of two CVODES configurations:

- ``bdf``: BDF with Newton iterations on the state-only Jacobian ``jacF`` and a
  dense LU (LAPACK, no equilibration); robust when the loop is stiff (the
  robust term's boundary layer ||S|| ~ c(t)/beta_hat as c(t) -> 0);
- ``adams``: Adams-Moulton with functional iteration, no Jacobian at all;
  cheaper per step, and much cheaper where CVODES restarts often: every
  restart costs BDF a new Jacobian and factorisation. It runs at tolerances
  :data:`ADAMS_TOLERANCE_FACTOR` times the scenario's, which gives it BDF's
  global error at the scenario's (measured).

``auto`` (the default) takes BDF where the input is smooth (CVODES restarts
only at the few segment boundaries, and BDF's long steps win). Where the
input jumps at every output (white noise) it integrates the next
:data:`PROBE_OUTPUTS` outputs with both, keeps the one that did less work
(RHS evaluations plus :data:`JACOBIAN_WEIGHT` per Jacobian), and runs Adams
in windows of :data:`WINDOW` outputs, probing again when a window costs
more per output than BDF did; once BDF wins it stays. Adams runs under a step
budget per output interval (:data:`ADAMS_STEPS_PER_OUTPUT`): a stretch that
turns stiff exhausts it, and the run continues with BDF from the last output
reached. Both methods are error-controlled to the same tolerances; the
choice depends on step counts only, never on wall time, so a run is
reproducible. A scenario may fix the method (``[simulation] method``).
Measured in the README, "Speed".

With actuators (``[plant] actuators = true``) the allocation runs inside the
generated right-hand side (derive/actuators.py), so a run integrates as one
without them. Held commands (:meth:`ClosedLoop.hold`: software in the loop,
or a digital allocator at the output rate) are allocated at every output
time instead: the law's commanded force at t_k (the bundle's ``command``
function) goes to the exact allocation (:mod:`~auvrac.runtime.allocation`)
or to the commander, and the actuator commands and the saturation indicator
are held over (t_k, t_k+1]. The input then jumps at every output and is
constant in between, and each interval is integrated by an explicit
Dormand-Prince pair whose step size carries over from interval to interval
(:mod:`~auvrac.runtime.held_steps`; CVODES would start again at order 1 at
every output), falling back to BDF where the loop turns stiff, unless the
scenario fixes the method.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import casadi as ca
import numpy as np

from .closed_loop import ClosedLoop
from .evaluate import Bound
from .held_steps import STEPS_PER_INTERVAL, HeldStepper
from .inputs import Segment, noise_inputs, segments, time_grid
from .interrupt import InterruptFlag

__all__ = ["METHODS", "JACOBIAN_WEIGHT", "PROBE_OUTPUTS", "ADAMS_STEPS_PER_OUTPUT", "ADAMS_TOLERANCE_FACTOR",
           "REACHED_END", "Integration", "integrate", "tolerances", "work"]

#: The message of a run that reached its end time.
REACHED_END = "The run reached the end time."

#: The CVODES configurations a run chooses between (options besides the tolerances).
METHODS = {
    "bdf": {"linear_multistep_method": "bdf", "nonlinear_solver_iteration": "newton",
            "linear_solver": "lapacklu", "linear_solver_options": {"equilibration": False}},
    "adams": {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"},
}
#: Cost of one Jacobian evaluation with its factorisation, in RHS evaluations (measured on the
#: nps-auv2 closed loops: jacF 7.7 us + LU of the 38 x 38 iteration matrix ~5 us, RHS 1.6 us).
JACOBIAN_WEIGHT = 8.0
#: Outputs integrated with both methods to choose one.
PROBE_OUTPUTS = 20
#: Adams runs at the scenario's tolerances times this factor. Measured on Case I (white noise,
#: 10 s, against RK4 at 1/400 of the output step, converged to 6e-10): Adams-functional at the
#: requested rtol = atol = 1e-6 has 2.5-7 times BDF's global error (it errs 3.8e-4 rad/s in roll
#: rate where BDF errs 1.5e-4); at 1/30 of it, the same as BDF at the requested tolerance, for a
#: fifth of BDF's work. The user gets at least the accuracy asked for.
ADAMS_TOLERANCE_FACTOR = 1.0 / 30.0
#: Adams's step budget per output interval before the run falls back to BDF.
ADAMS_STEPS_PER_OUTPUT = 100
#: ``auto`` with white noise: Adams runs in windows of this many outputs, its work checked after each.
WINDOW = 100
#: Progress mode: the share of the run integrated first to estimate the rest's cost.
PROBE = 0.05
#: Progress mode: split the rest into calls when it would take longer than this, s.
LONG_RUN = 2.0

_STAT_KEYS = {"nsteps": "nsteps", "nfevals": "nfevals", "n_call_jacF": "njevals", "netfails": "netfails",
              "nniters": "nniters", "nncfails": "nncfails", "nlinsetups": "nlinsetups"}


def _integrator(loop: ClosedLoop, n_intervals: int, method: str) -> list:
    run = loop.scenario.simulation
    steps = run.max_num_steps if method == "bdf" else min(run.max_num_steps, ADAMS_STEPS_PER_OUTPUT)
    rtol, atol = tolerances(run.rtol, run.atol, method)
    key = ("integrator", method, n_intervals, run.output_step, rtol, atol, steps)
    if key not in loop.functions:
        local = np.arange(n_intervals + 1) * run.output_step
        F = ca.integrator("closed_loop", "cvodes", loop.bundle.function("dae"), 0.0, local,
                          {"abstol": atol, "reltol": rtol, "max_num_steps": steps,
                           "disable_internal_warnings": True, **METHODS[method]})
        loop.functions[key] = [Bound(F, ["xf"]), {}]
    return loop.functions[key]


def tolerances(rtol: float, atol: float, method: str) -> tuple[float, float]:
    """The tolerances ``method`` integrates with when the scenario asks for ``rtol``, ``atol``.

    Parameters
    ----------
    rtol, atol : float
        The scenario's.
    method : str
        ``bdf`` and ``dopri`` (as asked) or ``adams`` (times :data:`ADAMS_TOLERANCE_FACTOR`).
    """
    if method == "adams":
        return rtol * ADAMS_TOLERANCE_FACTOR, atol * ADAMS_TOLERANCE_FACTOR
    return rtol, atol


def _call_stats(entry: list) -> dict[str, int]:
    """The integrator's statistics of its last call.

    CVODES's counters are per call; CasADi's function-call counters (``n_call_*``)
    accumulate over the buffer's calls, so their differences are taken.
    """
    bound, seen = entry
    stats = bound.stats()
    out = {}
    for key, name in _STAT_KEYS.items():
        value = int(stats.get(key, 0) or 0)
        if key.startswith("n_call_"):
            value, seen[key] = value - seen.get(key, 0), value
        out[name] = value
    return out


def work(stats: dict[str, int]) -> float:
    """The work of an integration in RHS evaluations: RHS calls plus weighted Jacobians.

    Parameters
    ----------
    stats : dict[str, int]
    """
    return stats["nfevals"] + JACOBIAN_WEIGHT * stats["njevals"]


class Integration:
    """The state of one run's integration: the grid, the states reached, statistics, the outcome.

    Parameters
    ----------
    loop : ClosedLoop
    flag : InterruptFlag
        Set by Ctrl-C.

    Attributes
    ----------
    grid : ndarray
        Output times, s.
    U : ndarray (6, N)
        White noise per output interval (column k acts on (t_{k-1}, t_k]).
    X : ndarray (n_x, N)
        States at the outputs; NaN beyond ``reached``.
    reached : int
        Index of the last output reached.
    status, message : int, str
        0 and "The run reached the end time." unless it stopped early.
    method : str or None
        The method in use (None until chosen).
    choices : list of dict
        Each choice or switch of method: time, method, reason.
    """

    def __init__(self, loop: ClosedLoop, flag: InterruptFlag) -> None:
        self.loop = loop
        run = loop.scenario.simulation
        self.grid = time_grid(run.duration, run.output_step)
        self.U = noise_inputs(loop.scenario.disturbance, self.grid)
        self.X = np.full((loop.x0.size, self.grid.size), np.nan)
        self.X[:, 0] = loop.x0
        if loop.allocator is not None:
            u = loop.bundle.layout("u")
            noise, self.U = self.U, np.zeros((u.size, self.grid.size))
            self.U[u.slice("noise")] = noise
        self.stats = dict.fromkeys(_STAT_KEYS.values(), 0)
        self.reached = 0
        self.status, self.message = 0, REACHED_END
        self.flag = flag
        self.method = None if run.method == "auto" else run.method
        self._sticky_bdf = False
        self._auto: str | None = None
        self._bdf_rate = float("inf")
        self._held: HeldStepper | None = None
        self.choices: list[dict] = [] if self.method is None else [
            {"t": 0.0, "method": self.method, "reason": "set in the scenario"}]
        if loop.allocator is not None and not loop.held:
            self._start_actuators()

    def restart_leg(self, k: int) -> None:
        """A new guidance leg starts at output k: the ILOS integral restarts from 0 (derive/guidance.py)."""
        self.X[self.loop.bundle.layout("x").slice("guidance.e_int"), k] = 0.0

    def _start_actuators(self) -> None:
        """The actuators start at the first in-loop command (no start-up transient)."""
        seg = segments(self.loop.scenario, self.grid)[0]
        f = self.loop.bundle.function("outputs")
        out = f(t=0.0, x=self.X[:, 0], p=self.loop.p, s=self._segment(seg, 0), u=self.U[:, 0],
                p_true=self.loop.p_true)
        self.X[self.loop.bundle.layout("x").slice("thrust_lag"), 0] = np.asarray(out["command"]).ravel()

    def _segment(self, seg: Segment, k0: int) -> np.ndarray:
        """The segment parameters s for integrating from output k0 (time offset t_k0, gate there)."""
        t0 = self.grid[k0]
        return self.loop.segment_vector(t0, seg.gate + seg.gate_rate * (t0 - self.grid[seg.k0]), seg.gate_rate,
                                        seg.setpoint, seg.leg_block(t0))

    def parameters(self, seg: Segment, k0: int) -> np.ndarray:
        """The integrator's parameter [p; s] from output k0."""
        return np.concatenate([self.loop.p, self._segment(seg, k0)])

    def _attempt(self, seg: Segment, k0: int, k1: int, method: str) -> tuple[np.ndarray, int, dict, Exception | None]:
        """Integrate outputs k0 -> k1 with ``method``: (rows, rows completed, stats, error)."""
        entry = _integrator(self.loop, k1 - k0, method)
        F = entry[0]
        F.set("x0", self.X[:, k0])
        F.set("p", self.parameters(seg, k0))
        F.set("u", self.U[:, k0:k1 + 1])
        xf = F.res["xf"]                    # (k1 - k0 + 1, n_x), rows written as CVODES reaches them
        xf[:] = np.nan
        error = None
        try:
            F()
        except (RuntimeError, KeyboardInterrupt) as exc:
            error = exc
        stats = _call_stats(entry)
        if error is None:
            return xf, k1 - k0, stats, None
        done = np.flatnonzero(np.isnan(xf).all(axis=1))
        good = int(done[0]) - 1 if done.size else k1 - k0
        return xf, max(good, 0), stats, error

    def _add(self, stats: dict) -> None:
        for key, value in stats.items():
            self.stats[key] += value

    def _keep(self, xf: np.ndarray, k0: int, good: int) -> None:
        self.X[:, k0 + 1:k0 + good + 1] = xf[1:good + 1].T
        self.reached = k0 + good

    def _noisy(self, k0: int, k1: int) -> bool:
        """Whether the input jumps at the output times inside (k0, k1] (CVODES restarts there)."""
        U = self.U[:, k0 + 1:k1 + 1]
        return U.shape[1] > 1 and bool(np.any(U[:, 1:] != U[:, :-1]))

    def _note(self, k: int, method: str, reason: str) -> None:
        if not self.choices or self.choices[-1]["method"] != method or "probe" in reason:
            self.choices.append({"t": float(self.grid[k]), "method": method, "reason": reason})

    def _choose(self, seg: Segment, k0: int, k1: int) -> str:
        """Integrate the next outputs with both methods; keep the one that did less work.

        Returns the method chosen; sets the BDF rate (work per output) the Adams windows
        are compared with.
        """
        n = min(PROBE_OUTPUTS, k1 - k0)
        tried = {}
        for method in ("adams", "bdf"):
            xf, good, stats, error = self._attempt(seg, k0, k0 + n, method)
            self._add(stats)
            if isinstance(error, KeyboardInterrupt) or self.flag.set:
                raise KeyboardInterrupt
            tried[method] = (xf.copy(), good, stats, error)
        (xa, _, sa, ea), (xb, gb, sb, eb) = tried["adams"], tried["bdf"]
        pick = "adams" if ea is None and (eb is not None or work(sa) < work(sb)) else "bdf"
        self._bdf_rate = work(sb) / n
        self._note(k0, pick, f"probe over {n} outputs: adams {work(sa):.0f}" + (" (failed)" if ea else "")
                   + f", bdf {work(sb):.0f}" + (" (failed)" if eb else "") + " RHS evaluations")
        xf, good = (xa, n) if pick == "adams" else (xb, gb)
        self._keep(xf, k0, good)
        if pick == "bdf" and eb is not None:
            self._fail(eb)
        return pick

    def _run(self, seg: Segment, k0: int, k1: int, method: str) -> tuple[bool, dict]:
        """One attempt over k0 -> k1; (finished, stats). Stops the run on an interrupt or a BDF failure;
        an Adams call that exhausts its step budget returns unfinished (the caller switches to BDF)."""
        xf, good, stats, error = self._attempt(seg, k0, k1, method)
        self._add(stats)
        self._keep(xf, k0, good)
        if error is None:
            return True, stats
        if self.flag.set or isinstance(error, KeyboardInterrupt):
            self._interrupted()
        elif method == "bdf":
            self._fail(error)
        return False, stats

    def allocate(self, seg: Segment, k: int) -> None:
        """Allocate the law's command at output k; hold the result over (t_k, t_k+1]."""
        loop = self.loop
        if loop.commander is not None:   # software in the loop (runtime/sil.py): commands from elsewhere
            a = loop.commander(float(self.grid[k]), self.X[:, k])
        else:
            if "command" not in loop.functions:     # bound buffers: a call costs 1 us, not 170 us of conversions
                loop.functions["command"] = Bound(loop.bundle.function("command"), ["tau_cmd"])
            command = loop.functions["command"]
            # (u is an input of the function for the shared definitions; the command does not depend on it)
            for name, value in (("t", 0.0), ("x", self.X[:, k]), ("p", loop.p), ("s", self._segment(seg, k)),
                                ("u", self.U[:, k])):
                command.set(name, value)
            command()
            a = loop.allocator(command.res["tau_cmd"].copy())
        u, x = loop.bundle.layout("u"), loop.bundle.layout("x")
        cols = ([0] if k == 0 else []) + ([k + 1] if k + 1 < self.grid.size else [])
        for c in cols:
            self.U[u.slice("command"), c] = a.force
            self.U[u.slice("saturation"), c] = 0.0 if a.attainable else 1.0
        if k == 0:                      # the actuators start at the first command (no start-up transient)
            self.X[x.slice("thrust_lag"), 0] = a.force

    def _held_step(self, seg: Segment, k: int) -> bool:
        """Output k -> k + 1 by Dormand-Prince (:mod:`~auvrac.runtime.held_steps`); False if it needs BDF."""
        if self._held is None:
            run = self.loop.scenario.simulation
            self._held = HeldStepper(self.loop.bundle.function("dae"), *tolerances(run.rtol, run.atol, "dopri"))
        x, stats = self._held.interval(self.X[:, k], self.parameters(seg, k), self.U[:, k + 1],
                                       float(self.grid[k + 1] - self.grid[k]))
        self._add(stats)
        if x is None:
            return False
        self.X[:, k + 1] = x
        self.reached = k + 1
        return True

    def _call_actuated(self, seg: Segment, k0: int, k1: int) -> bool:
        method = self.method or "dopri"
        if not self.choices:
            self._note(k0, method, "held actuator commands: the input jumps at every output" +
                       (", and is constant over each interval" if method == "dopri" else ""))
        for k in range(k0, k1):
            if self.flag.set:
                return self._interrupted()
            self.allocate(seg, k)
            if method == "dopri":
                if self._held_step(seg, k):
                    continue
                self._note(k, "bdf", f"dopri exceeded {STEPS_PER_INTERVAL} steps in one output interval "
                           "(the loop turned stiff)")
                self.method = method = "bdf"
            finished, _ = self._run(seg, k, k + 1, method)
            if self.status:
                return False
            if not finished:                       # Adams (fixed by the scenario) ran out of steps
                self._note(self.reached, "bdf", f"adams exceeded {ADAMS_STEPS_PER_OUTPUT} steps in one "
                           "output interval (the loop turned stiff)")
                self.method = method = "bdf"
                finished, _ = self._run(seg, k, k + 1, method)
                if not finished:
                    return False
        return True

    def call(self, seg: Segment, k0: int, k1: int) -> bool:
        """Integrate outputs k0 -> k1 within a segment; False when the run must stop.

        On a failure or an interrupt the outputs the integrator completed before it
        are kept. ``auto``: BDF where the input is smooth; where it jumps at every
        output (white noise), the method that does less work on a probe, Adams in
        windows of :data:`WINDOW` outputs, probed again when its work per output
        exceeds BDF's. An Adams call that exhausts its step budget continues with BDF.
        With held actuator commands, interval by interval after the allocation (:meth:`allocate`).
        """
        if self.loop.held:
            return self._call_actuated(seg, k0, k1)
        k = k0
        while k < k1 and not self.status:
            if self.method is not None:            # fixed by the scenario, or BDF after a fallback
                method, end = self.method, k1
            elif self._sticky_bdf or not self._noisy(k, k1):
                self._note(k, "bdf", "chosen earlier in the run" if self._sticky_bdf else
                           "smooth input: CVODES restarts only at segment boundaries")
                method, end = "bdf", k1
            elif self._auto is None:               # white noise: probe
                self._auto = self._choose(seg, k, k1)
                self._sticky_bdf = self._auto == "bdf"
                k = self.reached
                continue
            else:
                method, end = "adams", min(k + WINDOW, k1)
            finished, stats = self._run(seg, k, end, method)
            if self.status:
                return False
            if not finished:                       # Adams ran out of its step budget: stiff
                self._note(self.reached, "bdf", f"adams exceeded {ADAMS_STEPS_PER_OUTPUT} steps in one "
                           "output interval (the loop turned stiff)")
                self._sticky_bdf = True
                if self.method is not None:
                    self.method = "bdf"
            elif method == "adams" and self.method is None and work(stats) / (end - k) > self._bdf_rate:
                self._auto = None                  # Adams got dearer than BDF was: probe again
            k = self.reached
        return not self.status

    def _interrupted(self) -> bool:
        self.stop(-2, f"Interrupted (Ctrl-C) at t = {self.grid[self.reached]:.6g} s; the results up to there "
                      "are kept.")
        return False

    def _fail(self, error: Exception) -> bool:
        lines = [s for s in str(error).splitlines() if s.strip()]
        self.stop(-1, f"CVODES failed after t = {self.grid[self.reached]:.6g} s (within the next "
                      f"{self.loop.scenario.simulation.output_step} s): {lines[-1] if lines else error}")
        return False

    def stop(self, status: int, message: str) -> None:
        """End the run with a status and its message."""
        self.status, self.message = status, message


def _pieces(k0: int, k1: int, parts: int) -> list[tuple[int, int]]:
    edges = np.unique(np.linspace(k0, k1, parts + 1).round().astype(int))
    return list(zip(edges[:-1], edges[1:], strict=True))


def integrate(run: Integration, progress: Callable[[float, float], None] | None = None) -> None:
    """Integrate a run segment by segment (in pieces in progress mode), until its end or a stop.

    Parameters
    ----------
    run : Integration
    progress : callable, optional
        ``progress(t_reached, t_end)``, s. With it, a run that would take more than
        :data:`LONG_RUN` s is split into calls of about :data:`PROBE` of the run each.
    """
    scenario = run.loop.scenario
    t_end = float(run.grid[-1])
    segs = segments(scenario, run.grid)
    n = run.grid.size - 1
    parts_per_segment = max(1, scenario.simulation.chunks)
    starts = {id(seg): seg.k0 for seg in segs}
    if progress is not None:
        # Progress mode: integrate the first few percent, then split the rest if it would be long.
        probe = max(1, int(round(PROBE * n)))
        first = segs[0]
        if probe < first.k1 - first.k0:
            started = time.perf_counter()
            if not run.call(first, first.k0, first.k0 + probe):
                return
            progress(float(run.grid[run.reached]), t_end)
            projected = (time.perf_counter() - started) * n / probe
            starts[id(first)] = first.k0 + probe
            if projected > LONG_RUN:
                parts_per_segment = max(parts_per_segment, int(np.ceil(1 / PROBE)))
    for previous, seg in zip([None, *segs[:-1]], segs, strict=True):
        k_start = starts[id(seg)]
        if previous is not None and seg.leg is not None and seg.leg is not previous.leg:
            run.restart_leg(seg.k0)
        parts = parts_per_segment
        if progress is not None:
            parts = max(1, int(round(parts_per_segment * (seg.k1 - k_start) / n)))
        for k0, k1 in _pieces(k_start, seg.k1, parts):
            if run.flag.set:
                run._interrupted()
                return
            if not run.call(seg, k0, k1):
                return
            if progress is not None:
                progress(float(run.grid[run.reached]), t_end)
