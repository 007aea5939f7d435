"""The ``auvrac`` command line: a thin layer over auvrac.derive and auvrac.runtime.

This module is the one place that calls both stages. Library code raises;
only here are exceptions turned into messages and exit codes:

- 0: success;
- 1: the requested check, verification or run failed;
- 2: bad input (a malformed file, an unknown name, a missing compiler).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _cmd_check(args: argparse.Namespace) -> int:
    from auvrac.derive.checks import run_checks
    from auvrac.vehicle import load_vehicle, shipped_vehicles

    if args.list:
        print("\n".join(shipped_vehicles()))
        return EXIT_OK
    if args.vehicle is None:
        raise ValueError("give a vehicle: a shipped name (auvrac check --list) or a path to a .toml file")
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
    from auvrac.pipeline import ensure_model
    from auvrac.vehicle import load_vehicle, shipped_vehicles

    names = shipped_vehicles() if args.all else args.vehicle
    if not names:
        raise ValueError("give a vehicle (shipped name or .toml path), or --all for the shipped ones")
    from auvrac.pipeline import ensure_closed_loop
    from auvrac.runtime.scenario import LAWS

    for law in args.controller:
        if law not in LAWS:
            raise ValueError(f"unknown controller {law!r}; known: {', '.join(LAWS)}")
    for name in names:
        vehicle = load_vehicle(name)
        reports = [ensure_model(vehicle, out=args.out, cache=args.cache, force=args.force)]
        reports += [ensure_closed_loop(vehicle, law, out=args.out, cache=args.cache, force=args.force)
                    for law in args.controller]
        for report in reports:
            timing = ", ".join(f"{k} {v:.2f} s" for k, v in report.seconds.items())
            if report.status == "up to date":
                print(f"{report.bundle}: up to date ({report.folder}, library {report.library})")
            else:
                print(f"{report.bundle}: {report.status} ({timing})\n  sources: {report.folder}\n"
                      f"  library: {report.library}")
    return EXIT_OK


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from auvrac.pipeline import ensure_closed_loop, ensure_model
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.simulate import simulate
    from auvrac.vehicle import load_vehicle

    scenario = load_scenario(args.scenario)
    vehicle = load_vehicle(scenario.vehicle)
    for report in (ensure_model(vehicle, cache=args.cache),
                   ensure_closed_loop(vehicle, scenario.controller.law, cache=args.cache)):
        if report.status != "up to date":
            print(f"{report.bundle}: {report.status} "
                  f"({', '.join(f'{k} {v:.1f} s' for k, v in report.seconds.items())})", file=sys.stderr)

    def progress(t: float, t_end: float) -> None:
        print(f"\r  simulating {scenario.name}: t = {t:7.2f} / {t_end:.2f} s", end="", file=sys.stderr)

    result = simulate(scenario, cache=args.cache, progress=progress)
    print(file=sys.stderr)
    paths = result.save(args.out)
    e = result["e"][:, -1]
    print(f"{scenario.name}: {result.message}")
    print(f"  wall time {result.stats['wall_time'] * 1e3:.1f} ms, {result.stats['nsteps']} steps, "
          f"{result.nfev} RHS and {result.njev} Jacobian evaluations")
    print(f"  final error: position {np.array2string(e[:3], precision=4)} m, "
          f"attitude {np.array2string(np.rad2deg(e[3:]), precision=3)} deg")
    print("  wrote " + ", ".join(str(p) for p in paths.values()))
    return EXIT_OK if result.success else EXIT_FAILED


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time

    from auvrac.reproduce import reproduce

    t = time.perf_counter()
    rep = reproduce(args.out, cache=args.cache, duration=args.duration,
                    log=lambda line: print(line, file=sys.stderr))
    print((rep.files["summary.md"]).read_text())
    print(f"wrote {len(rep.files)} files under {args.out} in {time.perf_counter() - t:.1f} s")
    return EXIT_OK if all(r.success for r in rep.results.values()) else EXIT_FAILED


def _print_certificate(label: str, cert) -> None:
    print(f"== {label}: {'ACCEPTED' if cert.passed else 'REJECTED'}  [{cert.seconds:.1f} s]")
    print(f"   claim: {cert.claim}")
    for step in cert.steps:
        print(f"   {'ok  ' if step.passed else 'FAIL'} {step.step}" + (f"  [{step.lemma}]" if step.lemma else ""))
        print(f"        {step.detail}")
    if cert.counterexample:
        shown = {k: round(v, 4) for k, v in list(cert.counterexample.items())[:12]}
        print(f"   counterexample (first entries): {shown}")
    print()


def _write_json(path: str, certificates) -> None:
    import json
    from pathlib import Path

    from auvrac.runtime.build import atomic_write

    atomic_write(Path(path), json.dumps([c.to_dict() for c in certificates], indent=1) + "\n")


def _law_from_file(path: str, sig):
    import importlib.util
    from pathlib import Path

    file = Path(path)
    if not file.is_file():
        raise ValueError(f"{path}: no such file; give a Python file that defines declare(sig)")
    spec = importlib.util.spec_from_file_location(f"auvrac_user_law_{file.stem}", file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if not callable(getattr(module, "declare", None)):
        raise ValueError(f"{path}: defines no declare(sig) -> ControllerLaw; see examples/sigma_modification.py")
    return module.declare(sig)


def _verify_runs(args: argparse.Namespace) -> int:
    from auvrac.reproduce import CASES, along_runs

    report = along_runs([c for c in CASES], cache=args.cache)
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
    from auvrac.derive.controllers import ERRATA, declare, signals
    from auvrac.derive.verifier import VERIFY_P, verify

    if args.file:
        law = _law_from_file(args.file, signals(6, VERIFY_P))
        cert = verify(law, points=args.points, seed=args.seed)
        _print_certificate(f"{law.name} ({args.file})", cert)
        if args.json:
            _write_json(args.json, [cert])
        return EXIT_OK if cert.passed else EXIT_FAILED
    if args.runs:
        return _verify_runs(args)
    names = [args.controller] if args.controller else ["theorem1", "theorem2", "remark5"]
    jobs = []
    for name in names:
        jobs.append((name, ()))
        if args.as_printed:
            applicable = ERRATA if name == "theorem1" else tuple(e for e in ERRATA if e != "tau_s_sign")
            jobs += [(name, (erratum,)) for erratum in applicable]
    certificates = []
    for name, errata in jobs:
        law = declare(name, signals(6, VERIFY_P), errata)
        cert = verify(law, points=args.points, seed=args.seed)
        certificates.append(cert)
        _print_certificate(name + (f" as printed ({', '.join(errata)})" if errata else " (corrected)"), cert)
    if args.json:
        _write_json(args.json, certificates)
    expected = [(not errata) for _, errata in jobs]
    ok = all(c.passed == want for c, want in zip(certificates, expected, strict=True))
    summary = ", ".join(f"{c.law}{'/' + '+'.join(c.errata) if c.errata else ''}: "
                        f"{'accepted' if c.passed else 'rejected'}" for c in certificates)
    print(f"summary: {summary}")
    if args.as_printed:
        print("as printed, every erratum must be rejected and every corrected law accepted: "
              + ("yes" if ok else "NO"))
        return EXIT_OK if ok else EXIT_FAILED
    return EXIT_OK if all(c.passed for c in certificates) else EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``auvrac`` command."""
    parser = argparse.ArgumentParser(prog="auvrac", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    check = sub.add_parser("check", help="derive a vehicle's model and run its structural checks")
    check.add_argument("vehicle", nargs="?", help="shipped vehicle name or path to a .toml file")
    check.add_argument("--points", type=int, default=200, help="random points per numeric check")
    check.add_argument("--seed", type=int, default=0, help="seed of the random points")
    check.add_argument("--list", action="store_true", help="list the shipped vehicles")
    check.set_defaults(run=_cmd_check)

    gen = sub.add_parser("generate", help="generate and compile a vehicle's C code (idempotent)")
    gen.add_argument("vehicle", nargs="*", help="shipped vehicle names or .toml paths")
    gen.add_argument("--all", action="store_true", help="every shipped vehicle")
    gen.add_argument("--out", help="folder for the sources (default: <cache>/sources; "
                     "'generated' in a checkout refreshes the committed files)")
    gen.add_argument("--cache", help="cache folder for compiled libraries (default $AUVRAC_CACHE "
                     "or ~/.cache/auvrac)")
    gen.add_argument("--force", action="store_true", help="regenerate even when up to date")
    gen.add_argument("--controller", action="append", default=[], metavar="LAW",
                     help="also generate the closed loop under LAW (theorem1, theorem2, remark5, ...)")
    gen.set_defaults(run=_cmd_generate)

    sim = sub.add_parser("simulate", help="simulate a scenario (regenerating what is stale)")
    sim.add_argument("scenario", help="shipped scenario name or path to a .toml file")
    sim.add_argument("--out", default="results", help="folder for the NPZ, JSON and CSV (default results/)")
    sim.add_argument("--cache", help="cache folder for compiled libraries")
    sim.set_defaults(run=_cmd_simulate)

    rep = sub.add_parser("reproduce", help="reproduce the paper's simulation study (figures 1-6, summary)")
    rep.add_argument("--out", default="reproduction", help="output folder (default reproduction/)")
    rep.add_argument("--cache", help="cache folder for compiled libraries")
    rep.add_argument("--duration", type=float, help="shorten every run to this many seconds")
    rep.set_defaults(run=_cmd_reproduce)

    ver = sub.add_parser("verify", help="verify the controllers' Lyapunov bounds symbolically")
    ver.add_argument("--controller", choices=["theorem1", "theorem2", "remark5", "theorem2-alpha-dz",
                                              "remark5-alpha-dz"], help="one controller (default: the three)")
    ver.add_argument("--as-printed", action="store_true",
                     help="also check each printed erratum of the paper (each must be rejected)")
    ver.add_argument("--json", help="write the certificates as JSON")
    ver.add_argument("--file", help="verify a controller declared in a Python file (declare(sig) -> law)")
    ver.add_argument("--runs", action="store_true",
                     help="check the integrated inequalities along the shipped runs and alpha for nps-auv2")
    ver.add_argument("--cache", help="cache folder for compiled libraries (with --runs)")
    ver.add_argument("--points", type=int, default=10_000, help="random points of the counterexample search")
    ver.add_argument("--seed", type=int, default=0)
    ver.set_defaults(run=_cmd_verify)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 success, 1 a check/verification/run failed, 2 bad input.
    """
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"auvrac {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as exc:
        print(f"auvrac {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
