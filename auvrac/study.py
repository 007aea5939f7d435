"""`auvrac reproduce`: the paper's simulation study (section IV), end to end.

Regenerates what is stale, simulates Case I (Theorem 1, rho = 1 and 0.3) and
Case II (Remark 5), writes Figures 1-6 and a summary (Markdown and JSON)
with measured numbers, and says plainly where the result differs from the
paper's claims; beyond the paper, actuator limits (Figs. 7 and 10), the
baselines (Fig. 9) and the shipped campaigns (Fig. 8). Lives beside the command line: it calls derive (through the
pipeline) and runtime.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from auvrac.errors import BadInputError, OutputPathError, ScenarioError
from auvrac.paths import check_output_folder
from auvrac.pipeline import ensure_all, ensure_for
from auvrac.runtime import plots
from auvrac.runtime.batch import simulate_many
from auvrac.runtime.build import atomic_write
from auvrac.runtime.cache import file_mode
from auvrac.runtime.integration import REACHED_END
from auvrac.runtime.result import Result
from auvrac.runtime.scenario import Scenario, load_scenario
from auvrac.runtime.simulate import simulate
from auvrac.vehicle import load_vehicle
from auvrac.verification import law_jobs, start_certificates

__all__ = ["CASES", "PE_CASES", "SATURATION_CASES", "SATURATION_STUDIES", "SaturationStudy", "SETTLE_TIME",
           "Reproduction", "reproduce", "noise_rms_prediction", "summarize",
           "along_runs", "verifier_summary", "baseline_run", "baseline_name", "PARTS", "study_parts"]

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


@dataclass
class Reproduction:
    """What :func:`reproduce` produced.

    Attributes
    ----------
    results : dict of str to Result
    summary : dict
    files : dict of str to Path
    """

    results: dict[str, Result]
    summary: dict
    files: dict[str, Path]

    @property
    def passed(self) -> bool:
        """Every run reached its end, every law was verified, every inequality held along the runs."""
        ok = all(r.success for r in self.results.values())
        ok &= all(v["passed"] for v in self.summary.get("verifier", {}).values())
        ok &= all(r["holds"] for r in self.summary.get("along_runs", {}).get("runs", {}).values())
        return ok


def noise_rms_prediction(scenario: Scenario, M_diag: np.ndarray) -> np.ndarray:
    """Predicted RMS tracking error per axis under white noise alone (m, rad).

    Per axis the closed loop is M S_dot = -K S + d, e_dot = -e + S, so for
    white noise of intensity q, Var(e) = q / (2 K (K + M)) (the integral of
    q / (M^2 (w^2 + a^2)(w^2 + 1)) over w / (2 pi), a = K / M). The adaptive
    terms only add gain, so the measured RMS should not exceed this much.

    Parameters
    ----------
    scenario : Scenario
        gives K and the noise intensity q
    M_diag : ndarray (6,)
        diagonal of M_eta along the run (kg, kg m^2)
    """
    K = np.diag(scenario.controller.K)
    q = scenario.disturbance.noise_intensity
    return np.sqrt(q / (2 * K * (K + M_diag)))


def settle_time(t_end: float) -> float:
    """When errors count as settled: SETTLE_TIME, or half of a run shorter than twice that (s).

    Parameters
    ----------
    t_end : float
        the run's end, s
    """
    return SETTLE_TIME if t_end >= 2 * SETTLE_TIME else t_end / 2


#: Per axis: 1 for positions (m), 180/pi for angles (reported in deg).
_REPORT_UNITS = np.r_[np.ones(3), np.full(3, 180 / np.pi)]


def _after_settling(r: Result, settle: float) -> np.ndarray:
    """Which outputs of ``r`` count as after settling (from ``settle``, or half a short run)."""
    return r.t >= min(settle, settle_time(float(r.t[-1])))


def _max_error_after_settling(r: Result, settle: float) -> dict:
    """max |e| per axis after settling (m, deg)."""
    k = _after_settling(r, settle)
    return dict(zip(AXES, (np.abs(r["e"][:, k]).max(axis=1) * _REPORT_UNITS).tolist(), strict=True))


def _metrics(r: Result, settle: float) -> dict:
    t, e, tau = r.t, r["e"], r["tau"]
    k = _after_settling(r, settle)
    dt = np.gradient(t)
    force, moment = np.linalg.norm(tau[:3], axis=0), np.linalg.norm(tau[3:], axis=0)
    angles = _REPORT_UNITS
    theta_err = np.abs(r["theta_hat"][:, -1] - r["theta_true"]) / np.abs(r["theta_true"])
    zeta = r["zeta"] * np.abs(r["theta_true"])[None, None, :]   # force units per relative change
    gram = np.einsum("nip,niq,n->pq", zeta, zeta, dt)
    eig = np.linalg.eigvalsh(gram)
    return {
        "final_error": dict(zip(AXES, (e[:, -1] * angles).tolist(), strict=True)),
        "rms_error_after_settling": dict(zip(AXES, (np.sqrt((e[:, k] ** 2).mean(axis=1)) * angles).tolist(),
                                             strict=True)),
        "max_abs_error_after_settling": _max_error_after_settling(r, settle),
        # IAE over the whole run, trapezoidal (m s, deg s)
        "iae": dict(zip(AXES, (np.sum((np.abs(e[:, 1:]) + np.abs(e[:, :-1])) / 2 * np.diff(t), axis=1)
                               * angles).tolist(), strict=True)),
        "peak_force_N": float(force.max()), "peak_moment_Nm": float(moment.max()),
        "control_energy_force_N2s": float(np.sum(force**2 * dt)),
        "control_energy_moment_N2m2s": float(np.sum(moment**2 * dt)),
        "wall_time_s": r.stats["wall_time"],
        "solver": {k2: r.stats[k2] for k2 in ("nsteps", "nfevals", "njevals", "netfails")},
        "status": r.message,
        "estimates": {name: {"true": float(r["theta_true"][j]), "final": float(r["theta_hat"][j, -1]),
                             "nominal": float(r["theta_nominal"][j]),
                             "relative_error": float(theta_err[j]),
                             "started_at_true": bool(r["theta_nominal"][j] == r["theta_true"][j]),
                             "converged": bool(theta_err[j] < CONVERGED
                                               and r["theta_nominal"][j] != r["theta_true"][j])}
                      for j, name in enumerate(r.metadata["adapted"])},
        "excitation": {"lambda_min_N2s": float(eig[0]), "lambda_max_N2s": float(eig[-1]),
                       "ratio": float(eig[0] / eig[-1]) if eig[-1] > 0 else 0.0},
        "alpha_true": r.metadata["alpha_true"], "beta_true": r.metadata["beta_true"],
        "alpha_hat_final": float(r["alpha_hat"][-1]), "beta_hat_final": float(r["beta_hat"][-1]),
    }


def summarize(results: dict[str, Result], scenarios: dict[str, Scenario]) -> dict:
    """Per-case metrics and the comparison with the paper's claims.

    Parameters
    ----------
    results : dict of str to Result
        runs by case name
    scenarios : dict of str to Scenario
        their scenarios
    """
    # the paper's cases set the settling time the summary states (each run's metrics use its own)
    t_end = min((float(r.t[-1]) for name, r in results.items() if name in CASES or not set(CASES) & set(results)),
                default=2 * SETTLE_TIME)                # no runs (the campaigns alone): the study's own
    summary: dict = {"cases": {}, "settle_time_s": settle_time(t_end)}
    for name, r in results.items():
        m = _metrics(r, SETTLE_TIME)
        sc = scenarios[name]
        if np.any(sc.disturbance.noise_intensity > 0):
            M_diag = np.array([np.diag(Mk) for Mk in r["M_eta"]]).mean(axis=0)
            m["noise_rms_prediction"] = dict(zip(AXES, (noise_rms_prediction(sc, M_diag)
                                                        * np.r_[np.ones(3), np.full(3, 180 / np.pi)]).tolist(),
                                                 strict=True))
        summary["cases"][name] = m
    c1, c03 = summary["cases"].get("case1-rho1"), summary["cases"].get("case1-rho0.3")
    claims = []
    if c1 and c03:
        ratio = {a: c03["rms_error_after_settling"][a] / c1["rms_error_after_settling"][a] for a in AXES}
        summary["rho_rms_ratio"] = ratio
        K = np.diag(scenarios["case1-rho1"].controller.K)
        claims.append(
            "Paper: a smaller rho attenuates the noise better (Fig. 2). Measured RMS ratio rho = 0.3 / rho = 1 "
            f"after settling: roll {ratio['roll']:.6f}, pitch {ratio['pitch']:.6f}, yaw {ratio['yaw']:.6f}. "
            f"tau_s = S/(2 rho) adds 0.5 to 1.7 to gains K of {K.min():.0f} to {K.max():.0f}: rho as printed "
            "has units ((m/s)/N here) and is negligible for a vehicle whose forces are in kN; the direction "
            "agrees with the paper, the size of the effect does not.")
        claims.append(
            "Paper: output regulation without steady-state error in Case I. Measured: with the white noise "
            "acting, the error is noise-driven, RMS after settling roll "
            f"{c03['rms_error_after_settling']['roll']:.3f} deg, pitch {c03['rms_error_after_settling']['pitch']:.3f} "
            f"deg, yaw {c03['rms_error_after_settling']['yaw']:.3f} deg (predicted by q / (2 K (K + M)): "
            f"{c03['noise_rms_prediction']['roll']:.3f}, {c03['noise_rms_prediction']['pitch']:.3f}, "
            f"{c03['noise_rms_prediction']['yaw']:.3f} deg); zero mean, not zero.")
        added = ["X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"]
        conv = [a for a in added if c03["estimates"][a]["converged"]]
        claims.append(
            "Paper: the six added-mass estimates converge (Fig. 3). Measured: "
            f"{len(conv)} of 6 within {CONVERGED:.0%} of the plant's values ({', '.join(conv) or 'none'}); "
            f"excitation lambda_min / lambda_max of the integral of zeta^T zeta = {c03['excitation']['ratio']:.1e} "
            "(zero to round-off). "
            "A regulation task excites the regressor only during the transient: without persistent "
            "excitation adaptive laws make the error small, not the estimates right.")
    c2 = summary["cases"].get("case2")
    if c2:
        after = c2["max_abs_error_after_settling"]
        added = ["Z_wdot", "K_pdot", "N_rdot"]
        conv = [a for a in added if c2["estimates"][a]["converged"]]
        claims.append(
            "Paper: Case II regulation met despite the biased sine (Fig. 4). Measured max |error| after "
            f"{summary['settle_time_s']:.0f} s: roll {after['roll']:.2f} deg, pitch {after['pitch']:.2f} deg, "
            f"yaw {after['yaw']:.2f} "
            f"deg, depth {after['z']:.3f} m: ultimately bounded by the dead zone (epsilon = "
            f"{scenarios['case2'].controller.epsilon} on ||e||), as Remark 5 states, not convergent.")
        claims.append(
            f"Paper: the parameters converge in Case II (Figs. 5, 6). Measured: {len(conv)} of Z_wdot, K_pdot, "
            f"N_rdot within {CONVERGED:.0%}; excitation ratio {c2['excitation']['ratio']:.2e}.")
    summary["comparison_with_paper"] = claims
    pe = {name: summary["cases"][name] for name in PE_CASES if name in results}
    if pe:
        summary["persistent_excitation"] = pe
    saturated = {name: _saturation(results[name], st) for st in SATURATION_STUDIES
                 for name in (st.plain, st.anti_windup) if name in results}
    if saturated:
        summary["saturation"] = saturated
    return summary


def _saturation(r: Result, study: SaturationStudy) -> dict:
    """How long the actuators could not produce the command, and what the law did meanwhile."""
    settle = settle_time(float(r.t[-1]))
    k = r.t >= (settle if study.recovered is None or r.t[-1] <= study.recovered else study.recovered)
    axis = study.axis
    return {"study": study.title, "axis": AXES[axis], "unit": "N" if axis < 3 else "N m",
            "unattainable_fraction": float(1.0 - r["attainable"].mean()),
            "peak_commanded": float(np.abs(r["tau_cmd"][axis]).max()),
            "peak_achieved": float(np.abs(r["tau"][axis]).max()),
            "thrust_max_fraction_of_limit": float(_fraction_of_limit(r).max()),
            "alpha_hat_max": float(r["alpha_hat"].max()), "beta_hat_max": float(r["beta_hat"].max()),
            "error_from_s": float(r.t[k][0]),
            "max_abs_error_after_recovery": float(np.abs(r["e"][axis, k]).max()),
            "along_run_margin_min": float(r["bound_left"].min()),
            "allocation": r.metadata["actuators"]["allocation"],
            "allocation_residual_max": float(r.metadata["actuators"]["max_residual"]),
            "status": r.message}


def _fraction_of_limit(r: Result) -> np.ndarray:
    """|thrust| over its limit in its direction (forward or reverse), per actuator and output."""
    forward, reverse = (np.asarray(r.metadata["actuators"][k], float)[:, None] for k in ("forward", "reverse"))
    thrust = r["thrust"]
    return np.where(thrust >= 0, thrust / forward, -thrust / reverse)


def _markdown(summary: dict) -> str:
    """summary.md: the header, a section per case and per part of the study present, the comparison."""
    lines = ["# Reproduction of Koofigar (2014), section IV", "",
             f"Errors after settling count from t = {summary['settle_time_s']:.0f} s (in a run shorter than "
             f"{2 * SETTLE_TIME:.0f} s, from half its duration). Angles in deg, positions in m. Produced by "
             "`auvrac reproduce`.", ""]
    if summary.get("parts", list(PARTS)) != list(PARTS):
        lines += [f"Parts of the study run: {', '.join(summary['parts'])} (`auvrac reproduce --only "
                  f"{','.join(summary['parts'])}`; all of them: {', '.join(PARTS)}).", ""]
    for name, m in summary["cases"].items():
        lines += _case_lines(name, m)
    sections = {"verifier": _verifier_lines, "along_runs": _along_runs_lines, "saturation": _saturation_lines,
                "persistent_excitation": _pe_lines, "frequency_response": _frequency_lines,
                "baselines": _baselines_lines, "baseline_montecarlo": _baseline_montecarlo_lines,
                "campaigns": _campaigns_lines}
    for key, section in sections.items():
        if key in summary:
            lines += section(summary[key])
    if summary["comparison_with_paper"]:          # (none without the paper's cases)
        lines += ["## Where the result differs from the paper's claims", ""]
        lines += [f"- {c}" for c in summary["comparison_with_paper"]]
    return "\n".join(lines) + "\n"


def _case_lines(name: str, m: dict) -> list[str]:
    """One case: errors per axis, forces, alpha and beta, the estimates, the excitation."""
    lines = [f"## {name}", "", f"{m['status']} Wall time {m['wall_time_s'] * 1e3:.0f} ms; "
              f"{m['solver']['nsteps']} steps, {m['solver']['nfevals']} RHS, {m['solver']['njevals']} "
              "Jacobian evaluations.", "",
              "| axis | final error | RMS after settling | max after settling |"
              + (" predicted noise RMS |" if "noise_rms_prediction" in m else ""),
              "|---|---|---|---|" + ("---|" if "noise_rms_prediction" in m else "")]
    for a in AXES:
        row = (f"| {a} | {m['final_error'][a]:.4g} | {m['rms_error_after_settling'][a]:.4g} | "
               f"{m['max_abs_error_after_settling'][a]:.4g} |")
        if "noise_rms_prediction" in m:
            row += f" {m['noise_rms_prediction'][a]:.4g} |"
        lines.append(row)
    lines += ["", f"Peak control force {m['peak_force_N']:.0f} N, moment {m['peak_moment_Nm']:.0f} N m; "
              f"control energy {m['control_energy_force_N2s']:.4g} N^2 s (forces), "
              f"{m['control_energy_moment_N2m2s']:.4g} N^2 m^2 s (moments).",
              f"alpha (true, measured over the run) {m['alpha_true']['alpha']:.4g}, alpha_hat final "
              f"{m['alpha_hat_final']:.4g}; beta (true) {m['beta_true']:.4g}, beta_hat final "
              f"{m['beta_hat_final']:.4g}.", "",
              "| parameter | nominal | plant (true) | final estimate | relative error | converged |",
              "|---|---|---|---|---|---|"]
    for p, est in m["estimates"].items():
        lines.append(f"| {p} | {est['nominal']:.5g} | {est['true']:.5g} | {est['final']:.5g} | "
                     f"{est['relative_error']:.3f} | "
                     f"{'started there' if est['started_at_true'] else 'yes' if est['converged'] else 'no'} |")
    ex = m["excitation"]
    lines += ["", "Converged: within 5 % of the plant's value at the end, having started elsewhere "
              "(parameters that started at the plant's value are marked 'started there').",
              "", f"Persistence of excitation: eigenvalues of the integral of (zeta D)^T (zeta D), "
              f"D = diag|Theta_p|: lambda_min {ex['lambda_min_N2s']:.3g} N^2 s, lambda_max "
              f"{ex['lambda_max_N2s']:.3g} N^2 s, ratio {ex['ratio']:.2e}"
              + (" (rank deficient: some directions of Theta_p are not excited at all)."
                 if ex["ratio"] < 1e-12 else "."), ""]
    return lines


def _verifier_lines(data: dict) -> list[str]:
    """The verifier's verdict per law."""
    lines = ["## Lyapunov bounds (auvrac verify)", ""]
    for name, v in data.items():
        lines.append(f"- {name}: {'accepted' if v['passed'] else 'REJECTED'} ({v['claim']}); "
                     f"largest (V_dot - bound)/scale found: {v['margin']:.2e}; {v['seconds']:.1f} s")
    lines.append("- As printed, each of the paper's four errata is rejected: run `auvrac verify --as-printed`.")
    lines.append("")
    return lines


