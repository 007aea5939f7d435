"""The ``auvrac`` command line: a thin layer over auvrac.derive and auvrac.runtime.

With :mod:`auvrac.app.pipeline` and :mod:`auvrac.app.study`, the one place that
calls both stages. Library code raises; only here are exceptions turned into
messages and exit statuses:

- 0: success;
- 1: the requested check, verification or run failed (results are kept);
- 2: bad input (a malformed file, an unknown name, an unusable output path,
  a missing or stale piece of generated code);
- 130: interrupted by Ctrl-C (what was computed is kept, marked interrupted);
- 70: an internal error, a bug in auvrac (its traceback is shown).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Sequence

from auvrac.app.cli_identify import cmd_excite, cmd_identify
from auvrac.app.cli_parser import build_parser
from auvrac.app.cli_plot import cmd_plot
from auvrac.core.errors import AuvracError, BadInputError, StaleCodeError, disk_full

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED",
           "EXIT_INTERNAL", "EXIT_PIPE", "EXIT_TERMINATED", "Terminated"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_INTERNAL = 0, 1, 2, 130, 70
#: A closed pipe (128 + SIGPIPE) and SIGTERM (128 + 15), as a shell reports them.
EXIT_PIPE, EXIT_TERMINATED = 141, 143


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


def _cmd_check(args: argparse.Namespace) -> int:
    from auvrac.core.vehicle import load_vehicle, shipped_vehicles
    from auvrac.derive.checks import run_checks

    if args.list:
        print("\n".join(shipped_vehicles()))
        return EXIT_OK
    if args.vehicle is None:
        raise BadInputError("no vehicle given", "give a shipped name (auvrac check --list) or a path to a .toml file")
    vehicle = load_vehicle(args.vehicle)
    results, timings = run_checks(vehicle, points=args.points, seed=args.seed)
    width = max(len(r.name) for r in results)
    print(f"auvrac check {vehicle.name}  ({vehicle.path})")
    print(f"derived plant and controller models in {timings['derive_s']:.2f} s, "
          f"checked in {timings['check_s']:.2f} s\n")
    print(f"{'model':<11} {'check':<{width}}  {'result':<6}  {'method':<17}  max rel. error")
    for r in results:
        extra = "   ".join(x for x in (r.info, "" if r.passed else f"worst at {r.where}") if x)
        print(f"{r.model:<11} {r.name:<{width}}  {'pass' if r.passed else 'FAIL':<6}  {r.method:<17}  "
              f"{r.error:.1e}" + (f"   {extra}" if extra else ""))
    failed = [r for r in results if not r.passed]
    print(f"\n{len(results) - len(failed)} of {len(results)} checks passed"
          + (f"; FAILED: {', '.join(f'{r.model}: {r.name}' for r in failed)}" if failed else ""))
    return EXIT_FAILED if failed else EXIT_OK


def _cmd_generate(args: argparse.Namespace) -> int:
    from auvrac.app.pipeline import ensure_closed_loop, ensure_model, shipped_closed_loops
    from auvrac.core.laws import law_info
    from auvrac.core.output_paths import check_output_folder
    from auvrac.core.vehicle import load_vehicle, shipped_vehicles

    names = shipped_vehicles() if args.all else args.vehicle
    if not names:
        raise BadInputError("no vehicle given", "give a vehicle (shipped name or .toml path), or --all")
    for law in args.controller:
        law_info(law)
    if args.out:
        from auvrac.runtime.cache import package_generated_dir

        # the one folder inside the package that may be written: the shipped code's own, refreshed
        check_output_folder(args.out, "folder for the sources", allowed=package_generated_dir())
    vehicles = [load_vehicle(name) for name in names]
    # --all: every shipped bundle, the committed closed loops included
    shipped = shipped_closed_loops() if args.all else []
    for vehicle in vehicles:
        reports = [ensure_model(vehicle, out=args.out, cache=args.cache, force=args.force)]
        loops = [(law, args.actuated, args.sea) for law in args.controller]
        loops += [(law, act, sea) for name, law, act, sea in shipped
                  if name == vehicle.name and (law, act, sea) not in loops]
        reports += [ensure_closed_loop(vehicle, law, out=args.out, cache=args.cache, force=args.force,
                                       actuated=actuated, sea=sea) for law, actuated, sea in loops]
        for report in reports:
            timing = ", ".join(f"{k} {v:.2f} s" for k, v in report.seconds.items())
            if report.status.startswith("up to date"):
                print(f"{report.bundle}: {report.status} ({report.folder}, library {report.library})")
            else:
                print(f"{report.bundle}: {report.status} ({timing})\n  sources: {report.folder}\n"
                      f"  library: {report.library}")
    return EXIT_OK


class _Progress:
    """A tqdm bar on stderr for runs that take a while (tqdm hides itself on short ones)."""

    def __init__(self, label: str) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=None, desc=label, unit="s", file=sys.stderr, delay=1.0, leave=False,
                        bar_format="{desc}: t = {n:.1f} / {total:.1f} s [{elapsed}<{remaining}]")
        self.last = 0.0

    def __call__(self, t: float, t_end: float) -> None:
        self.bar.total = t_end
        self.bar.update(t - self.last)
        self.last = t

    def close(self) -> None:
        self.bar.close()


def _software_in_the_loop(args: argparse.Namespace, scenario, vehicle):
    """The exported law at --controller-rate against the continuous plant (runtime/sil.py).

    A package given with --exported must be intact and current (`auvrac export --check`), and of the
    scenario's vehicle and law; without --exported the scenario's law is exported now.
    """
    import tempfile

    from auvrac.app.export import check_export, export_law
    from auvrac.app.pipeline import ensure_for
    from auvrac.runtime.controller import Controller
    from auvrac.runtime.sil import sil_vehicle, simulate_sil

    ensure_for(sil_vehicle(scenario), scenario.controller.law, cache=args.cache, log=_stderr, actuated=True,
               sea=scenario.sea is not None)
    folder = args.exported
    if folder is None:
        folder = tempfile.mkdtemp(prefix="auvrac-export-")
        export_law(vehicle.path, scenario.controller.law, folder, rate=args.controller_rate,
                   scenario=scenario.path, cache=args.cache, overwrite=True, log=_stderr)
    else:
        ok, reasons = check_export(folder)
        if not ok:
            raise StaleCodeError(f"the package in {folder} is stale: " + "; ".join(reasons),
                                 f"refresh it: auvrac export {vehicle.path} --law {scenario.controller.law} "
                                 f"--scenario {scenario.path} --out {folder} --overwrite")
    _stderr(f"software in the loop: {scenario.name} with the exported law ({folder}) at "
            f"{args.controller_rate:g} Hz")
    return simulate_sil(scenario, Controller(folder, precision=args.precision), args.controller_rate,
                        cache=args.cache)


def _with_run_options(scenario, duration: float | None, output_step: float | None):
    """The scenario with ``--duration`` and ``--output-step`` (s) applied; a misfit names the options."""
    from auvrac.core.errors import ScenarioError

    changes = {k: v for k, v in (("duration", duration), ("output_step", output_step)) if v is not None}
    if not changes:
        return scenario
    try:
        return scenario.replace_run(**changes)
    except ScenarioError as exc:
        given = " ".join(f"--{k.replace('_', '-')} {v:g}" for k, v in changes.items())
        raise BadInputError(f"{given} does not fit scenario {scenario.name!r}: {exc.problem}", exc.fix) from None


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from auvrac.app.pipeline import ensure_scenario
    from auvrac.core.output_paths import check_not_overwriting, check_output_folder
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.result import result_paths
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.simulate import simulate

    scenario = _with_run_options(load_scenario(args.scenario), args.duration, args.output_step)
    check_output_folder(args.out, "folder for the results")
    check_not_overwriting(result_paths(args.out, scenario.name).values(), args.overwrite,
                          f"results of scenario {scenario.name!r}")
    vehicle = load_vehicle(scenario.vehicle)
    if args.exported is not None and args.controller_rate is None:
        raise BadInputError("--exported needs --controller-rate HZ (the rate the package is stepped at)",
                            "add --controller-rate, e.g. the package's own rate")
    if args.controller_rate is not None:
        from auvrac.app.export import RATE_RANGE

        if not (np.isfinite(args.controller_rate) and RATE_RANGE[0] <= args.controller_rate <= RATE_RANGE[1]):
            raise BadInputError(f"--controller-rate {args.controller_rate:g} Hz",
                                f"give a sampling rate from {RATE_RANGE[0]:g} to {RATE_RANGE[1]:g} Hz, "
                                "e.g. --controller-rate 100")
        result = _software_in_the_loop(args, scenario, vehicle)
    else:
        ensure_scenario(scenario, cache=args.cache, log=_stderr, vehicle=vehicle)
        _stderr(f"simulating {scenario.name}: {scenario.simulation.duration:g} s of simulated time")
        progress = _Progress(f"simulating {scenario.name}")
        try:
            result = simulate(scenario, cache=args.cache, progress=progress)
        finally:
            progress.close()
    if args.no_figures:
        paths = result.save(args.out, overwrite=args.overwrite)
    else:
        from auvrac.runtime.run_figures import save_and_draw

        paths = save_and_draw(result, args.out, scenario.name, overwrite=args.overwrite)
    e = result["e"][:, -1]
    print(f"{scenario.name}: {result.message}")
    print(f"  wall time {result.stats['wall_time'] * 1e3:.1f} ms, {result.stats['nsteps']} steps, "
          f"{result.nfev} RHS and {result.njev} Jacobian evaluations")
    print(f"  final error: position {np.array2string(e[:3], precision=4)} m, "
          f"attitude {np.array2string(np.rad2deg(e[3:]), precision=3)} deg")
    from auvrac.runtime.path_metrics import summary_lines

    for line in summary_lines(result):
        print(f"  {line}")
    print("  wrote " + ", ".join(str(p) for p in paths.values()))
    if result.status == -2:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.success else EXIT_FAILED


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time

    from auvrac.app.study import reproduce

    t = time.perf_counter()
    rep = reproduce(args.out, cache=args.cache, duration=args.duration, log=_stderr, workers=args.workers,
                    parts=args.only)
    print((rep.files["summary.md"]).read_text())
    print(f"wrote {len(rep.files)} files under {args.out} in {time.perf_counter() - t:.1f} s")
    if any(r.status == -2 for r in rep.results.values()):
        return EXIT_INTERRUPTED
    return EXIT_OK if rep.passed else EXIT_FAILED


def _print_certificate(label: str, cert) -> None:
    print(f"== {label}: {'ACCEPTED' if cert.passed else 'REJECTED'}  [{cert.seconds:.1f} s]")
    print(f"   claim: {cert.claim}")
    for step in cert.steps:
        print(f"   {'ok  ' if step.passed else 'FAIL'} {step.step}" + (f"  [{step.lemma}]" if step.lemma else ""))
        print(f"        {step.detail}")
    if cert.counterexample:
        shown = cert.counterexample_summary() if hasattr(cert, "counterexample_summary") else \
            {k: round(v, 4) for k, v in list(cert.counterexample.items())[:12]}
        print(f"   counterexample (the entries that matter most): {shown}")
    print()


def _verify_runs(cache) -> int:
    """The integrated inequalities along the shipped runs, and alpha's size for nps-auv2, printed."""
    import numpy as np

    from auvrac.app.study import CASES, along_runs

    report = along_runs(list(CASES), cache=cache)
    mm = report["inertia_mismatch"]
    print(f"nps-auv2, |phi|, |theta| <= {mm['envelope_deg']:.0f} deg, any yaw: max ||M_eta - M0|| = "
          f"{mm['alpha1']:.4g} (at {np.round(mm['alpha1_at_deg'], 1)} deg), max ||dM_eta/dt|| per rad/s = "
          f"{mm['alpha2_per_rad_s']:.4g}")
    ok = True
    for name, r in report["runs"].items():
        ok &= r["holds"]
        print(f"{name}: integrated inequality ({r['law']}) {'holds' if r['holds'] else 'VIOLATED'} at every "
              f"output time; smallest margin {r['smallest']:.4g} at t = {r['at_t']:.2f} s "
              f"(relative {r['relative']:.2e}); alpha = {r['alpha']:.4g}, beta = {r['beta']:.4g}")
    return EXIT_OK if ok else EXIT_FAILED


