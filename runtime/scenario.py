"""Scenario files (TOML): plant, controller and gains, uncertainty, disturbance, reference, run.

Angles are given in degrees in keys ending in ``_deg``; everything else is
SI. Unknown keys and out-of-range values are errors naming the key
(:class:`~auvrac.core.errors.ScenarioError`). The format reference is
``docs/formats.md``; the laws and their gains come from :mod:`auvrac.core.laws`.
"""

from __future__ import annotations

import importlib.resources
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from auvrac.core.errors import ScenarioError
from auvrac.core.laws import GAINS, LAWS, law_info
from auvrac.core.strict_toml import TableReader, load_toml

from .sensors import NO_SENSORS, Sensors, read_sensors

__all__ = ["ScenarioError", "Scenario", "ControllerSettings", "Uncertainty", "Disturbance", "Reference",
           "Sine", "RunSettings", "load_scenario", "parse_scenario", "scenario_path", "shipped_scenarios", "AXES",
           "MAX_OUTPUT_POINTS", "MIN_RTOL"]

#: Axis names of eta, in order.
AXES = ("x", "y", "z", "roll", "pitch", "yaw")
#: Most output points a run may have: each costs ~2 kB of results (state, forces, M_eta ...).
MAX_OUTPUT_POINTS = 500_000
#: Tightest relative tolerance accepted: CVODES cannot do better than ~100 machine epsilons.
MIN_RTOL = 1e-13
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
#: Where a run allocates its actuator commands (Scenario.allocation).
ALLOCATIONS = ("in-loop", "held")


@dataclass(frozen=True)
class ControllerSettings:
    """Law and gains (see docs/formats.md for units).

    Attributes
    ----------
    law : str
        A registered law (:mod:`auvrac.core.laws`).
    K : ndarray (6, 6)
        Symmetric positive definite.
    Gamma_diag : tuple of float
        Diagonal of Gamma (scalar repeated or one per adapted parameter).
    gamma_alpha, gamma_beta, rho, delta, sigma, c_min, epsilon, dead_zone_width, projection_width : float
        The gains of :data:`auvrac.core.laws.GAINS`; those the law does not use are 1.
    projection_radius : float
        Half-widths of the projection box, as a fraction of each nominal |Theta_i|
        (laws with projection; the box is centred on the nominal values).
    g_eta_in_H0 : bool
    theta_hat0 : str or tuple of float
        ``"nominal"`` (the controller model's values) or explicit values.
    alpha_hat0, beta_hat0 : float
    M0_attitude : ndarray (3,)
        Attitude (rad) at which M0 = M_eta of the nominal model.
    lqr_Q, lqr_R : tuple of float or None
        LQR weights (the ``lqr`` baseline only): diagonal of Q on [eta - eta_sp; nu]
        (1/m^2, 1/rad^2, s^2/m^2, s^2/rad^2) and of R on the earth-frame force
        (1/N^2, 1/(N m)^2).
    """

    law: str
    K: np.ndarray
    Gamma_diag: tuple[float, ...]
    gamma_alpha: float
    gamma_beta: float
    rho: float
    delta: float
    sigma: float
    c_min: float
    epsilon: float
    dead_zone_width: float
    projection_width: float
    g_eta_in_H0: bool
    theta_hat0: str | tuple[float, ...]
    alpha_hat0: float
    beta_hat0: float
    M0_attitude: np.ndarray
    projection_radius: float = 1.0
    lqr_Q: tuple[float, ...] | None = None
    lqr_R: tuple[float, ...] | None = None

    def gains(self) -> dict[str, float]:
        """The scalar gains by their registry keys."""
        return {g.key: float(getattr(self, g.key)) for g in GAINS}