def _along_runs_lines(data: dict) -> list[str]:
    """The integrated inequalities along the shipped runs, and alpha's size."""
    mm = data["inertia_mismatch"]
    lines = ["## Along the runs", "",
              f"nps-auv2 over |phi|, |theta| <= {mm['envelope_deg']:.0f} deg and any yaw: max ||M_eta - M0|| = "
              f"{mm['alpha1']:.4g}, max ||dM_eta/dt|| = {mm['alpha2_per_rad_s']:.4g} per rad/s of attitude "
              "rate.", ""]
    for name, r in data["runs"].items():
        lines.append(f"- {name}: integrated inequality {'holds' if r['holds'] else 'VIOLATED'} at every output "
                     f"time, smallest margin {r['smallest']:.4g} at t = {r['at_t']:.1f} s (relative "
                     f"{r['relative']:.1e}), true alpha {r['alpha']:.4g}, beta {r['beta']:.4g}")
    lines.append("")
    return lines


def _saturation_lines(data: dict) -> list[str]:
    """The runs with actuator limits, without and with anti-windup, per vehicle (Figs. 7 and 10)."""
    lines = ["## Beyond the paper: actuator limits (Figs. 7 and 10)", "",
              "Each vehicle with its [actuators] in the loop, under the paper's law and its anti-windup "
              "variant. Forces on the axis that saturates (body frame), its error once the law should have "
              "recovered (earth frame), the thrust as a fraction of its limit, and the along-run margin of the law's "
              "Lyapunov inequality (negative: the bound it proves does not hold for the plant that gets "
              "the achieved force, not the commanded one).", ""]
    for study in dict.fromkeys(s["study"] for s in data.values()):
        runs = {name: s for name, s in data.items() if s["study"] == study}
        first = next(iter(runs.values()))
        axis, unit = first["axis"], first["unit"]
        err_unit = "m" if unit == "N" else "rad"
        where = ("inside the right-hand side" if first["allocation"] == "in-loop"
                 else "at every output time, held over the interval")
        lines += [f"{study}. The thrust allocation runs {where} (README, \"Actuators\").", "",
                  f"| run | command unattainable | peak {axis} commanded | peak {axis} achieved | "
                  f"max thrust / limit | max alpha_hat | max beta_hat | max {axis} error from "
                  f"t = {first['error_from_s']:g} s | "
                  "min along-run margin | status |", "|---|---|---|---|---|---|---|---|---|---|"]
        for name, s in runs.items():
            lines.append(f"| {name} | {s['unattainable_fraction']:.1%} of outputs | "
                         f"{s['peak_commanded']:.4g} {unit} | {s['peak_achieved']:.4g} {unit} | "
                         f"{s['thrust_max_fraction_of_limit']:.3g} | {s['alpha_hat_max']:.4g} | "
                         f"{s['beta_hat_max']:.4g} N | {s['max_abs_error_after_recovery']:.3g} {err_unit} | "
                         f"{s['along_run_margin_min']:.3g} W | {s['status']} |")
        lines.append("")
    lines += ["Without anti-windup alpha_hat and beta_hat integrate the error that the limits keep from "
              "closing and wind up; the anti-windup laws freeze them while the command is unattainable "
              "(`auvrac verify --controller remark5-aw` and `--controller theorem2-aw` prove their bound "
              "for the unsaturated plant).", ""]
    return lines