def _cmd_verify(args: argparse.Namespace) -> int:
    from auvrac.app.verification import check_certificate_target, verify_file, verify_laws, write_certificates

    if args.json:
        check_certificate_target(args.json, args.overwrite, args.file)
    if args.runs:
        return _verify_runs(args.cache)
    if args.file:
        certificates = [verify_file(args.file, points=args.points, seed=args.seed)]
        _print_certificate(f"{certificates[0].law} ({args.file})", certificates[0])
        ok = certificates[0].passed
    else:
        certificates, ok, summary = verify_laws(args.controller, args.as_printed, points=args.points, seed=args.seed,
                                                printer=_print_certificate)
        print(summary)
    if args.json:
        write_certificates(args.json, certificates)
    return EXIT_OK if ok else EXIT_FAILED


def _cmd_export(args: argparse.Namespace) -> int:
    import numpy as np

    from auvrac.app.export import check_export, check_sampled, export_law

    if args.check:
        from auvrac.app.fmu import check_fmu

        ok, reasons = (check_fmu if args.check.endswith(".fmu") else check_export)(args.check)
        print(f"{args.check}: " + ("matches the vehicle and law it was exported from" if ok else
                                   "STALE: " + "; ".join(reasons) + " (re-export it)"))
        return EXIT_OK if ok else EXIT_FAILED
    if args.fmu or args.plant:
        return _export_fmu(args)
    if not args.vehicle or not args.law or not args.out:
        raise BadInputError("export needs VEHICLE, --law and --out (or --check DIR)",
                            "e.g. auvrac export nps-auv2 --law remark5 --out nps_remark5")
    from auvrac.core.output_paths import check_output_folder

    check_output_folder(args.out, "folder for the exported package")
    files = export_law(args.vehicle, args.law, args.out, rate=args.rate, name=args.name, scenario=args.scenario,
                       cache=args.cache, overwrite=args.overwrite, update=args.update, log=print)
    print(f"wrote {len(files)} files under {args.out}: " + ", ".join(f.name for f in files))
    print(f"  build: cd {args.out} && make && ./{files[0].stem}_example")
    if not args.check_sampled:
        return EXIT_OK
    report = check_sampled(args.out, scenario=args.scenario, cache=args.cache)
    deg = np.r_[np.ones(3), np.full(3, 180 / np.pi)]
    print(f"sampled check at {report['rate_hz']:g} Hz (the scenario's actuators and sensors on): "
          f"{report['message']}")
    print("  largest |eta_sampled - eta_continuous| (m, m, m, deg, deg, deg): "
          + np.array2string(report["largest_difference"] * deg, precision=4))
    after = report["error_after_settling"]
    print("  largest error after settling, continuous: " + np.array2string(after["continuous"] * deg, precision=4)
          + "; sampled: " + np.array2string(after["sil"] * deg, precision=4))
    return EXIT_OK if report["status"] == 0 else EXIT_FAILED


