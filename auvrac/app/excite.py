"""`auvrac excite`: an identification experiment, designed before any run.

From a scenario of the vehicle (its law and gains), a new scenario whose reference adds a
multi-sine on every axis (:data:`SINES_PER_AXIS` each) to the set-point:

- **frequencies**: log-spaced over the band the loop tracks, from a twentieth of the axis's
  bandwidth (but at least three periods within the experiment) up to it; the bandwidth of
  axis i is the slowest of the reference filter's
  omega_i, the loop's rate K_ii / M_ii (M the vehicle's inertia with added mass, the
  rate of M S_dot = -K S) and 1 rad/s (e_dot = -e + S); each axis's set is offset within
  the band so that no two axes share a frequency and their responses stay apart;
- **amplitudes**: the same for every sine of an axis, the smaller of the axis's cap
  (:data:`AMPLITUDE_CAP`: 0.5 m, 10 deg in roll and pitch, 20 deg in yaw) and what keeps
  the inertial force sum_k M_ii A omega_k^2 within :data:`FORCE_FRACTION` of the axis's
  actuator capacity (the vehicle's ``[actuators]``; no limit without them).

:func:`design` returns the design and its table; :func:`write_experiment` writes the scenario.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvrac.core.errors import BadInputError

if TYPE_CHECKING:
    from auvrac.runtime.scenario import Scenario

__all__ = ["design", "write_experiment", "Excitation", "SINES_PER_AXIS", "AMPLITUDE_CAP", "FORCE_FRACTION"]

SINES_PER_AXIS = 3
#: Largest total amplitude per axis: m, m, m, rad, rad, rad.
AMPLITUDE_CAP = np.r_[0.5, 0.5, 0.5, np.deg2rad([10.0, 10.0, 20.0])]
#: Share of an axis's actuator capacity the sines' inertial force may take.
FORCE_FRACTION = 0.3
_AXES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclasses.dataclass
class Excitation:
    """An identification experiment's reference sines.

    Attributes
    ----------
    frequencies : ndarray (6, k)
        rad/s.
    amplitudes : ndarray (6,)
        Of each sine of the axis, m or rad.
    bandwidth : ndarray (6,)
        rad/s.
    lowest : ndarray (6,)
        The band's lower end, rad/s.
    peak_force : ndarray (6,)
        sum_k M_ii A omega_k^2, N or N m.
    capacity : ndarray (6,)
        Actuator capacity per axis (inf without limits), N or N m.
    """

    frequencies: np.ndarray
    amplitudes: np.ndarray
    bandwidth: np.ndarray
    lowest: np.ndarray
    peak_force: np.ndarray
    capacity: np.ndarray

    def table(self) -> str:
        """The design as text, one line per axis."""
        lines = ["axis   band, rad/s        sines, rad/s              amplitude each   inertial force / capacity"]
        for i, axis in enumerate(_AXES):
            amp = f"{self.amplitudes[i]:.3g} m" if i < 3 else f"{np.rad2deg(self.amplitudes[i]):.3g} deg"
            cap = "no limit" if not np.isfinite(self.capacity[i]) else f"{self.peak_force[i] / self.capacity[i]:.0%}"
            freqs = ", ".join(f"{w:.3g}" for w in self.frequencies[i])
            lines.append(f"{axis:6s} {self.lowest[i]:.3g}-{self.bandwidth[i]:.3g}".ljust(26)
                         + f"{freqs}".ljust(26) + f"{amp}".ljust(17) + f"{self.peak_force[i]:.3g} ({cap})")
        return "\n".join(lines)


def _capacity(vehicle) -> np.ndarray:
    """Per axis: sum_i |B_ji| max(forward_i, reverse_i), the force the actuators can give along it."""
    if vehicle.actuators is None:
        return np.full(6, np.inf)
    a = vehicle.actuators
    return np.abs(vehicle.actuator_matrix()) @ np.maximum(a.forward, a.reverse)


def design(scenario: Scenario, mass_matrix: np.ndarray, duration_s: float) -> Excitation:
    """The sines of an identification experiment for ``scenario``'s loop.

    Parameters
    ----------
    scenario : Scenario
    mass_matrix : ndarray (6, 6)
        M of the vehicle (rigid body and added mass), kg, kg m, kg m^2.
    duration_s : float
        Length of the experiment, s: the slowest sine makes three periods in it.
    """
    from auvrac.core.vehicle import load_vehicle

    M = np.diag(mass_matrix)
    K = np.asarray(scenario.controller.K, float)
    K = np.diag(K) if K.ndim == 2 else K
    bandwidth = np.minimum(np.minimum(np.asarray(scenario.reference.omega, float), K / M), 1.0)
    lowest = np.minimum(np.maximum(bandwidth / 20, 6 * np.pi / duration_s), bandwidth / 2)
    # log-spaced in the band, each axis's set offset by up to 15 % of the band (in log): no two axes share one
    steps = 0.85 * np.linspace(0.0, 1.0, SINES_PER_AXIS)[None, :] + 0.15 * (np.arange(6) / 5)[:, None]
    frequencies = lowest[:, None] * (bandwidth / lowest)[:, None] ** steps
    capacity = _capacity(load_vehicle(scenario.vehicle))
    by_force = FORCE_FRACTION * capacity / (M * np.sum(frequencies ** 2, axis=1))
    amplitudes = np.minimum(AMPLITUDE_CAP / SINES_PER_AXIS, by_force)
    return Excitation(frequencies, amplitudes, bandwidth, lowest, M * amplitudes * np.sum(frequencies ** 2, axis=1),
                      capacity)


def _sines_toml(ex: Excitation) -> str:
    blocks = []
    for i, axis in enumerate(_AXES):
        for k, w in enumerate(ex.frequencies[i]):
            amp = f"amplitude = {ex.amplitudes[i]:.6g}" if i < 3 else \
                f"amplitude_deg = {np.rad2deg(ex.amplitudes[i]):.6g}"
            blocks.append(f'[[reference.sines]]\naxis = "{axis}"\n{amp}\nfrequency = {w:.6g}\n'
                          f"phase_deg = {(97.0 * (3 * i + k)) % 360:.6g}\n")
    return "\n".join(blocks)


def write_experiment(base: str | os.PathLike, ex: Excitation, out: str | os.PathLike, duration_s: float) -> Path:
    """Write the experiment: the base scenario's file with its sines replaced, named by ``out``'s stem.

    Parameters
    ----------
    base : path
        The base scenario file.
    ex : Excitation
    out : path
        ``NAME.toml``.
    duration_s : float
        Length of the experiment, s.

    Raises
    ------
    BadInputError
        For an output that is not a .toml file, or a written scenario that does not load.
    """
    from auvrac.runtime.scenario import load_scenario

    out = Path(out)
    if out.suffix != ".toml":
        raise BadInputError(f"--out {out}: a scenario file ends in .toml", f"give --out {out.stem}.toml")
    text = Path(base).read_text()
    text = re.sub(r"^\[\[reference\.sines\]\]\n(?:(?!\[).*(?:\n|$))*", "", text, flags=re.MULTILINE)
    text = re.sub(r'^name\s*=\s*"[^"\n]*"', f'name = "{out.stem}"', text, count=1, flags=re.MULTILINE)
    first_after_reference = re.search(r"^\[simulation\]", text, flags=re.MULTILINE)
    if first_after_reference:
        head, tail = text[:first_after_reference.start()], text[first_after_reference.start():]
        tail = re.sub(r"^duration\s*=\s*[-+0-9.eE]+", f"duration = {duration_s:g}", tail, count=1,
                      flags=re.MULTILINE)
        text = head + tail
    sines = _sines_toml(ex) + "\n"
    text = text[:first_after_reference.start()] + sines + text[first_after_reference.start():] \
        if first_after_reference else text + "\n" + sines
    tmp = out.with_name(f".{out.stem}.tmp.toml")
    tmp.write_text(text)
    try:
        load_scenario(tmp)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out