def _md_cell(text: str) -> str:
    """``text`` for a Markdown table cell: its pipes (X_u|u|) escaped."""
    return text.replace("|", "\\|")


def _pe_lines(data: dict) -> list[str]:
    """The persistently exciting runs: final estimates against the plant's values (Fig. 11)."""
    lines = ["## Beyond the paper: persistent excitation (Fig. 11)", "",
             "BlueROV2 Heavy adapting the quadratic damping of surge, sway, heave and yaw under a "
             "multi-sine reference in all six axes; pe-theorem1 with nothing outside the regressor's "
             "span but the attitude dependence of M_eta, pe-theorem2 with the added mass off by "
             "+-30 %, a 20 % inertia perturbation and a biased sine. Smallest eigenvalue of the "
             "excitation, the integral of zeta^T zeta with each parameter in units of its plant value: "
             + ", ".join(f"{name} {m['excitation']['lambda_min_N2s']:.3g} N^2 s" for name, m in data.items())
             + ".", "",
             "| parameter | plant | nominal (start) | " + " | ".join(f"{n} final | relative error" for n in data)
             + " |", "|---|---|---|" + "---|---|" * len(data)]
    first = next(iter(data.values()))["estimates"]
    for p, est in first.items():
        row = f"| {_md_cell(p)} | {est['true']:.4g} | {est['nominal']:.4g} |"
        for m in data.values():
            e = m["estimates"][p]
            row += f" {e['final']:.4g} | {e['relative_error']:.2%} |"
        lines.append(row)
    lines.append("")
    return lines


