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
    for name in names:
        vehicle = load_vehicle(name)
        report = ensure_model(vehicle, out=args.out, cache=args.cache, force=args.force)
        timing = ", ".join(f"{k} {v:.2f} s" for k, v in report.seconds.items())
        if report.status == "up to date":
            print(f"{report.bundle}: up to date ({report.folder}, library {report.library})")
        else:
            print(f"{report.bundle}: {report.status} ({timing})\n  sources: {report.folder}\n"
                  f"  library: {report.library}")
    return EXIT_OK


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
    gen.set_defaults(run=_cmd_generate)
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