@dataclass(frozen=True)
class Uncertainty:
    """How the plant differs from the controller's nominal model.

    Attributes
    ----------
    scale : dict of str to float
        Per-coefficient scale factors of the plant's values.
    inertia : float
        Size of the unstructured inertia perturbation: M_plant = M^1/2 (I + E) M^1/2
        with E symmetric, ||E||_2 = inertia (< 1 keeps M_plant > 0).
    inertia_seed : int
    """

    scale: dict[str, float]
    inertia: float
    inertia_seed: int


@dataclass(frozen=True)
class Disturbance:
    """Earth-frame disturbance d_eta and current.

    Attributes
    ----------
    noise_intensity : ndarray (6,)
        Two-sided intensity q of zero-mean white noise per axis (N^2 s, N^2 m^2 s):
        each output interval's sample has variance q / output_step.
    noise_seed : int
    noise_onset : float
        s, on the output grid.
    bias, amplitude : ndarray (6,)
        d = g(t) (bias + amplitude sin(omega t + phase)), N and N m.
    omega : float
        rad/s.
    phase : ndarray (6,)
        rad.
    onset : float
        s; the gate g rises from 0 to 1 there (on the output grid).
    ramp : float
        s; the gate's rise time (0: a step); onset + ramp is on the grid.
    current : ndarray (3,)
        Mean irrotational current, NED, m/s.
    current_amplitude : ndarray (3,)
        Amplitude of its slow variation v0 + a sin(omega_c t), NED, m/s.
    current_omega : float
        rad/s.
    """

    noise_intensity: np.ndarray
    noise_seed: int
    noise_onset: float
    bias: np.ndarray
    amplitude: np.ndarray
    omega: float
    onset: float
    current: np.ndarray
    phase: np.ndarray = field(default_factory=lambda: np.zeros(6))
    ramp: float = 0.0
    current_amplitude: np.ndarray = field(default_factory=lambda: np.zeros(3))
    current_omega: float = 0.0

    def has_periodic(self) -> bool:
        """Whether the biased periodic part is non-zero."""
        return bool(np.any(self.bias != 0) or np.any(self.amplitude != 0))


@dataclass(frozen=True)
class Sine:
    """One component of the multi-sine reference.

    Attributes
    ----------
    axis : int
        0..5 for x, y, z, roll, pitch, yaw.
    amplitude : float
        m or rad.
    frequency : float
        rad/s.
    phase : float
        rad.
    """

    axis: int
    amplitude: float
    frequency: float
    phase: float


@dataclass(frozen=True)
class Reference:
    """Set-points through a third-order reference filter, plus a multi-sine.

    Attributes
    ----------
    omega, zeta : ndarray (6,)
        Bandwidth (rad/s) and damping ratio per axis.
    times : ndarray (k,)
        Set-point switching times, s (on the output grid).
    setpoints : ndarray (k, 6)
        eta set-points (m, rad).
    sines : tuple of Sine
        Multi-sine components added to the filtered set-point.
    """

    omega: np.ndarray
    zeta: np.ndarray
    times: np.ndarray
    setpoints: np.ndarray
    sines: tuple[Sine, ...] = ()