def _baselines_lines(data: list) -> list[str]:
    """The baselines against the paper's laws (Fig. 9)."""
    lines = ["## Beyond the paper: baselines (Fig. 9)", "",
              "Same vehicle, disturbances, K and Gamma; the robust baseline with gamma_beta, delta and sigma "
              "of the paper's robust law on the same vehicle; the LQR weighted to the same position "
              "stiffness (Q = diag(K_ii^2) on positions and velocities, R = I). The baselines carry no "
              "certificate (`auvrac verify --controller "
              "computed-torque` says which obligation fails).", "",
              "| case | law | RMS roll / pitch / yaw after settling, deg | max depth error after settling, m "
              "| IAE x + y + z, m s | IAE roll + pitch + yaw, deg s | peak force, N | control energy, N^2 s "
              "| status |", "|---|---|---|---|---|---|---|---|---|"]
    for b in data:
        rms = b["rms_error_after_settling"]
        lines.append(f"| {b['case']} | {b['law']} | {rms['roll']:.3g} / {rms['pitch']:.3g} / {rms['yaw']:.3g} | "
                     f"{b['max_abs_error_after_settling']['z']:.3g} | "
                     f"{sum(b['iae'][a] for a in AXES[:3]):.3g} | {sum(b['iae'][a] for a in AXES[3:]):.3g} | "
                     f"{b['peak_force_N']:.4g} | "
                     f"{b['control_energy_force_N2s']:.4g} | {b['status']} |")
    lines += ["", "Where the paper's law wins, ties and loses (within 10 % is a tie; the case's own measure: "
              "RMS roll error in Case I, whose disturbance is roll noise; max depth error in Case II, whose "
              "biased sine acts in heave; RMS surge error on the PE reference (pe-theorem1); and control "
              "energy in each):", ""]
    lines += [f"- {v}" for v in baseline_verdicts(data)]
    lines.append("")
    return lines


