"""What the sampled law measures: the scenario's ``[sensors]`` block, noise and a delay.

A vehicle's computer does not see the state: it sees a navigation filter's
estimate, noisy and late. In software in the loop (:mod:`~auvrac.runtime.sil`)
the exported law reads, at sample k,

    eta_m(k) = eta(t_k - delay) + n_eta,   nu_m(k) = nu(t_k - delay) + n_nu,

with n white and Gaussian (per-axis standard deviations, seeded) and the
delay a whole number of sampling periods (rounded to the nearest; the state
before t = 0 is the initial one). The continuous run is noise-free: the
block acts in the sampled loop only.

=====================  ======================  ===================================
key                    unit                    meaning
=====================  ======================  ===================================
``position_std``       m                       x, y, z (3 numbers, or one for all)
``attitude_std_deg``   deg                     roll, pitch, yaw
``velocity_std``       m/s                     u, v, w
``rate_std_deg``       deg/s                   p, q, r
``delay``              s                       measurement delay (default 0)
``seed``               -                       of the noise (default 0)
=====================  ======================  ===================================
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from auvrac.core.strict_toml import TableReader

__all__ = ["Sensors", "read_sensors", "NO_SENSORS", "Measurements"]


@dataclass(frozen=True)
class Sensors:
    """Measurement noise and delay of the sampled law.

    Attributes
    ----------
    eta_std : ndarray (6,)
        Standard deviation of the measured pose, m and rad.
    nu_std : ndarray (6,)
        Of the measured velocities, m/s and rad/s.
    delay : float
        s.
    seed : int
    """

    eta_std: np.ndarray = field(default_factory=lambda: np.zeros(6))
    nu_std: np.ndarray = field(default_factory=lambda: np.zeros(6))
    delay: float = 0.0
    seed: int = 0

    @property
    def ideal(self) -> bool:
        """No noise and no delay."""
        return not (np.any(self.eta_std) or np.any(self.nu_std) or self.delay)


NO_SENSORS = Sensors()


def _three(t: TableReader, name: str, what: str, scale: float) -> np.ndarray:
    if not t.has(name):
        return np.zeros(3)
    if isinstance(t.table.get(name), list):
        values = t.vector(name, 3, what)
    else:
        values = (t.number(name, what, nonnegative=True),) * 3
    values = np.array(values, float) * scale
    if np.any(values < 0):
        raise t.fail(name, f"must be >= 0 ({what}), got {values / scale}", "give standard deviations >= 0")
    return values


def read_sensors(t: TableReader | None) -> Sensors:
    """The ``[sensors]`` block (see the module docstring), or no noise and no delay.

    Parameters
    ----------
    t : TableReader or None
        The block, if the scenario has one.
    """
    if t is None:
        return NO_SENSORS
    deg = np.pi / 180
    eta_std = np.r_[_three(t, "position_std", "m", 1.0), _three(t, "attitude_std_deg", "deg", deg)]
    nu_std = np.r_[_three(t, "velocity_std", "m/s", 1.0), _three(t, "rate_std_deg", "deg/s", deg)]
    delay = t.number("delay", "measurement delay, s", nonnegative=True, required=False) or 0.0
    seed = t.integer("seed", "noise seed", required=False, minimum=0) or 0
    t.finish()
    return Sensors(eta_std, nu_std, delay, seed)


class Measurements:
    """The measurements at successive samples: the state ``delay`` periods ago, plus the noise.

    Parameters
    ----------
    sensors : Sensors
    dt : float
        Sampling period, s.
    """

    def __init__(self, sensors: Sensors, dt: float) -> None:
        self.sensors = sensors
        self.lag = int(round(sensors.delay / dt))
        self.history: list[tuple[np.ndarray, np.ndarray]] = []
        self.rng = np.random.default_rng(sensors.seed)

    def __call__(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured (eta, nu) at this sample, given the true ones.

        Parameters
        ----------
        eta, nu : ndarray (6,)
        """
        self.history.append((np.array(eta, float), np.array(nu, float)))
        eta_d, nu_d = self.history[max(0, len(self.history) - 1 - self.lag)]
        if len(self.history) > self.lag + 1:
            self.history.pop(0)
        s = self.sensors
        return (eta_d + s.eta_std * self.rng.standard_normal(6), nu_d + s.nu_std * self.rng.standard_normal(6))
