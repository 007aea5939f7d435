"""FMUs driven from Python through fmpy's FMI 2.0 classes: the plant integrated by SciPy
between communication points, the law stepped at each, and the two coupled as a vehicle's
computer and its vehicle are (the command held over each period)."""

from __future__ import annotations

import ctypes

import numpy as np


class PlantFMU:
    """A Model Exchange FMU of auvrac's plant, x = [eta; nu (; actuator forces)], integrated with SciPy's DOP853."""

    def __init__(self, path, tau0=(0.0,) * 6, p: dict | None = None) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Model

        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.nx = len(md.derivatives)
        self.fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.modelExchange.modelIdentifier, instanceName="plant")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        if p:
            self.fmu.setReal([self.vr[k] for k in p], list(p.values()))
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.fmu.enterContinuousTimeMode()
        self._x, self._dx = (ctypes.c_double * self.nx)(), (ctypes.c_double * self.nx)()
        self.actuated = "thrust_cmd[1]" in self.vr
        if not self.actuated:
            self.set_tau(tau0)

    def set(self, base: str, values) -> None:
        """Set the inputs ``base[1..n]``."""
        values = np.asarray(values, float)
        self.fmu.setReal([self.vr[f"{base}[{k + 1}]"] for k in range(values.size)], list(values))

    def set_tau(self, tau) -> None:
        self.set("tau", tau)

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        self._x[:] = list(x)
        self.fmu.setTime(t)
        self.fmu.setContinuousStates(self._x, self.nx)
        self.fmu.getDerivatives(self._dx, self.nx)
        return np.array(self._dx[:])

    def advance(self, t0: float, t1: float, x0: np.ndarray, rtol: float = 1e-11, atol: float = 1e-11) -> np.ndarray:
        from scipy.integrate import solve_ivp

        sol = solve_ivp(self.rhs, (t0, t1), x0, method="DOP853", rtol=rtol, atol=atol)
        return sol.y[:, -1]


class LawFMU:
    """A Co-Simulation FMU of auvrac's law."""

    def __init__(self, path) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(path))
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="law")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.n_act = sum(1 for v in md.modelVariables if v.name.startswith("thrust["))

    def _names(self, base: str, n: int = 6) -> list[int]:
        return [self.vr[f"{base}[{k + 1}]"] for k in range(n)]

    def step(self, t: float, h: float, eta, nu, eta_des, eta_des_dot, eta_des_ddot, saturated=0.0) -> dict:
        values = np.r_[eta, nu, eta_des, eta_des_dot, eta_des_ddot, saturated]
        refs = [*self._names("eta"), *self._names("nu"), *self._names("eta_des"), *self._names("eta_des_dot"),
                *self._names("eta_des_ddot"), self.vr["saturated_in"]]
        self.fmu.setReal(refs, list(values))
        self.fmu.doStep(t, h)
        return {"tau": np.array(self.fmu.getReal(self._names("tau"))),
                "thrust": np.array(self.fmu.getReal(self._names("thrust", self.n_act))),
                "saturated": self.fmu.getInteger([self.vr["saturated"]])[0]}


def cosimulate(law: LawFMU, plant: PlantFMU, sil) -> np.ndarray:
    """The law FMU and the plant FMU coupled on the sampling grid of a SIL result ``sil``.

    At each sample the law reads the plant's state and the reference of the SIL run's filter
    (an input to the loop, the same in both), its thrust is held over the period into the
    plant (as actuator commands when the plant FMU has actuators), which is integrated to the
    next sample; ``saturated`` goes back at the next one.

    Returns
    -------
    ndarray (nx, N)
        The plant FMU's states at the samples ([eta; nu], then the actuator forces if any).
    """
    names = list(sil.state_names)
    Y = sil.y
    block = {b: [names.index(f"{b}[{k}]") for k in range(6)] for b in ("filter", "filter_dot", "filter_ddot")}
    x = np.r_[Y[:12, 0], np.zeros(plant.nx - 12)]
    path, saturated = [x], 0.0
    for k in range(sil.t.size - 1):
        h = sil.t[k + 1] - sil.t[k]
        out = law.step(sil.t[k], h, x[:6], x[6:12], *(Y[block[b], k] for b in block), saturated)
        saturated = float(out["saturated"])
        plant.set("thrust_cmd" if plant.actuated else "tau", out["thrust"])
        x = plant.advance(sil.t[k], sil.t[k + 1], x)
        path.append(x)
    return np.array(path).T