#: The measure each case is judged by in :func:`baseline_verdicts`: (label, row key, axis, unit).
BASELINE_MEASURES = {"case1-rho0.3": ("RMS roll error", "rms_error_after_settling", "roll", "deg"),
                     "case2": ("max depth error", "max_abs_error_after_settling", "z", "m"),
                     "pe-theorem1": ("RMS surge tracking error", "rms_error_after_settling", "x", "m")}


def baseline_verdicts(rows: list[dict], tie: float = 0.1) -> list[str]:
    """Per case and baseline: does the paper's law win, tie or lose, on the case's error and on energy.

    Parameters
    ----------
    rows : list of dict
        ``summary["baselines"]``: one per (case, law); the paper's law has ``label == "paper's law"``.
    tie : float
        Relative difference within which the two tie.
    """
    def verdict(ours: float, theirs: float) -> str:
        if ours < (1 - tie) * theirs:
            return "wins"
        return "loses" if ours > (1 + tie) * theirs else "ties"

    out = []
    for case, (label, key, axis, unit) in BASELINE_MEASURES.items():
        case_rows = [r for r in rows if r["case"] == case]
        paper = next((r for r in case_rows if r["label"] == "paper's law"), None)
        if paper is None:
            continue
        for r in case_rows:
            if r is paper:
                continue
            stopped = [x for x in (paper, r) if x["status"] != REACHED_END]
            if stopped:
                who = " and ".join(x["law"] for x in stopped)
                out.append(f"{case}, {paper['law']} against {r['law']}: "
                           f"{'loses' if paper in stopped else 'wins'}: the run of {who} stopped early "
                           f"({stopped[0]['status']})")
                continue
            a, b = paper[key][axis], r[key][axis]
            ea, eb = paper["control_energy_force_N2s"], r["control_energy_force_N2s"]
            out.append(f"{case}, {paper['law']} against {r['law']}: {verdict(a, b)} on {label} "
                       f"({a:.3g} against {b:.3g} {unit}), {verdict(ea, eb)} on control energy "
                       f"({ea:.4g} against {eb:.4g} N^2 s)")
    return out


def _campaigns_lines(data: dict) -> list[str]:
    """The shipped campaigns (Fig. 8)."""
    lines = ["## Beyond the paper: campaigns (`auvrac campaign`)", ""]
    if "skipped" in data:
        lines += [f"Skipped: {data['skipped']}.", ""]
    for name, c in data.items():
        if name == "skipped":
            continue
        lines += [f"### {name}: {c['runs']} runs, {c['failed']} failed, {c['seconds']:.1f} s", "", c["table"]]
        if "rho" in c:
            lines += ["RMS attitude error after settling against rho (Fig. 8), mean over the noise seeds:", "",
                      "| rho | roll, deg | pitch, deg | yaw, deg |", "|---|---|---|---|"]
            lines += [f"| {r['rho']:.3g} | {r['roll']:.4g} | {r['pitch']:.4g} | {r['yaw']:.4g} |"
                      for r in c["rho"]]
            lines.append("")
    return lines


def along_runs(cases, cache=None, results: dict | None = None) -> dict:
    """Integrated Lyapunov inequalities along runs, and alpha's size for nps-auv2.

    Parameters
    ----------
    cases : list of str
        scenario names
    cache : path, optional
        cache of compiled libraries
    results : dict of str to Result, optional
        runs to reuse instead of simulating again
    """
    from auvrac.runtime.closed_loop import build_closed_loop
    from auvrac.runtime.lyapunov import inertia_mismatch, integrated_inequality

    out = {"runs": {}}
    for name in cases:
        sc = load_scenario(name)
        ensure_for(load_vehicle(sc.vehicle), sc.controller.law, cache=cache, actuated=sc.actuated)
        r = results[name] if results and name in results else simulate(sc, cache=cache)
        check = integrated_inequality(r)
        out["runs"][name] = {"law": sc.controller.law, "holds": check["holds"], "smallest": check["smallest"],
                             "at_t": check["at_t"], "relative": check["relative"],
                             "alpha": r.metadata["alpha_true"]["alpha"], "beta": r.metadata["beta_true"]}
    loop = build_closed_loop(load_scenario("case2"), cache)
    out["inertia_mismatch"] = inertia_mismatch(
        loop.model, loop.model.parameter_vector("p_model", loop.vehicle.nominal_values()), "nps-auv2",
        loop.M0, steps=9)
    return out


#: Random points of the verifier's counterexample search in the study (as ``auvrac verify``).
VERIFIER_POINTS = 10_000


def verifier_summary(points: int = VERIFIER_POINTS, workers: int | None = None) -> dict:
    """The symbolic verifier on the corrected laws (auvrac verify).

    Parameters
    ----------
    points : int
        random points of the counterexample search
    workers : int, optional
        processes
    """
    from auvrac.verification import verify_laws

    certificates, _, _ = verify_laws(points=points, workers=workers)
    return _verifier_table(certificates)


def _verifier_table(certificates) -> dict:
    return {c.law: {"passed": c.passed, "claim": c.claim, "margin": c.margin, "seconds": c.seconds}
            for c in certificates}


