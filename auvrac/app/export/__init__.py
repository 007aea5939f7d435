"""Glue of `auvrac export`: the law from derive, its numbers from a scenario (runtime), the package.

- :func:`export_law`: the package (:mod:`~auvrac.app.export.package`), after the checks a
  vehicle's computer needs: a C prefix and a rate it can use, an output folder that holds
  nothing of the user's, and the sampled-gain bound of :mod:`~auvrac.app.export.sampled`
  over the scenario's continuous run;
- :func:`check_export`: whether a package is intact and still matches its vehicle and law;
- :func:`check_sampled`: the package's software-in-the-loop run at its rate, with the
  scenario's actuators and sensors, against the continuous run.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvrac.core.errors import BadInputError, OutputPathError
from auvrac.core.exported import changed_vehicle_file, file_sha256
from auvrac.core.laws import law_info
from auvrac.core.layout import Layout
from auvrac.core.vehicle import Vehicle, load_vehicle

if TYPE_CHECKING:
    from auvrac.runtime.closed_loop import ClosedLoop
    from auvrac.runtime.result import Result

from .package import check_package, check_prefix, package_files, write_package
from .sampled import SampledCheck, check_sampled_gain, gain_along

__all__ = ["export", "export_law", "check_export", "closed_loop_bandwidth", "RATE_RANGE", "UPDATE_SCHEMES",
           "sampled_gain", "check_sampled"]

#: Samples per period of the fastest closed-loop mode below which the rate draws a warning.
SAMPLES_PER_PERIOD = 10
#: Sampling rates export accepts, Hz (the example's loop counts rate x 5 s in a long).
RATE_RANGE = (0.1, 100_000.0)
#: ``--update``: how the package integrates the estimates (its params.update).
UPDATE_SCHEMES = {"euler": 0, "ab2": 1}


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
        if (sc.vehicle == vehicle.name and sc.controller.law == law and not sc.actuated and sc.sea is None
                and sc.guidance is None):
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


def _package_names(out: Path) -> set[str]:
    """The files the manifest in ``out`` says are an earlier package's (none if it has no readable one)."""
    import json

    try:
        manifest = json.loads((out / "manifest.json").read_text())
        return {*manifest["files_sha256"], "manifest.json"}
    except (OSError, ValueError, KeyError, TypeError):
        return set()


def _check_out(out: Path, prefix: str, overwrite: bool) -> None:
    """Refuse a folder inside the installed package; a package's files that exist unless ``overwrite``;
    and, even with it, files that are not an earlier package's (a Makefile or README of the user's)."""
    from auvrac.core.output_paths import check_outside_package

    check_outside_package(out, "folder for the exported package")
    if out.is_file():
        raise OutputPathError(f"{out} is a file", "give a folder for the package")
    existing = [name for name in package_files(prefix) if (out / name).exists()]
    if existing and not overwrite:
        raise OutputPathError(f"{out} already holds {', '.join(existing)}; nothing was written",
                              "give another --out, or --overwrite to replace an earlier package's files")
    foreign = [name for name in existing if name not in _package_names(out)]
    if foreign:
        raise OutputPathError(f"{out} holds {', '.join(foreign)}, which no earlier package there wrote; "
                              "nothing was written", "export into a folder of its own (--out DIR/package)")


def sampled_gain(loop: ClosedLoop, result: Result, rate: float, floor: bool) -> SampledCheck:
    """The sampled-gain check of :mod:`~auvrac.app.export.sampled` over a continuous run.

    Parameters
    ----------
    loop : ClosedLoop
        The scenario's closed loop (M0, K).
    result : Result
        Its continuous run.
    rate : float
        Sampling rate, Hz.
    floor : bool
        Whether the law's c(t) has a floor.
    """
    S_r = np.linalg.norm(result["S_r"], axis=0)
    g = gain_along(result["alpha_hat"].ravel(), result["beta_hat"].ravel(), S_r, result["c"].ravel())
    return check_sampled_gain(loop.M0, loop.K, rate, result.t, g, floor)


def _values(sc, loop, code, v: Vehicle, rate: float, update: str) -> dict:
    from auvrac.runtime.inputs import segments, time_grid

    p_layout = loop.bundle.layout("p")
    blocks = [b.name for b in Layout.from_json(code.manifest["layouts"]["p"]).blocks]
    p = np.concatenate([np.ravel(loop.p[p_layout.slice(b)]) for b in blocks])
    p_ref = np.concatenate([loop.p[p_layout.slice("ref.omega")], loop.p[p_layout.slice("ref.zeta")]])
    x_layout = loop.bundle.layout("x")
    setpoint = segments(sc, time_grid(sc.simulation.duration, sc.simulation.output_step))[0].setpoint
    return {"p": p, "p_ref": p_ref, "theta_hat0": x_layout.get(loop.x0, "theta_hat"),
            "alpha_hat0": float(x_layout.get(loop.x0, "alpha_hat")),
            "beta_hat0": float(x_layout.get(loop.x0, "beta_hat")), "eta0": sc.eta0, "setpoint": setpoint,
            "rate": float(rate), "scenario": sc.name, "vehicle": v.name, "allocation": _allocation(v),
            "update": UPDATE_SCHEMES[update]}


