"""The study's summary in Markdown: one section per part, the measured numbers, where they differ from the paper."""

from __future__ import annotations

from .cases import AXES, PARTS, SETTLE_TIME
from .measures import baseline_verdicts


def summary_markdown(summary: dict) -> str:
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


def verifier_table(certificates) -> dict:
    return {c.law: {"passed": c.passed, "claim": c.claim, "margin": c.margin, "seconds": c.seconds}
            for c in certificates}


def _baseline_montecarlo_lines(data: dict) -> list[str]:
    """The Monte Carlo per law (same draws for every law)."""
    lines = [f"### Case II, Monte Carlo per law: the first {data['runs']} draws of case2-montecarlo, the same "
             "for every law", "", "| law | max depth error after settling: median | 95 % | max | failed |",
             "|---|---|---|---|---|"]
    for law, m in data["laws"].items():
        lines.append(f"| {law} | {m['median_m']:.3g} m | {m['p95_m']:.3g} m | {m['max_m']:.3g} m | {m['failed']} |")
    lines.append("")
    return lines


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