def _install(staging: Path, out: Path, log: Callable[[str], None]) -> None:
    """Move a finished reproduction into place, replacing only an earlier reproduction."""
    if out.is_dir() and not any(out.iterdir()):
        out.rmdir()
    if out.exists():
        if not (out / "summary.json").is_file():
            raise OutputPathError(f"{out} exists and is not an earlier reproduction (it has no summary.json); "
                                  "nothing was replaced", "choose another --out or remove the folder")
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
        os.replace(staging, out)
        shutil.rmtree(old, ignore_errors=True)
        log(f"replaced the earlier reproduction in {out}")
    else:
        os.replace(staging, out)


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


def reproduce(out: str | os.PathLike = "reproduction", cache: str | os.PathLike | None = None,
              duration: float | None = None, log: Callable[[str], None] | None = None,
              verify: bool = True, workers: int | None = None,
              parts: tuple[str, ...] | None = None) -> Reproduction:
    """Run the study and write figures, results and the summary under ``out``.

    Parameters
    ----------
    out : path
        Output folder: ``figures/fig1.png`` ... ``fig6.png``, ``results/``,
        ``summary.md``, ``summary.json``.
    cache : path, optional
    duration : float, optional
        Shorten every run (for tests), s.
    log : callable, optional
        Receives progress lines.
    verify : bool
        Also run the symbolic verifier on the three laws, and (for full-length
        runs) the integrated Lyapunov inequalities along the runs (with the
        ``paper`` part).
    workers : int, optional
        Processes for the verifier, the compilers and the campaigns.
    parts : tuple of str, optional
        The parts of :data:`PARTS` to run (default: all), e.g. ``("paper",)`` for
        the paper's cases and Figs. 1-6 alone.

    Returns
    -------
    Reproduction
    """
    log = log or (lambda s: None)
    parts = study_parts(parts)
    final = Path(out)
    check_output_folder(final, "reproduction folder")
    if final.exists() and any(final.iterdir()) and not (final / "summary.json").is_file():
        raise OutputPathError(f"{final} exists, is not empty and is not an earlier reproduction",
                              "choose another --out or remove the folder")
    started = time.perf_counter()
    names = dict.fromkeys(c for part in parts for c in PARTS[part])
    scenarios = {name: load_scenario(name) for name in names}
    if duration is not None:
        try:
            scenarios = {k: v.replace_run(duration=duration) for k, v in scenarios.items()}
        except ScenarioError as exc:
            steps = sorted({v.run.output_step for v in scenarios.values()})
            raise BadInputError(f"a duration of {duration:g} s does not fit every run of the study: {exc.problem}",
                                f"give a duration of at least {steps[-1]:g} s that is a multiple of "
                                f"{', '.join(f'{s:g}' for s in steps)} s") from None
    # The verifier's processes start first (forked before any thread), and work while the
    # code is compiled (the compilers in threads) and the runs are simulated.
    verify = verify and "paper" in parts
    pending = start_certificates(law_jobs(None, False), VERIFIER_POINTS, 0, workers, cache) if verify else None
    out = None
    try:
        pairs = [(load_vehicle(sc.vehicle), sc.controller.law, sc.actuated) for sc in scenarios.values()]
        if "baselines" in parts:
            pairs += [(load_vehicle(scenarios[c].vehicle), b) for c in BASELINE_CASES for b in BASELINES]
        ensure_all(pairs, cache=cache, log=log, workers=workers)
        final.parent.mkdir(parents=True, exist_ok=True)
        out = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.partial-"))
        os.chmod(out, file_mode(executable=True))  # mkdtemp makes it private; the result is the user's
        rep = _run_study(scenarios, out, cache, duration, log, pending, started, workers, parts)
        _install(out, final, log)
    except BaseException:
        if pending is not None:
            pending.cancel()
        if out is not None:
            shutil.rmtree(out, ignore_errors=True)
        raise
    rep.files = {k: final / Path(v).relative_to(out) for k, v in rep.files.items()}
    return rep


def baseline_scenario(scenario: Scenario, law: str) -> Scenario:
    """``scenario`` under baseline ``law``: same vehicle, disturbances, gains K and Gamma; a robust
    baseline takes gamma_beta, delta and sigma from the paper's robust law on the same vehicle
    (:data:`ROBUST_GAINS`; Case II's for a scenario not listed); the LQR is weighted to the same
    position stiffness K."""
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


def _run_metrics(r: Result) -> dict:
    """A run's metrics after :data:`SETTLE_TIME` and its message (what a worker sends back)."""
    return {**_metrics(r, SETTLE_TIME), "message": r.message}


def _run_errors(r: Result) -> dict:
    """A run's max errors after :data:`SETTLE_TIME` and its message: what the Monte Carlo per law
    keeps (without the diagnostics every other metric evaluates: 20 ms a run)."""
    return {"max_abs_error_after_settling": _max_error_after_settling(r, SETTLE_TIME), "message": r.message}


def _baselines(summary: dict, results: dict, scenarios: dict, out: Path, cache, log,
               workers: int | None = None) -> dict[str, Path]:
    """The baselines on Case I, Case II and the PE reference, against the paper's law: a table and Fig. 9."""
    rows = []
    runs = {}
    baseline = simulate_many({baseline_name(case, law): baseline_scenario(scenarios[case], law)
                              for case in BASELINE_CASES for law in BASELINES}, cache, workers, _run_metrics)
    for case in BASELINE_CASES:         # the paper's law: the run's metrics are the summary's already
        runs[(case, scenarios[case].controller.law)] = {**summary["cases"][case], "message": results[case].message}
        for law in BASELINES:
            runs[(case, law)] = baseline[baseline_name(case, law)]
    for (case, law), m in runs.items():
        rows.append({"case": case, "law": law, "status": m["message"],
                     "label": "paper's law" if law not in BASELINES else law,
                     "rms_error_after_settling": m["rms_error_after_settling"],
                     "max_abs_error_after_settling": m["max_abs_error_after_settling"], "iae": m["iae"],
                     "peak_force_N": m["peak_force_N"], "peak_moment_Nm": m["peak_moment_Nm"],
                     "control_energy_force_N2s": m["control_energy_force_N2s"]})
    log(f"baselines: {len(runs) - len(BASELINE_CASES)} runs")
    summary["baselines"] = rows
    return {"fig9": plots.save_figure(plots.fig_baselines(rows), out / "figures" / "fig9.png")}