def export_law(vehicle: str | os.PathLike, law: str, out: str | os.PathLike, rate: float = 100.0,
               name: str | None = None, scenario: str | os.PathLike | None = None,
               cache: str | os.PathLike | None = None, overwrite: bool = False, update: str = "ab2",
               log: Callable[[str], None] | None = None) -> list[Path]:
    """Export ``law`` for ``vehicle`` as a C99 package in ``out``.

    Parameters
    ----------
    vehicle : str or path
    law : str
        A registered law.
    out : path
    rate : float
        Sampling rate, Hz (in :data:`RATE_RANGE`): of the example, and the rate the
        sampled-gain bound is checked at.
    name : str, optional
        C prefix (default ``<vehicle>_<law>``).
    scenario : str or path, optional
        Whose gains and filter fill ``PREFIX_params_default`` (default: the shipped
        scenario of this vehicle and law).
    cache : path, optional
    overwrite : bool
        Replace the files of a package already in ``out``.
    update : str
        ``ab2`` (Adams-Bashforth 2, the default: measured 18-70 times more accurate than Euler at
        50-200 Hz, tests/test_deployable.py) or ``euler``: how the package integrates the estimates.
    log : callable, optional
        Receives the sampled-gain check's text.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    BadInputError
        For a prefix, rate or update scheme that cannot be used, or a law with a floor on c(t) whose
        sampled gain on S passes the hold's stability limit over the scenario (the rate needed is in
        the fix).

    Warns
    -----
    UserWarning
        When the law's c(t) has no floor (its robust gain grows without bound), when such a law's gain
        passes the limit within the scenario (with the rate it would need), and when ``rate`` gives
        fewer than :data:`SAMPLES_PER_PERIOD` samples per period of the loop's fastest mode.
    """
    from auvrac.app.pipeline import ensure_scenario
    from auvrac.derive.exported_law import export_prefix, law_bundle
    from auvrac.derive.generate import generate
    from auvrac.runtime.closed_loop import build_closed_loop
    from auvrac.runtime.simulate import simulate

    info = law_info(law)
    if not (np.isfinite(rate) and RATE_RANGE[0] <= rate <= RATE_RANGE[1]):
        raise BadInputError(f"--rate {rate} Hz", f"give a sampling rate from {RATE_RANGE[0]:g} to "
                            f"{RATE_RANGE[1]:g} Hz, e.g. --rate 100")
    if update not in UPDATE_SCHEMES:
        raise BadInputError(f"--update {update!r}", f"give one of {', '.join(UPDATE_SCHEMES)}")
    v = load_vehicle(vehicle)
    prefix = check_prefix(name or export_prefix(v.name, law))
    out = Path(out)
    _check_out(out, prefix, overwrite)
    sc = _scenario_for(v, law, scenario)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, law=law))
    ensure_scenario(sc, cache=cache, vehicle=v)
    loop = build_closed_loop(sc, cache)
    floor = bool(loop.law.get("c_floor"))
    if not floor:
        warnings.warn(f"{law}: c(t) = delta exp(-sigma t) decays to 0, so the robust and adaptive gains "
                      "beta_hat^2 / c and alpha_hat^2 ||S_r||^2 / c grow without bound: sampled at any rate the "
                      "loop eventually diverges. Export the law's -floor variant (c_min > 0) for a vehicle",
                      stacklevel=2)
    check = sampled_gain(loop, simulate(sc, closed_loop=loop), rate, floor)
    if log is not None:
        log(check.text)
    if not check.ok and floor:          # a law meant for sampling, at a rate where its bounded gain is too high
        raise BadInputError(f"{law} sampled at {rate:g} Hz: {check.text}",
                            f"export with --rate {np.ceil(check.needed_hz * 1.25):g} or faster, or a larger c_min")
    if not check.ok:
        warnings.warn(f"{law} sampled at {rate:g} Hz passes the hold's stability limit within the scenario: "
                      f"sample at {np.ceil(check.needed_hz * 1.25):g} Hz or faster for it, or use {law}-floor",
                      stacklevel=2)
    bandwidth = closed_loop_bandwidth(loop.M0, loop.K, loop.p[loop.bundle.layout("p").slice("ref.omega")])
    if rate < SAMPLES_PER_PERIOD * bandwidth / (2 * np.pi):
        warnings.warn(f"{rate:g} Hz is slow for this loop: its fastest mode is {bandwidth:.3g} rad/s "
                      f"({bandwidth / (2 * np.pi):.3g} Hz); sample at {SAMPLES_PER_PERIOD} times that or faster",
                      stacklevel=2)
    code = generate(law_bundle(v, info.name, prefix))
    provenance = {"vehicle_file": str(v.path), "vehicle_file_sha256": file_sha256(v.path),
                  "bandwidth_rad_s": bandwidth, "sampled_gain": dataclasses.asdict(check)}
    from auvrac.core.output_lock import hold_folder

    with hold_folder(out, f"export {prefix}", beside=True):   # the package folder holds the package only
        _check_out(out, prefix, overwrite)        # again: the folder may have changed while the loop ran
        return write_package(out, prefix, code, _values(sc, loop, code, v, rate, update), provenance)