@dataclass(frozen=True)
class RunSettings:
    """Integration settings.

    Attributes
    ----------
    duration, output_step : float
        s.
    rtol, atol : float
    max_num_steps : int
    pitch_limit : float
        rad; the run ends when |theta| exceeds it (T_zyx is singular at 90 deg).
    chunks : int
        Integrator calls each segment is split into at least (default 1, the fastest);
        long runs are split further to show progress and to stop promptly on Ctrl-C.
    method : str
        ``"auto"`` (default: chosen by measured work on the run's first outputs, see
        :mod:`~auvrac.runtime.integration`), ``"bdf"`` or ``"adams"``.
    """

    duration: float
    output_step: float
    rtol: float
    atol: float
    max_num_steps: int
    pitch_limit: float
    chunks: int
    method: str = "auto"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name, description, path : str
    vehicle : str
        Shipped vehicle name or path (relative paths are relative to the scenario file).
    controller : ControllerSettings
    uncertainty : Uncertainty
    disturbance : Disturbance
    reference : Reference
    eta0, nu0 : ndarray (6,)
    run : RunSettings
    document : dict
        The parsed TOML, kept for the results' metadata.
    actuated : bool
        ``[plant] actuators = true``: the vehicle's ``[actuators]`` (limits,
        allocation, lag) stand between the law and the plant.
    allocation : str
        ``[plant] allocation``: ``"in-loop"`` (default), the allocation inside the
        right-hand side (continuous); ``"held"``, a digital allocator at the output
        rate whose commands are held over each output interval.
    sensors : Sensors
        ``[sensors]``: the noise and delay a sampled law's measurements carry (software in
        the loop, :mod:`~auvrac.runtime.sensors`); none by default.
    """

    name: str
    description: str
    path: str
    vehicle: str
    controller: ControllerSettings
    uncertainty: Uncertainty
    disturbance: Disturbance
    reference: Reference
    eta0: np.ndarray
    nu0: np.ndarray
    run: RunSettings
    document: dict = field(repr=False, default_factory=dict)
    actuated: bool = False
    allocation: str = "in-loop"
    sensors: Sensors = NO_SENSORS

    def replace_run(self, **changes) -> Scenario:
        """A copy with some run settings changed (e.g. a shorter duration), checked again.

        Raises
        ------
        ScenarioError
            If the new settings are out of range.
        """
        run = replace(self.run, **changes)
        _check_run(run, self.path, self.disturbance, self.reference)
        return replace(self, run=run)


def _scenario_dir() -> Path:
    return Path(str(importlib.resources.files("auvrac.runtime").joinpath("scenarios")))


def shipped_scenarios() -> list[str]:
    """Names of the shipped scenario files."""
    return sorted(p.stem for p in _scenario_dir().glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a scenario: a shipped name (``"case2"``) or a path.

    Raises
    ------
    ScenarioError
        For an unknown name or a missing file.

    Parameters
    ----------
    name_or_path : str | Path
    """
    path = Path(name_or_path)
    if not (path.suffix == ".toml" or path.exists()):
        path = _scenario_dir() / f"{name_or_path}.toml"
        if not path.is_file():
            raise ScenarioError(str(name_or_path), "", "is neither a file nor a shipped scenario",
                                f"use one of {', '.join(shipped_scenarios())} or a path to a .toml file")
    elif not path.exists():
        raise ScenarioError(str(path), "", "does not exist", "give an existing scenario file")
    return path


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario: a shipped name or a path.

    Parameters
    ----------
    name_or_path : str or Path
        ``"case2"`` (shipped) or a path to a ``.toml`` file.

    Raises
    ------
    ScenarioError
    """
    path = scenario_path(name_or_path)
    return parse_scenario(load_toml(path, ScenarioError), str(path))


def _six(table: TableReader, key: str, what: str, default: float | None = None) -> np.ndarray:
    if default is not None and not table.has(key):
        table.vector(key, 6, what, required=False)
        return np.full(6, default)
    return np.array(table.vector(key, 6, what))


def _matrix_or_diag(table: TableReader, key: str, n: int, what: str) -> np.ndarray:
    raw = table.table.get(key)
    if isinstance(raw, list) and raw and isinstance(raw[0], list):
        M = np.array(table.matrix(key, n, what))
        if M.shape != (n, n):
            raise table.fail(key, f"must be {n} x {n}", f"give {n} rows of {n} numbers or a diagonal")
    else:
        M = np.diag(table.vector(key, n, what))
    if not np.allclose(M, M.T) or np.linalg.eigvalsh(M).min() <= 0:
        raise table.fail(key, "must be symmetric positive definite", "use positive diagonal entries")
    return M


def _read_gamma(c: TableReader) -> tuple[float, ...]:
    raw = c.table.get("Gamma")
    if isinstance(raw, int | float) and not isinstance(raw, bool):
        return (c.number("Gamma", "adaptation gain (scalar times identity)", positive=True),)
    if raw == []:
        raise c.fail("Gamma", "is an empty list", "give one positive number (Gamma = g I) or one per adapted "
                     "parameter")
    values = c.vector("Gamma", len(raw) if isinstance(raw, list) else 1,
                      "adaptation gain diagonal, one per adapted parameter")
    if any(g <= 0 for g in values):
        raise c.fail("Gamma", "must be positive (Gamma = Gamma^T > 0, erratum 4)", "use positive values")
    return tuple(values)


def _theta0(c: TableReader) -> str | tuple[float, ...]:
    raw = c.table.get("theta_hat0", "nominal")
    if raw == "nominal":
        c.string("theta_hat0", "initial Theta_hat", required=False)
        return "nominal"
    if isinstance(raw, list):
        return c.vector("theta_hat0", len(raw), "initial Theta_hat, one per adapted parameter")
    raise c.fail("theta_hat0", f"must be \"nominal\" or a list of numbers, got {raw!r}",
                 'write theta_hat0 = "nominal"')


def _read_controller(c: TableReader) -> ControllerSettings:
    law = c.string("law", "control law", choices=tuple(LAWS))
    required = set(law_info(law).gains)
    gains = {g.key: c.number(g.key, g.description, positive=True, required=g.key in required)
             for g in GAINS}
    settings = ControllerSettings(
        law=law, K=_matrix_or_diag(c, "K", 6, "gain K, N/m (positions), N m/rad (angles)"),
        Gamma_diag=_read_gamma(c),
        **{k: (v if v is not None else 1.0) for k, v in gains.items()},
        g_eta_in_H0=c.boolean("g_eta_in_H0", "put the model's g_eta in H0 (else in d)", required=False) or False,
        theta_hat0=_theta0(c),
        alpha_hat0=c.number("alpha_hat0", "initial alpha_hat", nonnegative=True, required=False) or 0.0,
        beta_hat0=c.number("beta_hat0", "initial beta_hat", nonnegative=True, required=False) or 0.0,
        M0_attitude=np.deg2rad(c.vector("M0_attitude_deg", 3, "attitude of M0 = M_eta(eta), deg",
                                        required=False) or (0.0, 0.0, 0.0)),
        projection_radius=c.number("projection_radius", "half-widths of the projection box over |nominal|",
                                   positive=True, required=False) or 1.0,
        lqr_Q=_weights(c, "lqr_Q", 12, "LQR state weights on [eta - eta_sp; nu]", law == "lqr"),
        lqr_R=_weights(c, "lqr_R", 6, "LQR weights on the earth-frame force", law == "lqr"),
    )
    if abs(settings.M0_attitude[1]) >= np.deg2rad(89.0):
        raise c.fail("M0_attitude_deg", "has a pitch at or near 90 deg, where M_eta is singular",
                     "use the attitude the vehicle holds, e.g. [0, 0, 0]")
    c.finish()
    return settings


def _weights(c: TableReader, key: str, n: int, what: str, required: bool) -> tuple[float, ...] | None:
    values = c.vector(key, n, what, required=False)
    if values is None:
        if required:
            raise c.fail(key, f"is missing: the lqr law needs {n} weights ({what})",
                         f"add `{key} = [...]` ({n} positive numbers, e.g. 1 / (largest acceptable value)^2)")
        return None
    if any(v <= 0 for v in values):
        raise c.fail(key, "must be positive", "give positive weights (the diagonal of a positive definite matrix)")
    return tuple(values)


def _read_uncertainty(u: TableReader | None) -> Uncertainty:
    if u is None:
        return Uncertainty({}, 0.0, 0)
    scale = {}
    st = u.table_of("scale", "per-coefficient scale factors", required=False)
    if st is not None:
        for key, _ in st.raw_items():
            scale[key] = st.number(key, "scale factor", positive=True)
    inertia = u.number("inertia", "relative size of the inertia perturbation", nonnegative=True,
                       required=False) or 0.0
    if inertia >= 1.0:
        raise u.fail("inertia", f"must be < 1 (got {inertia}); M_plant = M^1/2 (I + E) M^1/2 "
                     "stops being positive definite at 1", "use e.g. 0.2 for 20 %")
    seed = u.integer("inertia_seed", "seed of E", required=False, minimum=0) or 0
    u.finish()
    return Uncertainty(scale, inertia, seed)


def _read_disturbance(d: TableReader | None) -> Disturbance:
    zero6 = np.zeros(6)
    if d is None:
        return Disturbance(zero6, 0, 0.0, zero6, zero6, 0.0, 0.0, np.zeros(3))
    noise, noise_seed, noise_onset = zero6, 0, 0.0
    wn = d.table_of("white_noise", "zero-mean white Gaussian noise", required=False)
    if wn is not None:
        noise = _six(wn, "intensity", "two-sided intensity per axis, N^2 s / N^2 m^2 s")
        if (noise < 0).any():
            raise wn.fail("intensity", "must be >= 0", "give non-negative intensities")
        noise_seed = wn.integer("seed", "random seed", minimum=0)
        noise_onset = wn.number("onset", "s", nonnegative=True, required=False) or 0.0
        wn.finish()
    bias, amp, phase, omega, onset, ramp = zero6, zero6, zero6, 0.0, 0.0, 0.0
    sn = d.table_of("sinusoid", "biased sinusoid bias + amplitude sin(omega t + phase)", required=False)
    if sn is not None:
        bias = _six(sn, "bias", "N, N m", 0.0)
        amp = _six(sn, "amplitude", "N, N m", 0.0)
        phase = np.deg2rad(_six(sn, "phase_deg", "phase per axis, deg", 0.0))
        omega = sn.number("omega", "rad/s", nonnegative=True)
        onset = sn.number("onset", "s", nonnegative=True, required=False) or 0.0
        ramp = sn.number("ramp", "rise time of the onset, s", nonnegative=True, required=False) or 0.0
        sn.finish()
    current, c_amp, c_omega = np.zeros(3), np.zeros(3), 0.0
    cu = d.table_of("current", "current velocity v0 + amplitude sin(omega t), NED", required=False)
    if cu is not None:
        current = np.array(cu.vector("velocity", 3, "mean current velocity, NED, m/s"))
        c_amp = np.array(cu.vector("amplitude", 3, "amplitude of its variation, NED, m/s", required=False)
                         or (0.0, 0.0, 0.0))
        c_omega = cu.number("omega", "frequency of its variation, rad/s", nonnegative=True,
                            required=False) or 0.0
        cu.finish()
    d.finish()
    return Disturbance(noise, noise_seed, noise_onset, bias, amp, omega, onset, current, phase, ramp,
                       c_amp, c_omega)


def _read_sines(r: TableReader, path: str) -> tuple[Sine, ...]:
    raw = r.table.get("sines")
    if raw is None:
        return ()
    if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
        raise r.fail("sines", "must be an array of tables", "write [[reference.sines]] blocks")
    sines = []
    for k, entry in enumerate(raw):
        e = TableReader(entry, path, f"reference.sines[{k}]", ScenarioError)
        axis = AXES.index(e.string("axis", "axis", choices=AXES))
        angle = axis >= 3
        amp = e.number("amplitude_deg" if angle else "amplitude",
                       "amplitude, deg" if angle else "amplitude, m")
        sines.append(Sine(axis, math.radians(amp) if angle else amp,
                          e.number("frequency", "rad/s", positive=True),
                          math.radians(e.number("phase_deg", "deg", required=False) or 0.0)))
        e.finish()
    return tuple(sines)


def _read_reference(r: TableReader, path: str) -> Reference:
    omega_r = _six(r, "omega", "filter bandwidth per axis, rad/s")
    zeta_r = _six(r, "zeta", "filter damping ratio per axis")
    if (omega_r <= 0).any() or (zeta_r <= 0).any():
        raise r.fail("omega", "bandwidths and damping ratios must be > 0", "give positive values")
    raw_sp = r.table.get("setpoints")
    if not isinstance(raw_sp, list) or not raw_sp or not all(isinstance(x, dict) for x in raw_sp):
        raise r.fail("setpoints", "must be a non-empty array of tables",
                     "write [[reference.setpoints]] blocks with t, position, attitude_deg")
    times, points = [], []
    for k, entry in enumerate(raw_sp):
        e = TableReader(entry, path, f"reference.setpoints[{k}]", ScenarioError)
        times.append(e.number("t", "switching time, s", nonnegative=True))
        points.append(np.r_[e.vector("position", 3, "x, y, z set-point, m"),
                            np.deg2rad(e.vector("attitude_deg", 3, "roll, pitch, yaw set-point, deg"))])
        e.finish()
    if times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise r.fail("setpoints", "times must start at 0 and increase", "order the set-points by t")
    sines = _read_sines(r, path)
    r.mark("setpoints", "sines")
    r.finish()
    return Reference(omega_r, zeta_r, np.array(times), np.array(points), sines)


def _read_initial(i: TableReader | None) -> tuple[np.ndarray, np.ndarray]:
    if i is None:
        return np.zeros(6), np.zeros(6)
    eta0 = np.r_[i.vector("position", 3, "m", required=False) or (0, 0, 0),
                 np.deg2rad(i.vector("attitude_deg", 3, "deg", required=False) or (0, 0, 0))]
    nu0 = np.array(i.vector("nu", 6, "body velocities, m/s and rad/s", required=False) or [0.0] * 6)
    i.finish()
    return eta0, nu0


def _read_run(s: TableReader) -> RunSettings:
    run = RunSettings(
        duration=s.number("duration", "s", positive=True),
        output_step=s.number("output_step", "s", positive=True),
        rtol=s.number("rtol", "relative tolerance", positive=True),
        atol=s.number("atol", "absolute tolerance", positive=True),
        max_num_steps=s.integer("max_num_steps", "CVODES step limit per call", minimum=1),
        pitch_limit=np.deg2rad(s.number("pitch_limit_deg", "deg", positive=True, required=False) or 85.0),
        chunks=s.integer("chunks", "integrator calls per segment, at least", minimum=1, required=False) or 1,
        method=s.string("method", "CVODES method", choices=("auto", "bdf", "adams"), required=False) or "auto",
    )
    s.finish()
    return run


def _check_run(run: RunSettings, path: str, dist: Disturbance, ref: Reference) -> None:
    """Range checks of the run settings and of switching times against the output grid."""
    def fail(key: str, problem: str, fix: str) -> ScenarioError:
        return ScenarioError(path, f"simulation.{key}", problem, fix)

    for key in ("duration", "output_step", "rtol", "atol"):
        value = getattr(run, key)
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise fail(key, f"must be a finite number > 0, got {value!r}", "give a positive value")
    if run.pitch_limit >= np.pi / 2:
        raise fail("pitch_limit_deg", "must be below 90 (T_zyx is singular there)", "use e.g. 85")
    if run.rtol > 1e-2:
        raise fail("rtol", f"is {run.rtol}, too loose to mean anything", "use 1e-6 or tighter")
    if run.rtol < MIN_RTOL:
        raise fail("rtol", f"is {run.rtol:g}, below what double precision can deliver ({MIN_RTOL:g})",
                   f"use {MIN_RTOL:g} or looser (1e-9 is already very tight)")
    if run.output_step > run.duration:
        raise fail("output_step", f"{run.output_step} s is longer than the run ({run.duration} s)",
                   "choose an output step that divides the duration")
    steps = run.duration / run.output_step
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise fail("output_step", f"{run.output_step} s does not divide duration {run.duration} s",
                   "choose an output step that divides the duration")
    if steps + 1 > MAX_OUTPUT_POINTS:
        raise fail("duration", f"{run.duration} s at {run.output_step} s gives {int(round(steps)) + 1} output "
                   f"points, more than {MAX_OUTPUT_POINTS} (each holds ~2 kB of results)",
                   "use a coarser output_step or a shorter run")
    switches = [("disturbance.white_noise.onset", dist.noise_onset),
                *[(f"reference.setpoints[{k}].t", t) for k, t in enumerate(ref.times)]]
    if dist.has_periodic():
        switches += [("disturbance.sinusoid.onset", dist.onset),
                     ("disturbance.sinusoid.ramp", dist.onset + dist.ramp)]
    for label, t_switch in switches:
        k = t_switch / run.output_step
        if abs(k - round(k)) > 1e-9 * max(k, 1):
            raise ScenarioError(path, label, f"switching time {t_switch} s is not on the output grid "
                                f"(step {run.output_step} s)", "choose a time that is a multiple of the "
                                "output step: switches must fall on the grid, not inside a step")


def parse_scenario(doc: dict, path: str = "<string>") -> Scenario:
    """Validate a parsed scenario document (see :func:`load_scenario`).

    Parameters
    ----------
    doc : dict
        parsed TOML
    path : str
        file name for messages
    """
    top = TableReader(doc, path, "", ScenarioError)
    name = top.string("name", "scenario name (also the stem of its result files)")
    if not _NAME.match(name):
        raise top.fail("name", f"{name!r} is not usable as a file name", "use letters, digits, '.', '-' or "
                       "'_', starting with a letter or digit")
    description = top.string("description", "what the scenario shows and why its numbers")
    top.string("rationale", "why the chosen numbers", required=False)
    plant = top.table_of("plant", "plant vehicle")
    vehicle = plant.string("vehicle", "shipped vehicle name or path to a vehicle file")
    actuated = bool(plant.boolean("actuators", "the vehicle's [actuators] between the law and the plant",
                                  required=False))
    allocation = plant.string("allocation", "where the thrust allocation runs", required=False,
                              choices=ALLOCATIONS) or "in-loop"
    if allocation != "in-loop" and not actuated:
        raise plant.fail("allocation", "is set but the plant has no actuators", "add `actuators = true` or remove it")
    plant.finish()
    if vehicle.endswith(".toml") and not Path(vehicle).is_absolute() and path != "<string>":
        vehicle = str(Path(path).parent / vehicle)
    settings = _read_controller(top.table_of("controller", "control law and gains"))
    uncertainty = _read_uncertainty(top.table_of("uncertainty", "plant vs nominal model", required=False))
    disturbance = _read_disturbance(top.table_of("disturbance", "earth-frame disturbance", required=False))
    reference = _read_reference(top.table_of("reference", "reference filter and set-points"), path)
    eta0, nu0 = _read_initial(top.table_of("initial", "initial state", required=False))
    run = _read_run(top.table_of("simulation", "integration settings"))
    sensors = read_sensors(top.table_of("sensors", "measurement noise and delay of a sampled law", required=False))
    top.finish()
    if abs(eta0[4]) >= run.pitch_limit:
        raise ScenarioError(path, "initial.attitude_deg", f"initial pitch {np.rad2deg(eta0[4]):.1f} deg is at or "
                            f"beyond the pitch limit {np.rad2deg(run.pitch_limit):.1f} deg (the Euler-angle "
                            "kinematics T_zyx is singular at +-90 deg)", "start with |pitch| below the limit")
    _check_run(run, path, disturbance, reference)
    return Scenario(name, description, path, vehicle, settings, uncertainty, disturbance, reference,
                    eta0, nu0, run, doc, actuated, allocation, sensors)
