"""What the study measures of a run: errors after settling, forces, energies, estimates; the baselines' verdicts."""

from __future__ import annotations

import numpy as np

from auvrac.runtime.integration import REACHED_END
from auvrac.runtime.result import Result
from auvrac.runtime.scenario import Scenario

from .cases import AXES, CASES, CONVERGED, PE_CASES, SATURATION_STUDIES, SETTLE_TIME, SaturationStudy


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


def _case1_claims(summary: dict, scenarios: dict) -> list[str]:
    """The paper's claims on Case I against what was measured (rho, regulation, added mass)."""
    c1, c03 = summary["cases"].get("case1-rho1"), summary["cases"].get("case1-rho0.3")
    claims: list[str] = []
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
    return claims


def _case2_claims(summary: dict, scenarios: dict) -> list[str]:
    """The paper's claims on Case II against what was measured (regulation, convergence)."""
    claims: list[str] = []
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
    return claims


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
    claims = _case1_claims(summary, scenarios) + _case2_claims(summary, scenarios)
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


def run_metrics(r: Result) -> dict:
    """A run's metrics after :data:`SETTLE_TIME` and its message (what a worker sends back)."""
    return {**_metrics(r, SETTLE_TIME), "message": r.message}


def run_errors(r: Result) -> dict:
    """A run's max errors after :data:`SETTLE_TIME` and its message: what the Monte Carlo per law
    keeps (without the diagnostics every other metric evaluates: 20 ms a run)."""
    return {"max_abs_error_after_settling": _max_error_after_settling(r, SETTLE_TIME), "message": r.message}
