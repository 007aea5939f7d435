"""A run's result as an xarray Dataset (netCDF, CF conventions), and back, exactly.

The same layout as a campaign's dataset (:mod:`~auvrac.runtime.campaign`), which adds the
``run`` dimension: the time dimension first in every array; named component dimensions
(``dof`` for the six axes x, y, z, roll, pitch, yaw, ``parameter`` for the adapted
parameters, ``state`` for the closed-loop state); angles in radians, as the file's
``angles`` attribute says; each variable's ``units`` and ``long_name``. The run's
metadata, statistics and status are attributes (JSON where nested).

:func:`~auvrac.runtime.result_files.load_result` gives back the :class:`~auvrac.runtime.result.Result` that
:func:`~auvrac.runtime.simulate.simulate` returned: every array equal bit for bit, the
metadata, status, message, statistics and failure as they were.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import xarray as xr

    from .result import Result

__all__ = ["to_dataset", "json_default", "DOF", "SIGNAL_UNITS"]

#: The six axes of eta and tau, in order.
DOF = ("x", "y", "z", "roll", "pitch", "yaw")
_ETA = "m (x, y, z), rad (roll, pitch, yaw)"
_RATE = "m/s (x, y, z), rad/s (roll, pitch, yaw)"
_ACC = "m/s^2 (x, y, z), rad/s^2 (roll, pitch, yaw)"
_FORCE = "N (x, y, z), N m (roll, pitch, yaw)"
#: Units and long names of the signals (CF ``units`` and ``long_name``); others get "see layouts".
SIGNAL_UNITS = {
    "eta": (_ETA, "pose in the earth frame (NED), Euler angles zyx"),
    "nu": ("m/s (u, v, w), rad/s (p, q, r)", "body-frame velocities"),
    "eta_des": (_ETA, "reference pose"), "eta_des_dot": (_RATE, "reference rate"),
    "eta_des_ddot": (_ACC, "reference acceleration"),
    "e": (_ETA, "tracking error eta_des - eta, yaw wrapped into (-pi, pi]"), "e_dot": (_RATE, "its rate"),
    "S": (_RATE, "S = e_dot + e"), "S_r": (_ACC, "S_r = eta_des_ddot + e_dot"),
    "tau": (_FORCE, "body-frame force on the plant"), "tau_cmd": (_FORCE, "body-frame force commanded"),
    "tau_eta": (_FORCE, "earth-frame force of the law (paper eq. 6)"), "d": (_FORCE, "earth-frame disturbance"),
    "theta_hat": ("SI of each parameter", "estimates Theta_hat"), "theta_true": ("SI of each parameter",
                                                                                 "the plant's values"),
    "theta_nominal": ("SI of each parameter", "the model's values"),
    "alpha_hat": ("N m", "estimate alpha_hat"), "beta_hat": ("N", "estimate beta_hat"),
    "V": ("J", "Lyapunov function V"), "bound": ("W", "the theorem's bound on V_dot"), "c": ("W", "c(t)"),
    "thrust": ("N (N m for moment axes)", "actuator forces acting"),
    "command": ("N (N m for moment axes)", "actuator commands"),
    "cross_track": ("m", "cross-track error on the guidance leg (> 0: right of it)"),
    "along_track": ("m", "distance along the guidance leg"),
    "along_error": ("m", "how far the along-path point is ahead of the vehicle"),
    "psi_los": ("rad", "the (I)LOS heading"),
    "v_w": ("m/s", "the waves' orbital velocity at the vehicle, NED"),
    "elevation": ("m", "surface elevation above the vehicle (up)"),
    "tau_fluid": (_FORCE, "the fluid's force on the body (waves, current: added mass, Froude-Krylov, damping)"),
}


def _dims(name: str, shape: tuple[int, ...], n_theta: int, n_x: int) -> tuple[str, ...]:
    """Dimension names of a signal's component axes (``shape`` without time), named by their size."""
    out = []
    sixes = 0
    for k, size in enumerate(shape):
        if size == 6:
            out.append("dof" if sixes == 0 else f"dof_{sixes + 1}")
            sixes += 1
        elif size == n_theta and name.startswith("theta"):
            out.append("parameter")
        elif size == n_x and name == "y":
            out.append("state")
        else:
            out.append(f"{name}_{k}")
    return tuple(out)


def _time_axis(shape: tuple[int, ...], n_t: int) -> int | None:
    """Which axis of a signal is time: the last if it has the length of t, else the first, else none."""
    if shape and shape[-1] == n_t:
        return len(shape) - 1
    if shape and shape[0] == n_t:
        return 0
    return None


def to_dataset(result: Result) -> xr.Dataset:
    """The result as a Dataset (every signal computed first).

    Parameters
    ----------
    result : Result
        A run (:class:`~auvrac.runtime.result.Result`).

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    result.compute_all()
    n_theta = len(result.metadata.get("adapted", [])) or -1
    n_x = result.y.shape[0]
    variables = {}
    for name, value in {"y": result.y, **result.signals}.items():
        value = np.asarray(value)
        units, long_name = SIGNAL_UNITS.get(name, ("see the layouts in the result's code manifest", name))
        attrs = {"units": units, "long_name": long_name}
        axis = _time_axis(value.shape, result.t.size)
        if axis is None:                                               # a constant of the run (theta_true)
            variables[name] = xr.Variable(_dims(name, value.shape, n_theta, n_x), value, attrs)
            continue
        # the Result's own layout (vectors (6, N), matrices (N, 6, 6)) is kept in an attribute
        attrs["auvrac_time_axis"] = axis
        value = np.moveaxis(value, axis, 0)
        variables[name] = xr.Variable(("time", *_dims(name, value.shape[1:], n_theta, n_x)), value, attrs)
    coords = {"time": ("time", result.t, {"units": "s", "long_name": "time since the run started"}),
              "dof": ("dof", list(DOF))}
    if n_theta > 0:
        coords["parameter"] = ("parameter", list(result.metadata["adapted"]))
    if result.state_names:
        coords["state"] = ("state", list(result.state_names))
    attrs = {"Conventions": "CF-1.10", "title": f"auvrac run of {result.metadata['scenario']['name']}",
             "angles": "rad", "status": int(result.status), "message": result.message,
             **{key: json.dumps(getattr(result, key), default=json_default)
                for key in ("metadata", "stats", "failure")}}
    return xr.Dataset(variables, coords=coords, attrs=attrs)


def json_default(value: object) -> object:
    """``json.dumps``'s ``default`` for NumPy arrays and scalars (as lists and Python numbers).

    Parameters
    ----------
    value : object
        What ``json`` cannot serialise by itself.
    """
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot serialise {type(value).__name__}")
