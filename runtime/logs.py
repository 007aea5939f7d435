"""Logged motion for identification: auvrac's own results and CSV files with stated units.

A :class:`Log` holds t (s), eta (m, rad), nu (m/s, rad/s) and tau (N, N m, body frame) on a
uniform grid, and where it came from (path and SHA-256).

CSV: one header row, one column per signal, every name with its unit after an underscore
(the unit is part of the name so that a column cannot be read in the wrong unit):

==============================  ==========================================================
signal                          columns
==============================  ==========================================================
time                            ``t_s``
position (NED)                  ``x_m``, ``y_m``, ``z_m``
attitude (zyx Euler)            ``phi_rad``, ``theta_rad``, ``psi_rad`` (or ``_deg``)
body velocities                 ``u_m/s``, ``v_m/s``, ``w_m/s``
body rates                      ``p_rad/s``, ``q_rad/s``, ``r_rad/s`` (or ``_deg/s``)
body force                      ``X_N``, ``Y_N``, ``Z_N``, ``K_Nm``, ``M_Nm``, ``N_Nm``
or actuator forces              ``f_<actuator>_N`` for every actuator of the vehicle (tau = B f)
==============================  ==========================================================

Time must increase, with steps equal to within 1 % (a log with gaps or jitter is refused
with the time where it happens: resample it first).
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from auvrac.core.errors import BadInputError
from auvrac.core.exported import file_sha256
from auvrac.core.vehicle_types import Vehicle

from .log_types import UNIFORM_TOLERANCE, Log, check_time

__all__ = ["Log", "read_log", "check_time", "CSV_COLUMNS", "UNIFORM_TOLERANCE", "BAG_SUFFIXES"]

#: A ROS 1 bag file, or a ROS 2 bag (its folder, or the storage file in it).
BAG_SUFFIXES = (".bag", ".db3", ".mcap")

#: Signal -> (column stem, accepted units and their factor to SI).
_LENGTH, _ANGLE = {"m": 1.0}, {"rad": 1.0, "deg": np.pi / 180}
_SPEED, _RATE = {"m/s": 1.0}, {"rad/s": 1.0, "deg/s": np.pi / 180}
_FORCE, _MOMENT = {"N": 1.0}, {"Nm": 1.0}
CSV_COLUMNS = {
    "t": {"s": 1.0},
    **{k: _LENGTH for k in ("x", "y", "z")}, **{k: _ANGLE for k in ("phi", "theta", "psi")},
    **{k: _SPEED for k in ("u", "v", "w")}, **{k: _RATE for k in ("p", "q", "r")},
    **{k: _FORCE for k in ("X", "Y", "Z")}, **{k: _MOMENT for k in ("K", "M", "N")},
}


def _column(path: Path, header: list[str], stem: str, units: dict) -> tuple[int, float]:
    for k, name in enumerate(header):
        base, _, unit = name.strip().partition("_")
        if base == stem:
            if not unit:
                raise BadInputError(f"{path}: column {name!r} states no unit",
                                    f"name it {stem}_{next(iter(units))} (units: {', '.join(units)})")
            if unit not in units:
                raise BadInputError(f"{path}: column {name!r} is in {unit!r}",
                                    f"give {stem} in {' or '.join(units)} ({stem}_{next(iter(units))})")
            return k, units[unit]
    raise BadInputError(f"{path}: no column {stem}_{next(iter(units))}",
                        f"add it (the columns: {', '.join(f'{s}_{next(iter(u))}' for s, u in CSV_COLUMNS.items())})")


def _forces(path: Path, header: list[str], data: np.ndarray, vehicle) -> np.ndarray:
    """tau (6, N) from X_N..N_Nm, or from f_<actuator>_N and the vehicle's B."""
    names = [h.strip() for h in header]
    if any(n.startswith("X_") for n in names) or vehicle is None or vehicle.actuators is None:
        cols = [_column(path, header, s, CSV_COLUMNS[s]) for s in ("X", "Y", "Z", "K", "M", "N")]
        return np.stack([data[:, k] * f for k, f in cols])
    missing = [a for a in vehicle.actuators.names if f"f_{a}_N" not in names]
    if missing:
        raise BadInputError(f"{path}: no body force (X_N .. N_Nm) and no actuator column f_{missing[0]}_N",
                            "give X_N, Y_N, Z_N, K_Nm, M_Nm, N_Nm or f_<name>_N for "
                            + ", ".join(vehicle.actuators.names))
    f = np.stack([data[:, names.index(f"f_{a}_N")] for a in vehicle.actuators.names])
    return vehicle.actuator_matrix() @ f                                   # Fossen 2021 eq. 11.4