def _allocation(vehicle: Vehicle) -> dict:
    """The exported allocation: P = W B^T (B W B^T)^-1, W = diag(fmax^2), and the limits.

    Without an ``[actuators]`` block: one unlimited actuator per axis (thrust = tau).
    """
    act = vehicle.actuators
    if act is None:
        return {"P": np.eye(6), "forward": np.full(6, np.inf), "reverse": np.full(6, np.inf),
                "names": ["X", "Y", "Z", "K", "M", "N"], "kind": "axes, unlimited (no [actuators] block)"}
    B = vehicle.actuator_matrix()
    W = np.diag(np.maximum(act.forward, act.reverse) ** 2)
    P = W @ B.T @ np.linalg.inv(B @ W @ B.T)                       # Fossen 2021 eq. 11.13, weighted
    return {"P": P, "forward": act.forward, "reverse": act.reverse, "names": list(act.names), "kind": act.kind}


def check_export(folder: str | os.PathLike) -> tuple[bool, list[str]]:
    """Whether the package in ``folder`` is intact and matches today's vehicle file and law.

    Parameters
    ----------
    folder : path

    Returns
    -------
    (bool, list of str)
        True when it does; the reasons when it does not.

    Raises
    ------
    BadInputError
        If ``folder`` holds no package.
    """
    from auvrac.core.errors import ForeignCodeError
    from auvrac.derive.exported_law import law_bundle
    from auvrac.derive.generate import generate

    try:
        man = check_package(folder)
    except ForeignCodeError as exc:
        return False, [exc.problem]
    reasons = []
    path = man.get("vehicle_file", "")
    changed = changed_vehicle_file(path, man.get("vehicle_file_sha256"))
    if changed:
        reasons.append(changed)
    try:
        code = generate(law_bundle(load_vehicle(path), man["law"]["name"], man["package"]))
        if code.manifest["hash"] != man["code_sha256"]:
            reasons.append("the law's generated code differs from the package's (the law or the model changed)")
    except (OSError, ValueError) as exc:
        reasons.append(f"cannot regenerate the law: {exc}")
    return not reasons, reasons


def check_sampled(folder: str | os.PathLike, scenario: str | os.PathLike | None = None,
                  cache: str | os.PathLike | None = None, precision: str = "double") -> dict:
    """The package's software-in-the-loop run at its rate against the continuous run of its scenario.

    The scenario's actuators (limits, lag, the package's own allocation) and sensors (noise, delay)
    are on in the sampled loop (:func:`auvrac.runtime.sil.simulate_sil`).

    Parameters
    ----------
    folder : path
        An exported package.
    scenario : str or path, optional
        Default: the scenario it was exported from (by name, among the shipped ones).
    cache : path, optional
    precision : str
        ``double`` or ``float``: which build of the package runs.

    Returns
    -------
    dict
        ``rate_hz``, ``status``, ``message``, ``largest_difference`` (per axis, m and rad),
        ``error_after_settling`` (continuous and sampled, per axis), the results ``continuous`` and ``sil``.
    """
    from auvrac.runtime.controller import Controller
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.sil import simulate_sil
    from auvrac.runtime.simulate import simulate

    man = check_package(folder)
    sc = load_scenario(scenario or man["scenario"])
    ctl = Controller(folder, precision=precision)
    rate = float(man["rate_hz"])
    ref = simulate(sc, cache=cache)
    sil = simulate_sil(sc, ctl, rate, cache=cache)
    common = np.arange(0, min(ref.t[-1], sil.t[-1]) + 1e-9, max(sc.simulation.output_step, 1.0 / rate))
    a = np.round(common / sc.simulation.output_step).astype(int)
    b = np.round(common * rate).astype(int)
    diff = np.abs(ref["eta"][:, a] - sil["eta"][:, b]).max(axis=1)
    settle = min(20.0, 0.2 * sc.simulation.duration)
    after = lambda r: np.abs(r["e"][:, r.t >= settle]).max(axis=1)  # noqa: E731
    return {"rate_hz": rate, "status": sil.status, "message": sil.message, "largest_difference": diff,
            "error_after_settling": {"continuous": after(ref), "sil": after(sil)}, "continuous": ref, "sil": sil}


#: The facade name of :func:`export_law`.
export = export_law
