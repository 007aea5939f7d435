"""`auvrac reproduce`: the study end to end, into a staging folder moved into place when complete."""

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

from auvrac.app.pipeline import ensure_all
from auvrac.app.verification import law_jobs, start_certificates
from auvrac.core.errors import BadInputError, OutputPathError, ScenarioError
from auvrac.core.output_paths import check_output_folder
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime import plots
from auvrac.runtime.batch import simulate_many
from auvrac.runtime.build import atomic_write
from auvrac.runtime.cache import file_mode
from auvrac.runtime.integration import REACHED_END
from auvrac.runtime.result import Result
from auvrac.runtime.scenario import load_scenario

from .cases import (
    AXES,
    BASELINE_CASES,
    BASELINE_MONTECARLO_RUNS,
    BASELINES,
    CAMPAIGNS,
    CASES,
    PARTS,
    PE_CASES,
    SATURATION_STUDIES,
    baseline_name,
    baseline_scenario,
    study_parts,
)
from .inequalities import along_runs
from .measures import run_errors, run_metrics, summarize
from .summary import summary_markdown, verifier_table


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


#: Random points of the verifier's counterexample search in the study (as ``auvrac verify``).
VERIFIER_POINTS = 10_000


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
    from auvrac.core.output_lock import hold_folder

    log = log or (lambda s: None)
    final = Path(out)
    check_output_folder(final, "reproduction folder")
    with hold_folder(final, "reproduction", beside=True):
        _remove_abandoned(final, log)
        return _reproduce_held(final, cache, duration, log, verify, workers, study_parts(parts))


def _remove_abandoned(final: Path, log: Callable[[str], None]) -> None:
    """Remove the staging folders a killed reproduction into ``final`` left (none is in use: we hold the lock)."""
    abandoned = [*final.parent.glob(f".{final.name}.partial-*"), *final.parent.glob(f".{final.name}.old-*")]
    for folder in abandoned:
        shutil.rmtree(folder, ignore_errors=True)
    if abandoned:
        log(f"removed {len(abandoned)} folders a stopped reproduction left beside {final}")


def _reproduce_held(final: Path, cache, duration, log, verify: bool, workers, parts) -> Reproduction:
    """:func:`reproduce` once the output folder's lock is held."""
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
            steps = sorted({v.simulation.output_step for v in scenarios.values()})
            raise BadInputError(f"a duration of {duration:g} s does not fit every run of the study: {exc.problem}",
                                f"give a duration of at least {steps[-1]:g} s that is a multiple of "
                                f"{', '.join(f'{s:g}' for s in steps)} s") from None
    # The verifier's processes start first (forked before any thread), and work while the
    # code is compiled (the compilers in threads) and the runs are simulated.
    verify = verify and "paper" in parts
    pending = start_certificates(law_jobs(None, False), VERIFIER_POINTS, 0, workers, cache) if verify else None
    out = None
    try:
        pairs = [(load_vehicle(sc.vehicle), sc.controller.law, sc.actuated, sc.sea is not None)
                 for sc in scenarios.values()]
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


def _baselines(summary: dict, results: dict, scenarios: dict, out: Path, cache, log,
               workers: int | None = None) -> dict[str, Path]:
    """The baselines on Case I, Case II and the PE reference, against the paper's law: a table and Fig. 9."""
    rows = []
    runs = {}
    baseline = simulate_many({baseline_name(case, law): baseline_scenario(scenarios[case], law)
                              for case in BASELINE_CASES for law in BASELINES}, cache, workers, run_metrics)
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
    draws = [dataclasses.replace(apply_overrides(campaign.base, campaign.overrides(k)), simulation=case2.simulation)
             for k in range(out["runs"])]
    runs = simulate_many({(law, k): drawn if law == case2.controller.law else baseline_scenario(drawn, law)
                          for law in laws for k, drawn in enumerate(draws)}, cache, workers, run_errors)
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


def _run_study(scenarios, out: Path, cache, duration, log, pending, started, workers=None,
               parts=tuple(PARTS)) -> Reproduction:
    results = simulate_many(scenarios, cache, workers)
    for name, r in results.items():
        log(f"{name}: {r.message} ({r.stats['wall_time'] * 1e3:.0f} ms)")

    def save_results() -> dict[str, Path]:
        return {f"{name}.{kind}": path for name, r in results.items()
                for kind, path in r.save(out / "results", name).items()}

    figs = _case_figures(results, scenarios, parts)
    # the runs' files are written here while the workers draw the figures
    paths, files = plots.save_figures_beside({out / "figures" / f"{key}.png": job for key, job in figs.items()},
                                             save_results, workers)
    files.update(zip(figs, paths, strict=True))
    summary = summarize(results, scenarios)
    summary["parts"] = list(parts)
    if pending is not None:
        log("verifying the Lyapunov bounds (auvrac verify) ...")
        summary["verifier"] = verifier_table(pending.result())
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
    atomic_write(out / "summary.md", summary_markdown(summary))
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
