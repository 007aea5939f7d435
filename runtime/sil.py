"""Software in the loop: the exported controller (C, through ctypes) at its sampling rate, the plant continuous.

The plant is the scenario's closed-loop bundle with actuators, with the lag
switched off, so the force on the plant is exactly what the exported
controller commanded at the last sample, held (zero-order hold) until the
next: tau for per-axis actuators, B^+ tau (B f = tau, no limits) for
thrusters. The reference the controller tracks is the bundle's own reference
filter, integrated with the plant (eta_des, its rate and acceleration read from
the filter's state at each sample), as a user's guidance would feed it.
Disturbance and current act continuously, as in the simulated loop. The
output grid is the controller's sampling grid.

With a sampling period dt the trajectory differs from the continuous loop's
by O(dt) (the hold delays the force by dt/2 on average, and the estimates
advance by Euler steps): halving dt halves the difference.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from .allocation import Allocation
from .closed_loop import build_closed_loop
from .controller import Controller
from .result import Result
from .scenario import Scenario
from .simulate import simulate

__all__ = ["simulate_sil"]


def simulate_sil(scenario: Scenario, controller: Controller, rate_hz: float,
                 cache: str | os.PathLike | None = None) -> Result:
    """Run ``scenario`` with ``controller`` sampled at ``rate_hz`` against the continuous plant.

    Parameters
    ----------
    scenario : Scenario
        Its vehicle needs an ``[actuators]`` block (its limits are not applied).
    controller : Controller
        An exported package of this vehicle and law (`auvrac export`).
    rate_hz : float
        Sampling rate, Hz; the run's duration must be a whole number of periods.
    cache : path, optional

    Returns
    -------
    Result
        Like :func:`~auvrac.runtime.simulate.simulate`'s, on the sampling grid; ``tau`` is the
        force the plant received, ``theta_hat_exported`` the exported controller's estimates.

    Raises
    ------
    ScenarioError
        If the duration or an onset is not on the sampling grid, or the reference has sines.
    """
    from auvrac.core.errors import ScenarioError

    if not rate_hz > 0:
        raise ScenarioError(scenario.path, "--controller-rate", f"{rate_hz} Hz", "give a positive rate")
    if scenario.reference.sines:
        raise ScenarioError(scenario.path, "reference.sines", "the exported reference filter has no multi-sine",
                            "run software in the loop on a set-point scenario")
    sc = dataclasses.replace(scenario, actuated=True).replace_run(output_step=1.0 / rate_hz, method="bdf")
    loop = build_closed_loop(sc, cache)
    p_layout, x_layout = loop.loop.layout("p"), loop.loop.layout("x")
    loop.p = loop.p.copy()
    loop.p[p_layout.slice("act.lag")] = 0.0               # the force is the command: a pure hold
    B = loop.allocator.B
    B_pinv = np.linalg.pinv(B)
    controller.reset()
    dt = 1.0 / rate_hz
    estimates = []

    def commander(t: float, x: np.ndarray) -> Allocation:
        out = controller.step(x_layout.get(x, "eta"), x_layout.get(x, "nu"), x_layout.get(x, "filter"),
                              x_layout.get(x, "filter_dot"), x_layout.get(x, "filter_ddot"), dt)
        if out["status"] != 0:
            raise RuntimeError(f"the exported controller returned {out['status']} at t = {t:g} s")
        estimates.append(controller.theta_hat)
        f = B_pinv @ out["tau"]                 # B f = tau exactly (B has full rank 6)
        return Allocation(f, B @ f, np.zeros(f.size, bool), True)

    loop.hold(commander)
    result = simulate(sc, closed_loop=loop)
    n = result.t.size
    est = np.array(estimates[:n]).T if estimates else np.zeros((controller.n_theta, 0))
    result.signals["theta_hat_exported"] = est
    result.metadata["sil"] = {"rate_hz": rate_hz, "package": controller.prefix,
                              "law": controller.manifest["law"]["name"]}
    return result
