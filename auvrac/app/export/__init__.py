"""Glue of `auvrac export`: the law from derive, its numbers from a scenario (runtime), the package.

With :mod:`auvrac.app.cli`, :mod:`auvrac.app.pipeline` and :mod:`auvrac.app.study`, one of
the modules that import both stages.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import warnings
from pathlib import Path

import numpy as np

from auvrac.app.export.package import check_package, write_package
from auvrac.core.errors import BadInputError
from auvrac.core.laws import law_info
from auvrac.core.layout import Layout
from auvrac.core.vehicle import Vehicle, load_vehicle

__all__ = ["export", "export_law", "check_export", "closed_loop_bandwidth"]

#: Samples per period of the fastest closed-loop mode below which the rate draws a warning.
SAMPLES_PER_PERIOD = 10


def _scenario_for(vehicle: Vehicle, law: str, scenario):
    from auvrac.runtime.scenario import load_scenario, shipped_scenarios

    if scenario is not None:
        sc = load_scenario(scenario)
        if load_vehicle(sc.vehicle).name != vehicle.name:
            raise BadInputError(f"scenario {sc.name!r} is for vehicle {load_vehicle(sc.vehicle).name!r}, "
                                f"not {vehicle.name!r}", "give a scenario of this vehicle")
        return sc
    for name in shipped_scenarios():
        sc = load_scenario(name)
        if sc.vehicle == vehicle.name and sc.controller.law == law and not sc.actuated:
            return sc
    raise BadInputError(f"no shipped scenario runs {vehicle.name} under {law}, so there are no gains to export",
                        "give --scenario FILE.toml with [plant] vehicle and [controller] law and gains")


def closed_loop_bandwidth(M0: np.ndarray, K: np.ndarray, omega_ref: np.ndarray) -> float:
    """The fastest mode of the nominal loop, rad/s.

    Parameters
    ----------
    M0 : ndarray (6, 6)
        Nominal inertia: M0 S_dot = -K S has the rates eig(M0^-1 K).
    K : ndarray (6, 6)
        Gain.
    omega_ref : ndarray (6,)
        Reference filter bandwidths, rad/s (and e_dot = -e + S adds the rate 1).
    """
    s_modes = np.linalg.eigvals(np.linalg.solve(M0, K)).real
    return float(max(s_modes.max(), 1.0, np.max(omega_ref)))


def export_law(vehicle: str | os.PathLike, law: str, out: str | os.PathLike, rate: float = 100.0,
               name: str | None = None, scenario=None, cache=None) -> list[Path]:
    """Export ``law`` for ``vehicle`` as a C99 package in ``out``.

    Parameters
    ----------
    vehicle : str or path
    law : str
        A registered law.
    out : path
    rate : float
        Sampling rate of the example and the recommended rate, Hz (> 0).
    name : str, optional
        C prefix (default ``<vehicle>_<law>``).
    scenario : str or path, optional
        Whose gains and filter fill ``PREFIX_params_default`` (default: the shipped
        scenario of this vehicle and law).
    cache : path, optional

    Returns
    -------
    list of Path
        The files written.

    Warns
    -----
    UserWarning
        When ``rate`` gives fewer than :data:`SAMPLES_PER_PERIOD` samples per period
        of the loop's fastest mode (:func:`closed_loop_bandwidth`).
    """
    from auvrac.app.pipeline import ensure_for
    from auvrac.derive.exported_law import export_prefix, law_bundle
    from auvrac.derive.generate import generate
    from auvrac.runtime.closed_loop import build_closed_loop
    from auvrac.runtime.inputs import segments, time_grid

    info = law_info(law)
    if not (rate > 0 and np.isfinite(rate)):
        raise BadInputError(f"--rate {rate} Hz", "give a positive sampling rate in Hz, e.g. --rate 100")
    v = load_vehicle(vehicle)
    prefix = name or export_prefix(v.name, law)
    if not prefix.isidentifier() or not prefix.isascii():
        raise BadInputError(f"--name {prefix!r} is not a C identifier", "use letters, digits and '_'")
    sc = _scenario_for(v, law, scenario)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, law=law))
    ensure_for(v, law, cache=cache)
    loop = build_closed_loop(sc, cache)
    code = generate(law_bundle(v, info.name, prefix))
    p_layout = loop.loop.layout("p")
    blocks = [b.name for b in Layout.from_json(code.manifest["layouts"]["p"]).blocks]
    p = np.concatenate([np.ravel(loop.p[p_layout.slice(b)]) for b in blocks])
    p_ref = np.concatenate([loop.p[p_layout.slice("ref.omega")], loop.p[p_layout.slice("ref.zeta")]])
    bandwidth = closed_loop_bandwidth(loop.M0, loop.K, loop.p[p_layout.slice("ref.omega")])
    if rate < SAMPLES_PER_PERIOD * bandwidth / (2 * np.pi):
        warnings.warn(f"{rate:g} Hz is slow for this loop: its fastest mode is {bandwidth:.3g} rad/s "
                      f"({bandwidth / (2 * np.pi):.3g} Hz); sample at {SAMPLES_PER_PERIOD} times that or faster",
                      stacklevel=2)
    x_layout = loop.loop.layout("x")
    setpoint = segments(sc, time_grid(sc.run.duration, sc.run.output_step))[0].setpoint
    values = {"p": p, "p_ref": p_ref, "theta_hat0": x_layout.get(loop.x0, "theta_hat"),
              "alpha_hat0": float(x_layout.get(loop.x0, "alpha_hat")),
              "beta_hat0": float(x_layout.get(loop.x0, "beta_hat")), "eta0": sc.eta0, "setpoint": setpoint,
              "rate": float(rate), "scenario": sc.name, "vehicle": v.name, "allocation": _allocation(v)}
    provenance = {"vehicle_file": str(v.path), "vehicle_file_sha256": _file_sha(v.path),
                  "bandwidth_rad_s": bandwidth}
    return write_package(out, prefix, code, values, provenance)


def _allocation(vehicle: Vehicle) -> dict:
    """The exported allocation: P = W B^T (B W B^T)^-1, W = diag(fmax^2), and the limits.

    Without an ``[actuators]`` block: one unlimited actuator per axis (thrust = tau).
    """
    act = vehicle.actuators
    if act is None:
        return {"P": np.eye(6), "forward": np.full(6, 1e300), "reverse": np.full(6, 1e300),
                "names": ["X", "Y", "Z", "K", "M", "N"], "kind": "axes, unlimited (no [actuators] block)"}
    B = vehicle.actuator_matrix()
    W = np.diag(np.maximum(act.forward, act.reverse) ** 2)
    P = W @ B.T @ np.linalg.inv(B @ W @ B.T)                       # Fossen 2021 eq. 11.13, weighted
    return {"P": P, "forward": act.forward, "reverse": act.reverse, "names": list(act.names), "kind": act.kind}


def _file_sha(path) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""


def check_export(folder: str | os.PathLike) -> tuple[bool, list[str]]:
    """Whether the package in ``folder`` matches today's vehicle file and law.

    Returns
    -------
    (bool, list of str)
        True when it does; the reasons when it does not.
    """
    from auvrac.derive.exported_law import law_bundle
    from auvrac.derive.generate import generate

    man = check_package(folder)
    reasons = []
    path = man.get("vehicle_file", "")
    if _file_sha(path) != man.get("vehicle_file_sha256"):
        reasons.append(f"the vehicle file {path} changed since the export (or is gone)")
    try:
        code = generate(law_bundle(load_vehicle(path), man["law"]["name"], man["package"]))
        if code.manifest["hash"] != man["code_sha256"]:
            reasons.append("the law's generated code differs from the package's (the law or the model changed)")
    except (OSError, ValueError) as exc:
        reasons.append(f"cannot regenerate the law: {exc}")
    return not reasons, reasons


#: The facade name of :func:`export_law`.
export = export_law
