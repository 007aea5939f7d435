"""The ``[thrusters]`` and ``[actuators]`` blocks of a vehicle file: the layout, the limits, the lag.

Read for :func:`auvrac.core.vehicle.parse_vehicle`; the format is in
``docs/formats.md``. A vehicle with thrusters gives each one's position and
direction (B = [e_i; r_i x e_i], Fossen 2021 eq. 11.4); ``[actuators]`` gives
forward and reverse limits per thruster, or per axis of tau without a layout.
"""

from __future__ import annotations

import numpy as np

from .strict_toml import TableReader
from .vehicle_types import Actuators, Thrusters, check_magnitude

__all__ = ["read_thrusters", "read_actuators", "AXIS_NAMES"]


def read_thrusters(table: TableReader) -> Thrusters:
    """The ``[thrusters]`` block: each thruster's name, position r_i (m) and direction e_i.

    Parameters
    ----------
    table : TableReader
    """
    names = table.strings("names", "thruster names")
    positions = np.array(table.matrix("positions", 3, "thruster positions r_i in body axes, m"))
    directions = np.array(table.matrix("directions", 3, "thrust directions e_i in body axes"))
    if not (len(names) == len(positions) == len(directions)):
        raise table.fail("positions", f"{len(names)} names, {len(positions)} positions and "
                         f"{len(directions)} directions", "give one position and direction per name")
    norms = np.linalg.norm(directions, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
    if bad.size:
        raise table.fail("directions", f"row {bad[0]} ({names[bad[0]]}) has length {norms[bad[0]]:.4f}",
                         "give unit vectors")
    table.finish()
    thrusters = Thrusters(names, positions, directions)
    rank = np.linalg.matrix_rank(thrusters.allocation(), tol=1e-6)
    if rank < 6:
        raise table.fail("directions", f"the allocation matrix has rank {rank} < 6",
                         "the paper's controller needs a fully actuated vehicle; check the layout")
    return thrusters


AXIS_NAMES = ("X", "Y", "Z", "K", "M", "N")


def _per_actuator(table: TableReader, key: str, m: int, what: str, required: bool = True,
                  nonnegative_only: bool = False) -> np.ndarray | None:
    """One number for every actuator, or one per actuator (m of them), each > 0 (or >= 0)."""
    raw = table.table.get(key)
    if raw is None:
        if required:
            table.number(key, what)            # raises the missing-key error
        return None
    if isinstance(raw, list):
        values = np.array(table.vector(key, m, what), dtype=float)
    else:
        values = np.full(m, table.number(key, what))
    bad = np.flatnonzero(values < 0 if nonnegative_only else values <= 0)
    if bad.size:
        raise table.fail(key, f"entry {bad[0]} is {values[bad[0]]:g}; {what} must be "
                         + (">= 0" if nonnegative_only else "> 0"), "give magnitudes (positive numbers)")
    return values


def read_actuators(table: TableReader, thrusters: Thrusters | None) -> Actuators:
    """The ``[actuators]`` block: limits per thruster (or per axis without a layout), lag and deadband.

    Parameters
    ----------
    table : TableReader
    thrusters : Thrusters or None
        The layout, if the file has one.
    """
    source = table.string("source", "where the limits come from")
    if thrusters is not None:
        if "axis_limits" in table.table:
            raise table.fail("axis_limits", "is for vehicles without a [thrusters] layout",
                             "give forward and reverse thrust limits per thruster instead")
        m, names, kind = len(thrusters.names), thrusters.names, "thrusters"
        forward = _per_actuator(table, "forward", m, "largest forward thrust, N")
        reverse = _per_actuator(table, "reverse", m, "largest reverse thrust (magnitude), N")
        stronger = table.boolean("reverse_above_forward", "accept reverse limits above the forward ones",
                                 required=False)
        worse = np.flatnonzero(reverse > forward)
        if worse.size and not stronger:
            k = int(worse[0])
            raise table.fail("reverse", f"{names[k]}'s reverse limit {reverse[k]:g} N is above its forward limit "
                             f"{forward[k]:g} N (a propeller is usually weaker in reverse)",
                             "check both; if it really is stronger in reverse, add `reverse_above_forward = true`")
    else:
        if "forward" in table.table or "reverse" in table.table:
            raise table.fail("forward", "needs a [thrusters] layout", "give axis_limits = [X, Y, Z, K, M, N] "
                             "(N, N m) for a vehicle without one, or add [thrusters]")
        m, names, kind = 6, AXIS_NAMES, "axes"
        limits = _per_actuator(table, "axis_limits", 6, "largest force or moment per axis, N and N m")
        forward = reverse = limits
    time_constant = table.number("time_constant", "first-order lag of the actuators, s", required=False,
                                 positive=True)
    deadband = _per_actuator(table, "deadband", m, "deadband, N", required=False, nonnegative_only=True)
    deadband = np.zeros(m) if deadband is None else deadband
    if np.any(deadband >= np.minimum(forward, reverse)):
        raise table.fail("deadband", "reaches an actuator's limit", "give a deadband below the limits")
    table.finish()
    for key, values in (("forward", forward), ("reverse", reverse), ("deadband", deadband)):
        for k, v in enumerate(values):
            check_magnitude(table.path, f"actuators.{key}[{k}]", v)
    return Actuators(kind, tuple(names), forward, reverse, time_constant, deadband, source)