def _export_fmu(args: argparse.Namespace) -> int:
    """``auvrac export VEHICLE --law LAW --fmu OUT.fmu`` or ``--plant --fmu OUT.fmu``."""
    from auvrac.app.fmu import export_law_fmu, export_plant_fmu

    if not args.vehicle or not args.fmu or args.plant == bool(args.law) or args.out or args.check_sampled:
        raise BadInputError("an FMU export needs VEHICLE, --fmu OUT.fmu and one of --law LAW or --plant "
                            "(no --out or --check-sampled)",
                            "e.g. auvrac export nps-auv2 --law remark5-floor --scenario case2-sampled --rate 50 "
                            "--fmu law.fmu, or auvrac export nps-auv2 --plant --fmu plant.fmu")
    if args.plant:
        path = export_plant_fmu(args.vehicle, args.fmu, cache=args.cache, overwrite=args.overwrite,
                                actuators=False if args.no_actuators else None)
    else:
        path = export_law_fmu(args.vehicle, args.law, args.fmu, rate=args.rate, scenario=args.scenario,
                              cache=args.cache, overwrite=args.overwrite, update=args.update, log=print)
    print(f"wrote {path} (FMI 2.0 {'Model Exchange' if args.plant else 'Co-Simulation'}, linux64 binary and "
          "sources)")
    return EXIT_OK


