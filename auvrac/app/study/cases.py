"""The study's cases: which shipped scenarios, which baselines and campaigns, the parts of a reproduction."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from auvrac.core.errors import BadInputError
from auvrac.runtime.scenario import Scenario, load_scenario

#: Shipped scenarios of the study.
CASES = ("case1-rho1", "case1-rho0.3", "case2")


@dataclass(frozen=True)
class SaturationStudy:
    """Beyond the paper: one vehicle with its actuators' limits, without and with anti-windup.

    Attributes
    ----------
    figure : str
        Figure key (``fig7``), also the figure's file name.
    title : str
        What the runs are, for the summary's table and the figure.
    law : str
        The law's label in the figure (its anti-windup variant adds ", anti-windup").
    plain, anti_windup : str
        The shipped scenarios, without and with anti-windup.
    axis : int
        0-5: the axis that saturates (X, Y, Z in N, K, M, N in N m, body frame); its error is
        the earth-frame error on the same index (m or rad).
    recovered : float
        Time from which the error counts, s, when the law should have recovered (None: after
        settling, as the cases; so does a run that ends before it).
    """

    figure: str
    title: str
    law: str
    plain: str
    anti_windup: str
    axis: int
    recovered: float | None = None


SATURATION_STUDIES = (
    SaturationStudy("fig7", "Case II on nps-auv2: per-axis limits (5 kN in heave), 0.2 s lag, allocation at 20 Hz",
                    "Remark 5", "case2-saturated", "case2-saturated-aw", 2),
    SaturationStudy("fig10", "BlueROV2 Heavy: eight T200 thrusters (51.5 N forward, 40.2 N reverse), 0.1 s lag, "
                    "a 1 m depth and 45 deg yaw step into a 0.6 + 0.4 sin(0.2 t) m/s current",
                    "Theorem 2", "bluerov2-saturated", "bluerov2-saturated-aw", 0,
                    25.0),    # the current is below what the thrusters hold from t = 13.8 s
)


#: The shipped scenarios of :data:`SATURATION_STUDIES`.
SATURATION_CASES = tuple(c for st in SATURATION_STUDIES for c in (st.plain, st.anti_windup))


#: Beyond the paper: persistent excitation, with the plant in the regressor's span and without.
PE_CASES = ("pe-theorem1", "pe-theorem2")


#: Baselines (derive/baselines.py) run on the cases of :data:`BASELINE_CASES`, against the paper's law.
BASELINES = ("computed-torque", "slotine-li", "slotine-li-robust", "pd-gravity", "lqr")


BASELINE_CASES = ("case1-rho0.3", "case2", "pe-theorem1")


#: Where a robust baseline takes its gamma_beta, delta and sigma: the paper's Theorem 2-type law on
#: the same vehicle.
ROBUST_GAINS = {"case1-rho0.3": "case2", "case2": "case2", "pe-theorem1": "pe-theorem2"}


#: Beyond the paper: the shipped campaigns (runtime/campaigns), with the ``campaign`` extra.
CAMPAIGNS = ("case2-montecarlo", "rho-sweep")


#: The parts of the study (``auvrac reproduce --only``) and the shipped scenarios each runs: the
#: paper's cases (Figs. 1-6, the verifier and the inequalities along the runs), actuator limits
#: (Figs. 7, 10), persistent excitation (Fig. 11), the baselines with their Monte Carlo and the
#: linearised vehicle (Figs. 9, 12; they compare with the paper's law on the cases of
#: :data:`BASELINE_CASES`), and the campaigns (Fig. 8 and the campaigns' figures).
PARTS = {"paper": CASES, "saturation": SATURATION_CASES, "pe": PE_CASES, "baselines": BASELINE_CASES,
         "campaigns": ()}


#: Time after which errors count as settled, s: the reference filter (omega = 0.5 rad/s,
#: critically damped, third order) is within 1 % of the set-point after about 20 s.
SETTLE_TIME = 20.0


#: Relative error below which an estimate counts as converged.
CONVERGED = 0.05


AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def study_parts(parts) -> tuple[str, ...]:
    """``parts`` checked against :data:`PARTS`, in that order (None: all of them).

    Parameters
    ----------
    parts : iterable of str, or a comma-separated str, or None
    """
    if parts is None:
        return tuple(PARTS)
    if isinstance(parts, str):
        parts = [p.strip() for p in parts.split(",") if p.strip()]
    unknown = [p for p in parts if p not in PARTS]
    if unknown or not parts:
        raise BadInputError(f"unknown part{'s' if len(unknown) > 1 else ''} of the study: {', '.join(unknown)}"
                            if unknown else "no part of the study was named",
                            f"name one or more of {', '.join(PARTS)}")
    return tuple(p for p in PARTS if p in parts)


def baseline_scenario(scenario: Scenario, law: str) -> Scenario:
    """``scenario`` under baseline ``law``: same vehicle, disturbances, gains K and Gamma; a robust
    baseline takes gamma_beta, delta and sigma from the paper's robust law on the same vehicle
    (:data:`ROBUST_GAINS`; Case II's for a scenario not listed); the LQR is weighted to the same
    position stiffness K.

    Parameters
    ----------
    scenario : Scenario
        A shipped scenario of the study.
    law : str
        A baseline of :data:`BASELINES`.
    """
    robust = load_scenario(ROBUST_GAINS.get(scenario.name, "case2")).controller
    ctl = dataclasses.replace(scenario.controller, law=law, gamma_beta=robust.gamma_beta, delta=robust.delta,
                              sigma=robust.sigma)
    if law == "lqr":
        # weights that give the LQR the paper's position stiffness K at low frequency (k_p = sqrt(q / r)):
        # Q = diag(K_ii^2) on positions and on velocities, R = I
        k2 = tuple(float(k) ** 2 for k in np.diag(scenario.controller.K))
        ctl = dataclasses.replace(ctl, lqr_Q=k2 + k2, lqr_R=(1.0,) * 6)
    return dataclasses.replace(scenario, controller=ctl)


def baseline_name(case: str, law: str) -> str:
    """``CASE+LAW``: the name of baseline ``law`` on shipped scenario ``case`` (read by :func:`baseline_run`).

    Parameters
    ----------
    case : str
        A shipped scenario.
    law : str
        One of :data:`BASELINES`.
    """
    return f"{case}+{law}"


def baseline_run(name: str) -> Scenario:
    """A shipped scenario by name, or ``CASE+LAW``: :func:`baseline_scenario` of LAW on CASE."""
    if "+" in name:
        case, law = name.split("+", 1)
        return baseline_scenario(load_scenario(case), law)
    return load_scenario(name)


#: Runs of the Monte Carlo per law (``run._baseline_montecarlo``): the first draws of case2-montecarlo.
BASELINE_MONTECARLO_RUNS = 20
