"""The tables of a scenario file, read and checked one by one (for :func:`~auvrac.runtime.scenario.parse_scenario`).

Each reader takes a :class:`~auvrac.core.strict_toml.TableReader` (every key
known, every type checked; the error names the file, the key and the fix) and
returns the validated settings of :mod:`~auvrac.runtime.scenario_types`.
"""

from __future__ import annotations

import math

import numpy as np

from auvrac.core.errors import ScenarioError
from auvrac.core.laws import GAINS, LAWS, law_info
from auvrac.core.strict_toml import TableReader

from .scenario_types import (
    AXES,
    ControllerSettings,
    Disturbance,
    Reference,
    RunSettings,
    Sine,
    Uncertainty,
)

__all__ = ["read_controller", "read_uncertainty", "read_disturbance", "read_reference", "read_initial", "read_run"]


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


def read_controller(c: TableReader) -> ControllerSettings:
    """The ``[controller]`` table: the law, K, Gamma, the scalar gains, the initial estimates.

    Parameters
    ----------
    c : TableReader
    """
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


def read_uncertainty(u: TableReader | None) -> Uncertainty:
    """The ``[uncertainty]`` table: per-coefficient scale factors and the inertia perturbation.

    Parameters
    ----------
    u : TableReader or None
    """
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


def read_disturbance(d: TableReader | None) -> Disturbance:
    """The ``[disturbance]`` tables: white noise, the biased sinusoid, the current.

    Parameters
    ----------
    d : TableReader or None
    """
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


def read_reference(r: TableReader, path: str) -> Reference:
    """The ``[reference]`` table: the filter, the set-points, the multi-sine.

    Parameters
    ----------
    r : TableReader
    path : str
    """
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


def read_initial(i: TableReader | None) -> tuple[np.ndarray, np.ndarray]:
    """The ``[initial]`` table: eta0 (m, rad) and nu0 (m/s, rad/s).

    Parameters
    ----------
    i : TableReader or None
    """
    if i is None:
        return np.zeros(6), np.zeros(6)
    eta0 = np.r_[i.vector("position", 3, "m", required=False) or (0, 0, 0),
                 np.deg2rad(i.vector("attitude_deg", 3, "deg", required=False) or (0, 0, 0))]
    nu0 = np.array(i.vector("nu", 6, "body velocities, m/s and rad/s", required=False) or [0.0] * 6)
    i.finish()
    return eta0, nu0


def read_run(s: TableReader) -> RunSettings:
    """The ``[simulation]`` table: duration, output step, tolerances, step limit, pitch limit.

    Parameters
    ----------
    s : TableReader
    """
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