def _read_csv(path: Path, vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if len(rows) < 2:
        raise BadInputError(f"{path}: no data rows", "give a header row and one row per sample")
    header = rows[0]
    try:
        data = np.array([[float(x) for x in row] for row in rows[1:] if row], float)
    except ValueError as exc:
        raise BadInputError(f"{path}: a value is not a number ({exc})", "give numbers only below the header") from None
    if data.ndim != 2 or data.shape[1] != len(header):
        raise BadInputError(f"{path}: rows of {data.shape[-1] if data.ndim == 2 else '?'} values under a header of "
                            f"{len(header)} columns", "give every row a value for every column")
    get = {s: _column(path, header, s, CSV_COLUMNS[s]) for s in CSV_COLUMNS if s not in ("X", "Y", "Z", "K", "M", "N")}
    vec = lambda stems: np.stack([data[:, get[s][0]] * get[s][1] for s in stems])  # noqa: E731
    t = data[:, get["t"][0]] * get["t"][1]
    return t, vec(("x", "y", "z", "phi", "theta", "psi")), vec(("u", "v", "w", "p", "q", "r")), \
        _forces(path, header, data, vehicle)


def read_log(path: str | os.PathLike, vehicle: Vehicle | None = None, topics: dict | None = None) -> Log:
    """Read a log: an auvrac result (``.nc``, ``.npz``), a CSV file or a ROS bag.

    Parameters
    ----------
    path : path
    vehicle : Vehicle, optional
        Its ``[actuators]`` turn CSV actuator forces into tau.
    topics : dict, optional
        For a bag: the topic map of :func:`~auvrac.runtime.bag_logs.read_bag`.

    Returns
    -------
    Log

    Raises
    ------
    BadInputError
        For a missing file, a column missing or without its unit, time that does not increase,
        gaps, or values that are not finite.
    """
    path = Path(path)
    if path.is_dir() or path.suffix in BAG_SUFFIXES:
        from .bag_logs import read_bag

        if not path.exists():
            raise BadInputError(f"{path} does not exist", "give a ROS 1 .bag file or a ROS 2 bag folder")
        return read_bag(path.parent if path.suffix in (".db3", ".mcap") else path, topics)
    if not path.is_file():
        raise BadInputError(f"{path} does not exist", "give a log file (.nc, .npz or .csv) or a bag")
    if path.suffix in (".nc", ".npz"):
        from .result_files import load_result

        r = load_result(path)
        t, eta, nu, tau = r.t, r["eta"], r["nu"], r["tau"]
    elif path.suffix == ".csv":
        t, eta, nu, tau = _read_csv(path, vehicle)
    else:
        raise BadInputError(f"{path}: logs are .nc or .npz (auvrac results) or .csv", "give one of those")
    check_time(path, np.asarray(t, float))
    for name, x in (("eta", eta), ("nu", nu), ("tau", tau)):
        if not np.all(np.isfinite(x)):
            k = int(np.nonzero(~np.all(np.isfinite(x), axis=0))[0][0])
            raise BadInputError(f"{path}: {name} is not finite at t = {t[k]:g} s", "remove or repair those rows")
    return Log(np.asarray(t, float), np.asarray(eta, float), np.asarray(nu, float), np.asarray(tau, float),
               str(path), file_sha256(path))
