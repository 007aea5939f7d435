"""``auvrac plot``: a saved run's figure set and animation, or a vehicle's linear responses."""

from __future__ import annotations

import argparse

from auvrac.core.errors import EXIT_CODES, BadInputError

__all__ = ["cmd_plot"]

EXIT_OK = EXIT_CODES["ok"]


def cmd_plot(args: argparse.Namespace) -> int:
    """``auvrac plot RESULT [--what] [--animate]`` or ``auvrac plot VEHICLE --bode``; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``plot`` arguments.
    """
    from pathlib import Path

    from auvrac.core.output_paths import check_output_folder
    from auvrac.runtime.result_files import load_result
    from auvrac.runtime.run_figures import run_figures

    if args.bode:
        return _plot_bode(args)
    result = load_result(args.result)
    folder = check_output_folder(args.out or Path(args.result).parent, "folder for the figures")
    which = None if args.what is None else [w.strip() for w in args.what.split(",") if w.strip()]
    stem = Path(args.result).stem
    for f in run_figures(result, folder, stem, which):
        print(f"  figure: {f}")
    if args.animate:
        from auvrac.runtime.animation import animate

        print(f"  animation: {animate(result, Path(folder) / f'{stem}.{args.animate}')}")
    return EXIT_OK


def _trim_pose(text: str) -> list[float]:
    """``--at X,Y,Z,ROLL,PITCH,YAW`` (m, deg) as eta (m, rad)."""
    import numpy as np

    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (6,) or not np.all(np.isfinite(values)):
        raise BadInputError(f"--at {text!r} is not a pose", "give six numbers, m and deg: --at 0,0,5,0,0,0")
    return [*values[:3], *np.deg2rad(values[3:])]


def _plot_bode(args: argparse.Namespace) -> int:
    """``auvrac plot VEHICLE --bode``: Bode and step responses of nu_i / tau_i, linearised."""
    from pathlib import Path

    import numpy as np

    from auvrac.app.api import linearize
    from auvrac.core.output_paths import check_output_folder
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.linear_response import fig_bode, fig_step, velocity_output
    from auvrac.runtime.plots import save_figures

    if not np.isfinite(args.speed):
        raise BadInputError(f"--speed {args.speed}", "give a surge speed in m/s, e.g. --speed 1.5")
    vehicle = load_vehicle(args.result)
    eta = _trim_pose(args.at)
    nu = np.r_[args.speed, np.zeros(5)]
    lin = linearize(vehicle, eta, nu, tau="hold" if args.speed else None, cache=args.cache)
    C, D = velocity_output(lin.A, lin.B)
    folder = check_output_folder(args.out or Path.cwd(), "folder for the figures")
    title = f"{vehicle.name} at {args.speed:g} m/s"
    jobs = {folder / f"{vehicle.name}-bode.png": (fig_bode, (lin.A, lin.B, C, D, title)),
            folder / f"{vehicle.name}-step.png": (fig_step, (lin.A, lin.B, C, D, title))}
    for f in save_figures(jobs):
        print(f"  figure: {f}")
    return EXIT_OK