def _campaign_summary(folder: str) -> int:
    """``auvrac campaign --summary DIR``: the table and figures of a finished campaign."""
    from pathlib import Path

    from auvrac.core.names import check_path_text, shown
    from auvrac.runtime.campaign_result import open_campaign
    from auvrac.runtime.campaign_summary import summary_figures, summary_table

    problem = check_path_text(folder, "campaign")
    if problem is not None:
        raise BadInputError(f"{shown(folder)}: {problem}", "give the --out of a campaign")
    try:
        files = sorted(Path(folder).glob("*.nc"))
    except OSError as exc:
        raise BadInputError(f"{shown(folder)} cannot be read ({exc.strerror})",
                            "give the --out of a campaign") from None
    if not files:
        raise BadInputError(f"{shown(folder)} holds no campaign result (*.nc)", "give the --out of a campaign")
    try:
        ds = open_campaign(files[0])                      # an older file in today's layout
    except (OSError, ValueError) as exc:
        raise BadInputError(f"{files[0]} cannot be read as a campaign result ({type(exc).__name__}: "
                            f"{str(exc)[:200]})", "rerun the campaign with --resume to write it again") from None
    missing = [v for v in ("status", "message") if v not in ds] + ([] if "campaign" in ds.attrs else ["campaign"])
    if missing:
        raise BadInputError(f"{files[0]} is not an auvrac campaign's result (no {', '.join(missing)})",
                            "give the --out folder of an auvrac campaign")
    print(summary_table(ds), end="")
    for f in summary_figures(ds, Path(folder) / "figures"):
        print(f"  figure: {f}")
    return EXIT_OK