def _campaigns(summary: dict, out: Path, cache, duration, log, workers) -> dict[str, Path]:
    """Run the shipped campaigns into ``out/campaigns``; their numbers go into the summary."""
    try:
        import xarray  # noqa: F401

        from auvrac.runtime.campaign import run_campaign
        from auvrac.runtime.campaign_file import load_campaign
        from auvrac.runtime.campaign_summary import (
            fig_rho_sweep,
            rho_sweep_table,
            success,
            summary_figures,
            summary_table,
        )
    except ImportError:
        summary["campaigns"] = {"skipped": "install the campaign extra: pip install -e '.[campaign]'"}
        log("campaigns skipped (pip install -e '.[campaign]' to run them)")
        return {}
    files, found = {}, {}
    for name in CAMPAIGNS:
        c = load_campaign(name)
        if duration is not None:                 # shortened runs (tests): the campaign's too
            c.values["simulation.duration"] = np.full(c.size, float(duration))
        t0 = time.perf_counter()
        ds = run_campaign(c, out / "campaigns" / name, workers=workers, cache=cache)
        seconds = time.perf_counter() - t0
        log(f"campaign {name}: {ds.sizes['run']} runs in {seconds:.1f} s")
        files[f"campaign.{name}"] = out / "campaigns" / name / f"{name}.nc"
        entry = {"runs": int(ds.sizes["run"]), "failed": int((ds["status"].values != 0).sum()),
                 "seconds": seconds, "table": summary_table(ds)}
        if name == "rho-sweep":
            entry["rho"] = rho_sweep_table(ds)
            files["fig8"] = plots.save_figure(fig_rho_sweep(ds), out / "figures" / "fig8.png")
        else:
            entry["success_rate"] = float(success(ds).mean())
            entry["max_depth_error_after_settling_m"] = {
                q: float(np.nanquantile(ds["max_error_after_settling"].values[:, 2], p))
                for q, p in (("median", 0.5), ("p95", 0.95), ("max", 1.0))}
            for f in summary_figures(ds, out / "campaigns" / name / "figures", workers=workers):
                files[f"campaign.{name}.{f.stem}"] = f
        found[name] = entry
    summary["campaigns"] = found
    return files


#: Runs of the Monte Carlo per law (:func:`_baseline_montecarlo`): the first draws of case2-montecarlo.
BASELINE_MONTECARLO_RUNS = 20


def _baseline_montecarlo(scenarios: dict, cache, log, workers: int | None = None) -> dict:
    """Case II's Monte Carlo per law, so that the comparison is not one lucky run.

    Every law gets the same first :data:`BASELINE_MONTECARLO_RUNS` draws of the shipped
    case2-montecarlo campaign (added mass, damping, inertia seed, disturbance amplitude
    and phase), a paired comparison; the measure is the max depth error after settling.
    """
    from auvrac.runtime.campaign_file import apply_overrides, load_campaign

    campaign = load_campaign("case2-montecarlo")
    case2 = scenarios["case2"]
    laws = (case2.controller.law, *BASELINES)
    out: dict = {"runs": min(BASELINE_MONTECARLO_RUNS, campaign.size), "laws": {}}
    # the campaign's base is case2 as read from its file (apply_overrides refuses one changed in code);
    # the draw first, then the study's run settings (a shortened study) and the law
    draws = [dataclasses.replace(apply_overrides(campaign.base, campaign.overrides(k)), run=case2.run)
             for k in range(out["runs"])]
    runs = simulate_many({(law, k): drawn if law == case2.controller.law else baseline_scenario(drawn, law)
                          for law in laws for k, drawn in enumerate(draws)}, cache, workers, _run_errors)
    for law in laws:
        depth, failed = [], 0
        for k in range(len(draws)):
            m = runs[(law, k)]
            if m["message"] != REACHED_END:
                failed += 1
                continue
            depth.append(m["max_abs_error_after_settling"]["z"])
        q = np.quantile(depth, [0.5, 0.95, 1.0]) if depth else np.full(3, np.nan)
        out["laws"][law] = {"failed": failed, "median_m": float(q[0]), "p95_m": float(q[1]), "max_m": float(q[2])}
    log(f"baseline Monte Carlo: {len(laws)} laws x {out['runs']} runs")
    return out


def _baseline_montecarlo_lines(data: dict) -> list[str]:
    """The Monte Carlo per law (same draws for every law)."""
    lines = [f"### Case II, Monte Carlo per law: the first {data['runs']} draws of case2-montecarlo, the same "
             "for every law", "", "| law | max depth error after settling: median | 95 % | max | failed |",
             "|---|---|---|---|---|"]
    for law, m in data["laws"].items():
        lines.append(f"| {law} | {m['median_m']:.3g} m | {m['p95_m']:.3g} m | {m['max_m']:.3g} m | {m['failed']} |")
    lines.append("")
    return lines


