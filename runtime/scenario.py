"""Scenario files (TOML): plant, controller and gains, uncertainty, disturbance, reference, run.

Angles are given in degrees in keys ending in ``_deg``; everything else is
SI. Unknown keys and out-of-range values are errors naming the key
(:class:`ScenarioError`). The format reference is ``docs/formats.md``.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from auvrac.strict_toml import TableReader, load_toml

__all__ = ["ScenarioError", "Scenario", "ControllerSettings", "Uncertainty", "Disturbance",
           "Reference", "RunSettings", "load_scenario", "parse_scenario", "shipped_scenarios",
           "LAWS"]

#: Controllers a scenario may name (each has a closed-loop bundle).
LAWS = ("theorem1", "theorem2", "remark5", "theorem2-alpha-dz", "remark5-alpha-dz")


class ScenarioError(ValueError):
    """A scenario file is malformed; names the file, the key and the fix."""

    def __init__(self, path: str, key: str, problem: str, fix: str) -> None:
        self.path, self.key = path, key
        where = f"{path}: [{key}]" if key else path
        super().__init__(f"{where}: {problem}. Fix: {fix}")


@dataclass(frozen=True)
class ControllerSettings:
    """Law and gains (see docs/formats.md for units).

    Attributes
    ----------
    law : str
    K : ndarray (6, 6)
        Symmetric positive definite.
    Gamma : ndarray (p, p) or None
        None until the adapted set's size is known: then ``Gamma_diag`` holds it.
    Gamma_diag : tuple of float
        Diagonal of Gamma (scalar repeated or one per adapted parameter).
    gamma_alpha, gamma_beta, rho, delta, sigma, epsilon, dead_zone_width : float
    g_eta_in_H0 : bool
    theta_hat0 : str or tuple of float
        ``"nominal"`` (the controller model's values) or explicit values.
    alpha_hat0, beta_hat0 : float
    M0_attitude : ndarray (3,)
        Attitude (rad) at which M0 = M_eta of the nominal model.
    """

    law: str
    K: np.ndarray
    Gamma_diag: tuple[float, ...]
    gamma_alpha: float
    gamma_beta: float
    rho: float
    delta: float
    sigma: float
    epsilon: float
    dead_zone_width: float
    g_eta_in_H0: bool
    theta_hat0: str | tuple[float, ...]
    alpha_hat0: float
    beta_hat0: float
    M0_attitude: np.ndarray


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
    """Earth-frame disturbance d_eta, piecewise constant on the output grid.

    Attributes
    ----------
    noise_intensity : ndarray (6,)
        Two-sided intensity q of zero-mean white noise per axis (N^2 s, N^2 m^2 s):
        each interval's sample has variance q / output_step.
    noise_seed : int
    noise_onset : float
    bias, amplitude : ndarray (6,)
        d = bias + amplitude sin(omega t) from ``onset`` on (N, N m).
    omega : float
        rad/s.
    onset : float
        s; must lie on the output grid.
    current : ndarray (3,)
        Constant irrotational current, NED, m/s.
    """

    noise_intensity: np.ndarray
    noise_seed: int
    noise_onset: float
    bias: np.ndarray
    amplitude: np.ndarray
    omega: float
    onset: float
    current: np.ndarray


@dataclass(frozen=True)
class Reference:
    """Set-points through a third-order reference filter.

    Attributes
    ----------
    omega, zeta : ndarray (6,)
        Bandwidth (rad/s) and damping ratio per axis.
    times : ndarray (k,)
        Set-point switching times, s (on the output grid).
    setpoints : ndarray (k, 6)
        eta set-points (m, rad).
    """

    omega: np.ndarray
    zeta: np.ndarray
    times: np.ndarray
    setpoints: np.ndarray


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
        Integrator calls the run is split into (default 1, the fastest): more
        give progress reports on long runs at a cost in steps (measured on
        the nps-auv2 closed loop: 5 calls take 53 % more steps than one).
    """

    duration: float
    output_step: float
    rtol: float
    atol: float
    max_num_steps: int
    pitch_limit: float
    chunks: int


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

    def replace_run(self, **changes) -> Scenario:
        """A copy with some run settings changed (e.g. a shorter duration)."""
        from dataclasses import replace
        return replace(self, run=replace(self.run, **changes))


def _scenario_dir() -> Path:
    return Path(str(importlib.resources.files("auvrac.runtime").joinpath("scenarios")))


def shipped_scenarios() -> list[str]:
    """Names of the shipped scenario files."""
    return sorted(p.stem for p in _scenario_dir().glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario: a shipped name or a path.

    Raises
    ------
    ScenarioError
    """
    path = Path(name_or_path)
    if not (path.suffix == ".toml" or path.exists()):
        path = _scenario_dir() / f"{name_or_path}.toml"
        if not path.is_file():
            raise ScenarioError(str(name_or_path), "", "is neither a file nor a shipped scenario",
                                f"use one of {', '.join(shipped_scenarios())} or a path to a .toml file")
    elif not path.is_file():
        raise ScenarioError(str(path), "", "does not exist", "give an existing scenario file")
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
    name = top.string("name", "scenario name")
    description = top.string("description", "what the scenario shows and why its numbers")
    top.string("rationale", "why the chosen numbers", required=False)

    plant = top.table_of("plant", "plant vehicle")
    vehicle = plant.string("vehicle", "shipped vehicle name or path to a vehicle file")
    plant.finish()
    if vehicle.endswith(".toml") and not Path(vehicle).is_absolute() and path != "<string>":
        vehicle = str(Path(path).parent / vehicle)

    c = top.table_of("controller", "control law and gains")
    law = c.string("law", "control law", choices=LAWS)
    K = _matrix_or_diag(c, "K", 6, "gain K, N/m (positions), N m/rad (angles)")
    raw_gamma = c.table.get("Gamma")
    if isinstance(raw_gamma, int | float) and not isinstance(raw_gamma, bool):
        gamma_diag = (c.number("Gamma", "adaptation gain (scalar times identity)", positive=True),)
    else:
        gamma_diag = c.vector("Gamma", len(raw_gamma) if isinstance(raw_gamma, list) else 1,
                              "adaptation gain diagonal, one per adapted parameter")
        if any(g <= 0 for g in gamma_diag):
            raise c.fail("Gamma", "must be positive (Gamma = Gamma^T > 0, erratum 4)", "use positive values")
    settings = ControllerSettings(
        law=law, K=K, Gamma_diag=tuple(gamma_diag),
        gamma_alpha=c.number("gamma_alpha", "adaptation gain of alpha_hat", positive=True),
        gamma_beta=c.number("gamma_beta", "adaptation gain of beta_hat", positive=True,
                            required=law != "theorem1") or 1.0,
        rho=c.number("rho", "attenuation level (Theorem 1)", positive=True,
                     required=law == "theorem1") or 1.0,
        delta=c.number("delta", "c(t) = delta exp(-sigma t), N", positive=True),
        sigma=c.number("sigma", "decay rate of c(t), 1/s", positive=True),
        epsilon=c.number("epsilon", "dead-zone radius on ||e||", positive=True,
                         required=law.startswith("remark5") or law.endswith("alpha-dz")) or 1.0,
        dead_zone_width=c.number("dead_zone_width", "dead-zone transition width", positive=True,
                                 required=law.startswith("remark5") or law.endswith("alpha-dz")) or 1.0,
        g_eta_in_H0=c.boolean("g_eta_in_H0", "put the model's g_eta in H0 (else in d)", required=False)
        or False,
        theta_hat0=_theta0(c),
        alpha_hat0=c.number("alpha_hat0", "initial alpha_hat", nonnegative=True, required=False) or 0.0,
        beta_hat0=c.number("beta_hat0", "initial beta_hat", nonnegative=True, required=False) or 0.0,
        M0_attitude=np.deg2rad(c.vector("M0_attitude_deg", 3, "attitude of M0 = M_eta(eta), deg",
                                        required=False) or (0.0, 0.0, 0.0)),
    )
    c.finish()

    u = top.table_of("uncertainty", "plant vs nominal model", required=False)
    scale, inertia, seed = {}, 0.0, 0
    if u is not None:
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
    uncertainty = Uncertainty(scale, inertia, seed)

    d = top.table_of("disturbance", "earth-frame disturbance", required=False)
    zero6 = np.zeros(6)
    noise, noise_seed, noise_onset = zero6, 0, 0.0
    bias, amp, omega, onset, current = zero6, zero6, 0.0, 0.0, np.zeros(3)
    if d is not None:
        wn = d.table_of("white_noise", "zero-mean white Gaussian noise", required=False)
        if wn is not None:
            noise = _six(wn, "intensity", "two-sided intensity per axis, N^2 s / N^2 m^2 s")
            if (noise < 0).any():
                raise wn.fail("intensity", "must be >= 0", "give non-negative intensities")
            noise_seed = wn.integer("seed", "random seed", minimum=0)
            noise_onset = wn.number("onset", "s", nonnegative=True, required=False) or 0.0
            wn.finish()
        sn = d.table_of("sinusoid", "biased sinusoid bias + amplitude sin(omega t)", required=False)
        if sn is not None:
            bias = _six(sn, "bias", "N, N m", 0.0)
            amp = _six(sn, "amplitude", "N, N m", 0.0)
            omega = sn.number("omega", "rad/s", nonnegative=True)
            onset = sn.number("onset", "s", nonnegative=True, required=False) or 0.0
            sn.finish()
        cu = d.table_of("current", "constant current", required=False)
        if cu is not None:
            current = np.array(cu.vector("velocity", 3, "NED current velocity, m/s"))
            cu.finish()
        d.finish()
    disturbance = Disturbance(noise, noise_seed, noise_onset, bias, amp, omega, onset, current)

    r = top.table_of("reference", "reference filter and set-points")
    omega_r = _six(r, "omega", "filter bandwidth per axis, rad/s")
    zeta_r = _six(r, "zeta", "filter damping ratio per axis")
    if (omega_r <= 0).any() or (zeta_r <= 0).any():
        raise r.fail("omega", "bandwidths and damping ratios must be > 0", "give positive values")
    raw_sp = r.table.get("setpoints")
    if not isinstance(raw_sp, list) or not raw_sp or not all(isinstance(x, dict) for x in raw_sp):
        raise r.fail("setpoints", "must be a non-empty array of tables",
                     "write [[reference.setpoints]] blocks with t, position, attitude_deg")
    r.raw_items()
    times, points = [], []
    for k, entry in enumerate(raw_sp):
        e = TableReader(entry, path, f"reference.setpoints[{k}]", ScenarioError)
        times.append(e.number("t", "switching time, s", nonnegative=True))
        points.append(np.r_[e.vector("position", 3, "x, y, z set-point, m"),
                            np.deg2rad(e.vector("attitude_deg", 3, "roll, pitch, yaw set-point, deg"))])
        e.finish()
    if times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise r.fail("setpoints", "times must start at 0 and increase", "order the set-points by t")
    r.finish()
    reference = Reference(omega_r, zeta_r, np.array(times), np.array(points))

    i = top.table_of("initial", "initial state", required=False)
    eta0, nu0 = np.zeros(6), np.zeros(6)
    if i is not None:
        eta0 = np.r_[i.vector("position", 3, "m", required=False) or (0, 0, 0),
                     np.deg2rad(i.vector("attitude_deg", 3, "deg", required=False) or (0, 0, 0))]
        nu0 = np.array(i.vector("nu", 6, "body velocities, m/s and rad/s", required=False) or [0.0] * 6)
        i.finish()

    s = top.table_of("simulation", "integration settings")
    run = RunSettings(
        duration=s.number("duration", "s", positive=True),
        output_step=s.number("output_step", "s", positive=True),
        rtol=s.number("rtol", "relative tolerance", positive=True),
        atol=s.number("atol", "absolute tolerance", positive=True),
        max_num_steps=s.integer("max_num_steps", "CVODES step limit per call", minimum=1),
        pitch_limit=np.deg2rad(s.number("pitch_limit_deg", "deg", positive=True, required=False) or 85.0),
        chunks=s.integer("chunks", "integrator calls", minimum=1, required=False) or 1,
    )
    if run.pitch_limit >= np.pi / 2:
        raise s.fail("pitch_limit_deg", "must be below 90 (T_zyx is singular there)", "use e.g. 85")
    if abs(eta0[4]) >= run.pitch_limit:
        raise ScenarioError(path, "initial.attitude_deg", f"initial pitch {np.rad2deg(eta0[4]):.1f} deg is at or "
                            f"beyond the pitch limit {np.rad2deg(run.pitch_limit):.1f} deg (the Euler-angle "
                            "kinematics T_zyx is singular at +-90 deg)", "start with |pitch| below the limit")
    if run.rtol > 1e-2:
        raise s.fail("rtol", f"is {run.rtol}, too loose to mean anything", "use 1e-6 or tighter")
    steps = run.duration / run.output_step
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise s.fail("output_step", f"{run.output_step} s does not divide duration {run.duration} s",
                     "choose an output step that divides the duration")
    for label, t_switch in [("disturbance.sinusoid.onset", onset),
                            ("disturbance.white_noise.onset", noise_onset), *[
                                (f"reference.setpoints[{k}].t", t) for k, t in enumerate(times)]]:
        k = t_switch / run.output_step
        if abs(k - round(k)) > 1e-9 * max(k, 1):
            raise ScenarioError(path, label, f"switching time {t_switch} s is not on the output grid "
                                f"(step {run.output_step} s)", "choose a time that is a multiple of the "
                                "output step: switches must fall on the grid, not inside a step")
    s.finish()
    top.finish()
    return Scenario(name, description, path, vehicle, settings, uncertainty, disturbance, reference,
                    eta0, nu0, run, doc)


def _theta0(c: TableReader) -> str | tuple[float, ...]:
    raw = c.table.get("theta_hat0", "nominal")
    if raw == "nominal":
        c.string("theta_hat0", "initial Theta_hat", required=False)
        return "nominal"
    if isinstance(raw, list):
        return c.vector("theta_hat0", len(raw), "initial Theta_hat, one per adapted parameter")
    raise c.fail("theta_hat0", f"must be \"nominal\" or a list of numbers, got {raw!r}",
                 'write theta_hat0 = "nominal"')
