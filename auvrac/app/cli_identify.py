"""``auvrac identify``: coefficients from logs, the new vehicle file and its report."""

from __future__ import annotations

import argparse
from pathlib import Path

from auvrac.core.errors import EXIT_CODES, BadInputError

__all__ = ["cmd_identify"]


def cmd_identify(args: argparse.Namespace) -> int:
    """Run ``auvrac identify``; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``identify`` arguments.
    """
    import numpy as np

    from auvrac.app.identify import identify, report
    from auvrac.runtime.build import atomic_write

    if not (np.isfinite(args.window) and args.window > 0):
        raise BadInputError(f"--window {args.window}", "give the integration window in s, e.g. --window 2")
    if not (np.isfinite(args.max_relative_std) and args.max_relative_std > 0):
        raise BadInputError(f"--max-relative-std {args.max_relative_std}", "give a fraction, e.g. 0.05")
    names = None if args.coefficients.strip() == "all" else [c.strip() for c in args.coefficients.split(",")
                                                             if c.strip()]
    result = identify(args.logs, args.vehicle, names, out=args.out, window_s=args.window,
                      max_relative_std=args.max_relative_std, cache=args.cache)
    text = report(result)
    print(text, end="")
    if args.out:
        from auvrac.app.identify import fig_fit
        from auvrac.runtime.plots import save_figure

        path = Path(args.out).with_name(f"{Path(args.out).stem}-report.md")
        atomic_write(path, text)
        print(f"report: {path}")
        log, (t, measured, replay) = next(iter(result.replays.items()))
        figure = save_figure(fig_fit(t, measured, replay, f"{Path(args.out).stem} against {Path(log).name}"),
                             Path(args.out).with_name(f"{Path(args.out).stem}-fit.png"))
        print(f"figure: {figure}")
    return EXIT_CODES["ok"]