def _frequency_response(summary: dict, scenarios: dict, cache, out: Path) -> dict[str, Path]:
    """Case II's vehicle linearised at its set-point, open loop and under the LQR baseline (Fig. 12).

    Open loop: eta per earth-frame force v of the gravity-compensated model (the plant the
    PD and LQR baselines see). Closed loop: eta per eta_des under v = K_lin [e; e_dot], i.e.
    (C (sI - A + B K)^-1 B) (K_1 + s K_2) with e = eta_des - eta, e_dot = eta_des_dot - J nu.
    """
    from auvrac.runtime.linearize import frequency_response, linearize, lqr_feedback
    from auvrac.runtime.loader import load_model

    sc = baseline_scenario(scenarios["case2"], "lqr")
    vehicle = load_vehicle(sc.vehicle)
    model = load_model(vehicle, cache, compiled=False)
    p = model.parameter_vector("p", vehicle.nominal_values())
    setpoint = np.asarray(sc.reference.setpoints[-1], float)
    A, B, C, _ = linearize(model, p, setpoint, gravity_compensated=True)
    K_lin = lqr_feedback(model, p, setpoint, np.asarray(sc.controller.lqr_Q), np.asarray(sc.controller.lqr_R))
    J = np.array(model.function("J")(setpoint))
    K = np.hstack([K_lin[:, :6], K_lin[:, 6:] @ J])
    omega = np.logspace(-3, 2, 400)
    open_loop = frequency_response(A, B, C[:6], np.zeros((6, 6)), omega)
    closed = frequency_response(A - B @ K, B, C[:6], np.zeros((6, 6)), omega)
    closed = closed @ (K_lin[None, :, :6] + 1j * omega[:, None, None] * K_lin[None, :, 6:])
    gain = np.abs(np.diagonal(closed, axis1=1, axis2=2))                 # (k, 6)
    bandwidth = {}
    for i, axis in enumerate(AXES):
        below = np.nonzero(gain[:, i] < gain[0, i] / np.sqrt(2))[0]
        bandwidth[axis] = float(omega[below[0]]) if below.size else float("nan")
    summary["frequency_response"] = {
        "setpoint": setpoint.tolist(), "closed_loop_poles_max_real_1_per_s": float(
            np.linalg.eigvals(A - B @ K).real.max()),
        "bandwidth_rad_per_s": bandwidth,
        "open_loop_gain_at_0.1_rad_per_s": dict(zip(AXES, np.abs(np.diagonal(
            frequency_response(A, B, C[:6], np.zeros((6, 6)), [0.1])[0])).tolist(), strict=True))}
    fig = plots.fig_frequency_response(omega, open_loop, closed,
                                       "Fig. 12 (not in the paper): nps-auv2 linearised at Case II's set-point")
    return {"fig12": plots.save_figure(fig, out / "figures" / "fig12.png")}


def _frequency_lines(data: dict) -> list[str]:
    """The linearised vehicle's frequency response (Fig. 12)."""
    bw = data["bandwidth_rad_per_s"]
    return ["## Beyond the paper: the linearised vehicle (Fig. 12)", "",
            "nps-auv2 linearised at Case II's set-point (`auvrac.linearize`, CasADi Jacobians of the "
            "generated model), with gravity compensation. Open loop at rest, eta_i per force v_i is "
            "a double integrator, 1 / (M_ii omega^2): nps-auv2's damping is quadratic, zero at rest. "
            "Under the LQR baseline the slowest closed-loop pole has real part "
            f"{data['closed_loop_poles_max_real_1_per_s']:.3g} 1/s; the -3 dB bandwidth of eta_i per "
            "eta_des_i, rad/s: " + ", ".join(f"{a} {bw[a]:.3g}" for a in AXES) + ".", ""]


def _run_study(scenarios, out: Path, cache, duration, log, pending, started, workers=None,
               parts=tuple(PARTS)) -> Reproduction:
    results = simulate_many(scenarios, cache, workers)
    for name, r in results.items():
        log(f"{name}: {r.message} ({r.stats['wall_time'] * 1e3:.0f} ms)")
    files: dict[str, Path] = {}
    for name, r in results.items():
        for kind, path in r.save(out / "results", name).items():
            files[f"{name}.{kind}"] = path
    figs = _case_figures(results, scenarios, parts)
    paths = plots.save_figures({out / "figures" / f"{key}.png": job for key, job in figs.items()}, workers)
    files.update(zip(figs, paths, strict=True))
    summary = summarize(results, scenarios)
    summary["parts"] = list(parts)
    if pending is not None:
        log("verifying the Lyapunov bounds (auvrac verify) ...")
        summary["verifier"] = _verifier_table(pending.result())
        if duration is None:
            summary["along_runs"] = along_runs(CASES, cache, results)
    if "baselines" in parts:
        files.update(_baselines(summary, results, scenarios, out, cache, log, workers))
        summary["baseline_montecarlo"] = _baseline_montecarlo(scenarios, cache, log, workers)
        files.update(_frequency_response(summary, scenarios, cache, out))
    if "campaigns" in parts:
        files.update(_campaigns(summary, out, cache, duration, log, workers))
    summary["total_wall_time_s"] = time.perf_counter() - started
    atomic_write(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    atomic_write(out / "summary.md", _markdown(summary))
    files["summary.md"], files["summary.json"] = out / "summary.md", out / "summary.json"
    return Reproduction(results, summary, files)


def _case_figures(results: dict, scenarios: dict, parts: tuple[str, ...]) -> dict:
    """The figures of the runs themselves (Figs. 1-6, 7 and 10, 11), for the parts run: key -> (make, args)."""
    figs = {}
    if "paper" in parts:
        rho = load_vehicle(scenarios["case2"].vehicle).rho
        c03, c2 = results["case1-rho0.3"], results["case2"]
        figs.update({
            "fig1": (plots.fig_noise, (c03, "Fig. 1: zero-mean white Gaussian noise disturbance (Case I)")),
            "fig2": (plots.fig_attitude_errors, ({"rho = 1": results["case1-rho1"], "rho = 0.3": c03},
                                                 "Fig. 2: Case I, Theorem 1")),
            "fig3": (plots.fig_added_mass, (c03, rho, "Fig. 3: Case I, added-mass estimates, rho = 0.3")),
            "fig4": (plots.fig_attitude_errors, ({"Remark 5": c2}, "Fig. 4: Case II, biased sine from t = 10 s")),
            "fig5": (plots.fig_estimation_error, (c2, "Fig. 5: Case II, parameter estimation error")),
            "fig6": (plots.fig_selected_estimates, (c2, rho, "Fig. 6: Case II, Z_wdot, K_pdot, N_rdot estimates")),
        })
    if "pe" in parts:
        figs["fig11"] = (plots.fig_relative_estimates, (
            {name: results[name] for name in PE_CASES},
            "Fig. 11 (not in the paper): persistent excitation, BlueROV2 Heavy, estimate / plant value"))
    if "saturation" in parts:
        for st in SATURATION_STUDIES:
            figs[st.figure] = (plots.fig_saturation, (
                {st.law: results[st.plain], f"{st.law}, anti-windup": results[st.anti_windup]}, st.axis,
                f"Fig. {st.figure[3:]} (not in the paper): {st.title}"))
    return figs
