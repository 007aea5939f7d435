"""Software in the loop: the exported controller (C, through ctypes) at its sampling rate, the plant continuous.

The sampled loop is the deployed one:

- the controller reads the measurements a vehicle's computer gets: the state
  ``[sensors] delay`` ago plus noise (:mod:`~auvrac.runtime.sensors`);
- it tracks the reference its own filter would give, the loop's reference
  filter integrated with the plant (eta_des and its derivatives at each sample);
- its actuator forces (``thrust``: its own allocation, clipped to the limits)
  go, held over the period, into the vehicle's actuators as configured (the
  lag, when the vehicle file gives one; the limits), and their force into the
  plant. A vehicle without an ``[actuators]`` block gets one ideal actuator per
  axis (no limit, no lag), so the force is the command;
- ``saturated`` goes back to the controller at the next sample, as on a vehicle;
- disturbance and current act continuously.

The output grid is the controller's sampling grid. With a period dt and no
noise or delay, the trajectory differs from the continuous loop's by O(dt)
(the hold delays the force by dt/2 on average).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from auvrac.core.errors import ScenarioError
from auvrac.core.vehicle import Vehicle, load_vehicle, with_ideal_actuators

from .allocation import Allocation
from .closed_loop import build_closed_loop
from .controller import Controller
from .result import Result
from .scenario import Scenario
from .sensors import Measurements
from .simulate import simulate

__all__ = ["simulate_sil", "sil_vehicle"]


def sil_vehicle(scenario: Scenario) -> Vehicle:
    """The vehicle the sampled loop runs: the scenario's, with ideal per-axis actuators if it has none.

    Parameters
    ----------
    scenario : Scenario
    """
    vehicle = load_vehicle(scenario.vehicle)
    return vehicle if vehicle.actuators is not None else with_ideal_actuators(vehicle)


def _check(scenario: Scenario, controller: Controller, rate_hz: float) -> None:
    if not (rate_hz > 0 and np.isfinite(rate_hz)):
        raise ScenarioError(scenario.path, "--controller-rate", f"{rate_hz} Hz", "give a positive rate")
    if scenario.reference.sines:
        raise ScenarioError(scenario.path, "reference.sines", "the exported reference filter has no multi-sine",
                            "run software in the loop on a set-point scenario")
    man = controller.manifest
    vehicle = load_vehicle(scenario.vehicle).name
    if man["vehicle"] != vehicle or man["law"]["name"] != scenario.controller.law:
        raise ScenarioError(scenario.path, "plant.vehicle", f"the package {man['package']} is {man['law']['name']} "
                            f"for {man['vehicle']}, the scenario runs {scenario.controller.law} on {vehicle}",
                            "export the scenario's law for its vehicle (auvrac export VEHICLE --law LAW "
                            "--scenario FILE --out DIR), or give that package")


def simulate_sil(scenario: Scenario, controller: Controller, rate_hz: float,
                 cache: str | os.PathLike | None = None) -> Result:
    """Run ``scenario`` with ``controller`` sampled at ``rate_hz`` against the continuous plant.

    Parameters
    ----------
    scenario : Scenario
        Its ``[sensors]`` (noise, delay) act on what the controller reads.
    controller : Controller
        An exported package of this scenario's vehicle and law (`auvrac export`).
    rate_hz : float
        Sampling rate, Hz; the run's duration must be a whole number of periods.
    cache : path, optional

    Returns
    -------
    Result
        Like :func:`~auvrac.runtime.simulate.simulate`'s, on the sampling grid; ``tau`` is the
        force the plant received, ``theta_hat_exported`` the exported controller's estimates,
        ``tau_exported`` the force it commanded.

    Raises
    ------
    ScenarioError
        If the package is for another vehicle or law, the duration or an onset is not on the
        sampling grid, or the reference has sines.
    """
    _check(scenario, controller, rate_hz)
    sc = dataclasses.replace(scenario, actuated=True).replace_run(output_step=1.0 / rate_hz)
    loop = build_closed_loop(sc, cache, vehicle=sil_vehicle(scenario))
    x_layout = loop.bundle.layout("x")
    B = loop.allocator.B
    controller.reset()
    dt = 1.0 / rate_hz
    measure = Measurements(scenario.sensors, dt)
    estimates, commanded = [], []
    last = {"saturated": 0.0}

    # the blocks the package reads, each a vector of six: views of the state by their slices
    eta_, nu_, r_, r_dot, r_ddot = (x_layout.slice(b) for b in ("eta", "nu", "filter", "filter_dot", "filter_ddot"))

    def commander(t: float, x: np.ndarray) -> Allocation:
        eta, nu = measure(x[eta_], x[nu_])
        out = controller.step(eta, nu, x[r_], x[r_dot], x[r_ddot], dt, last["saturated"])
        if out["status"] != 0:
            raise RuntimeError(f"the exported controller returned {out['status']} at t = {t:g} s")
        last["saturated"] = 1.0 if out["saturated"] else 0.0
        estimates.append(controller.theta_hat)
        commanded.append(out["tau"])
        f = out["thrust"]
        at_limit = (f >= loop.allocator.hi * (1 - 1e-12)) | (f <= loop.allocator.lo * (1 - 1e-12))
        return Allocation(f, B @ f, at_limit, not out["saturated"])

    loop.hold(commander)
    result = simulate(sc, closed_loop=loop)
    n = result.t.size
    result.signals["theta_hat_exported"] = np.array(estimates[:n]).T if estimates else np.zeros((0, 0))
    result.signals["tau_exported"] = np.array(commanded[:n]).T if commanded else np.zeros((6, 0))
    result.metadata["sil"] = {"rate_hz": rate_hz, "package": controller.prefix, "precision": controller.precision,
                              "law": controller.manifest["law"]["name"],
                              "sensors": {"eta_std": scenario.sensors.eta_std.tolist(),
                                          "nu_std": scenario.sensors.nu_std.tolist(),
                                          "delay_s": measure.lag * dt, "seed": scenario.sensors.seed}}
    return result
