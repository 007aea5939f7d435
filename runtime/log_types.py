"""A log's data (:class:`Log`) and the check of its time axis, shared by the CSV and bag readers."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from auvrac.core.errors import BadInputError

__all__ = ["Log", "check_time", "UNIFORM_TOLERANCE"]

#: Steps may differ from the median step by this fraction.
UNIFORM_TOLERANCE = 0.01


@dataclasses.dataclass
class Log:
    """Logged motion on a uniform grid.

    Attributes
    ----------
    t : ndarray (N,)
        s.
    eta, nu, tau : ndarray (6, N)
        m and rad; m/s and rad/s; N and N m (body frame).
    path : str
    sha256 : str
    """

    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    tau: np.ndarray
    path: str
    sha256: str


def check_time(path: Path, t: np.ndarray) -> None:
    """Refuse time that is not finite, not increasing or not uniform, naming where.

    Parameters
    ----------
    path : Path
        The log, for the message.
    t : ndarray (N,)
        s.
    """
    if t.size < 3:
        raise BadInputError(f"{path}: {t.size} samples", "give a log of at least a few seconds")
    if not np.all(np.isfinite(t)):
        raise BadInputError(f"{path}: time has a value that is not a number", "fix or remove that row")
    step = np.diff(t)
    bad = np.nonzero(step <= 0)[0]
    if bad.size:
        raise BadInputError(f"{path}: time does not increase at t = {t[bad[0]]:g} s (row {bad[0] + 2})",
                            "sort the log by time and remove repeated rows")
    median = float(np.median(step))
    off = np.nonzero(np.abs(step - median) > UNIFORM_TOLERANCE * median)[0]
    if off.size:
        k = off[0]
        raise BadInputError(f"{path}: a step of {step[k]:g} s at t = {t[k]:g} s where the log's step is {median:g} s "
                            "(a gap or jitter)", f"resample the log onto a uniform {median:g} s grid first")
