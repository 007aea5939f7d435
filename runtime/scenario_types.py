"""A validated scenario as data: the law and its gains, the plant's uncertainty, the disturbance, the run.

Read from a scenario file by :mod:`~auvrac.runtime.scenario` (which re-exports
these), used by every part of the runtime.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from auvrac.core.errors import ScenarioError
from auvrac.core.laws import GAINS

from .guidance_legs import Guidance
from .sea_state import Sea
from .sensors import NO_SENSORS, Sensors

__all__ = ["AXES", "MAX_OUTPUT_POINTS", "MIN_RTOL", "ALLOCATIONS", "ControllerSettings", "Uncertainty",
           "Disturbance", "Sine", "Reference", "RunSettings", "Scenario", "check_run"]

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
#: Most output points a run may have: each costs ~2 kB of results (state, forces, M_eta ...).
MAX_OUTPUT_POINTS = 500_000
#: Tightest relative tolerance accepted: CVODES cannot do better than ~100 machine epsilons.
MIN_RTOL = 1e-13
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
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
    simulation : RunSettings
        The ``[simulation]`` table: duration, output step, tolerances.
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
    sea : Sea or None
        ``[sea]``: irregular waves (:mod:`~auvrac.runtime.sea_state`); calm water by default.
    guidance : Guidance or None
        ``[guidance]``: LOS or ILOS along waypoints (:mod:`~auvrac.runtime.guidance_legs`);
        the set-points of ``[reference]`` without it.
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
    simulation: RunSettings
    document: dict = field(repr=False, default_factory=dict)
    actuated: bool = False
    allocation: str = "in-loop"
    sensors: Sensors = NO_SENSORS
    sea: Sea | None = None
    guidance: Guidance | None = None

    def replace_run(self, **changes) -> Scenario:
        """A copy with some run settings changed (e.g. a shorter duration), checked again.

        Raises
        ------
        ScenarioError
            If the new settings are out of range.
        """
        run = replace(self.simulation, **changes)
        check_run(run, self.path, self.disturbance, self.reference)
        return replace(self, simulation=run)


def check_run(run: RunSettings, path: str, dist: Disturbance, ref: Reference) -> None:
    """Range checks of the run settings and of switching times against the output grid.

    Parameters
    ----------
    run : RunSettings
    path : str
        The scenario file, for the messages.
    dist : Disturbance
        Its onsets must lie on the output grid.
    ref : Reference
        Its set-point switches must lie on the output grid.
    """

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