def _cmd_campaign(args: argparse.Namespace) -> int:
    if args.summary:
        return _campaign_summary(args.summary)
    if not args.campaign:
        raise BadInputError("no campaign given", "give a campaign file or shipped name (case2-montecarlo, "
                            "rho-sweep), or --summary DIR")
    from auvrac.app.campaign import run_campaign

    ds = run_campaign(args.campaign, out=args.out, workers=args.workers, scheduler=args.scheduler,
                      resume=args.resume, cache=args.cache, keep_every=args.keep_trajectories or 0,
                      lyapunov=not args.no_lyapunov, log=_stderr, progress=True,
                      connect_timeout=args.connect_timeout, worker_timeout=args.worker_timeout)
    failed = int((ds["status"].values != 0).sum())
    print(f"{ds.attrs['campaign']}: {ds.sizes['run']} runs, {failed} failed or stopped early; "
          f"wrote {ds.attrs['written_to']}")
    return EXIT_FAILED if failed else EXIT_OK


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that what Ctrl-C keeps is kept (exit 143)."""


def _on_sigterm(signum, frame) -> None:
    raise Terminated


def _quiet_stdout() -> None:
    """After a closed pipe: send what is left of stdout to /dev/null, so the exit is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _command_line(argv: Sequence[str] | None) -> str:
    """The command line for a bug report, long arguments shortened."""
    words = sys.argv[1:] if argv is None else list(argv)
    return " ".join(w if len(w) <= 200 else f"{w[:80]}...({len(w)} characters)" for w in words)


def _run(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    """The command of ``args`` with every way it can end turned into an exit status and one message."""
    def show_warning(message, category, filename, lineno, file=None, line=None):  # one line, no source echo
        print(f"auvrac {args.command}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = show_warning
            return COMMANDS[args.command](args)
    except AuvracError as exc:
        print(f"auvrac {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except Terminated:
        print(f"auvrac {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"auvrac {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:                           # `auvrac ... | head`: the reader has what it wanted
        _quiet_stdout()
        return EXIT_PIPE
    except Exception as exc:
        full = disk_full(exc, "the output")
        if full is not None:
            print(f"auvrac {args.command}: error: {full}", file=sys.stderr)
            return full.exit_code
        traceback.print_exc()                         # a bug: show it in full and ask for a report
        print(f"auvrac {args.command}: internal error (a bug in auvrac). Please report it with the command "
              f"line `auvrac {_command_line(argv)}` and the traceback above.", file=sys.stderr)
        return EXIT_INTERNAL


COMMANDS = {"check": _cmd_check, "generate": _cmd_generate, "simulate": _cmd_simulate, "plot": cmd_plot,
            "reproduce": _cmd_reproduce, "verify": _cmd_verify, "export": _cmd_export,
            "identify": cmd_identify, "excite": cmd_excite, "campaign": _cmd_campaign}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 success, 1 a check/verification/run failed, 2 bad input or a bad environment (a full
        disk, an unreachable cluster), 130 interrupted, 141 a closed pipe, 143 terminated
        (SIGTERM), 70 an internal error.
    """
    args = build_parser().parse_args(argv)
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main else None
    try:
        return _run(args, argv)
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

