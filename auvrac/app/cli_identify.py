"""``auvrac identify``: coefficients from logs, the new vehicle file and its report."""

from __future__ import annotations

import argparse
from pathlib import Path

from auvrac.core.errors import EXIT_CODES, BadInputError

__all__ = ["cmd_identify", "cmd_excite"]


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
    topics = None
    if args.topics:
        from auvrac.core.strict_toml import load_toml

        topics = load_toml(Path(args.topics), lambda path, key, problem, fix: BadInputError(f"{path}: {problem}", fix))
    result = identify(args.logs, args.vehicle, names, out=args.out, window_s=args.window,
                      max_relative_std=args.max_relative_std, cache=args.cache, topics=topics)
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


def _base_scenario(vehicle, scenario: str | None):
    from auvrac.runtime.scenario import load_scenario, shipped_scenarios

    if scenario is not None:
        return load_scenario(scenario)
    for name in shipped_scenarios():
        sc = load_scenario(name)
        if sc.vehicle == vehicle.name and not sc.reference.sines and sc.sea is None and sc.guidance is None:
            return sc
    raise BadInputError(f"no shipped scenario of {vehicle.name} to take the law and gains from",
                        "give --scenario FILE.toml of this vehicle (e.g. examples/remus100-fmu.toml for remus100)")


def cmd_excite(args: argparse.Namespace) -> int:
    """Run ``auvrac excite``: design the experiment, print it, write the scenario; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``excite`` arguments.
    """
    import numpy as np

    from auvrac.app.excite import design, write_experiment
    from auvrac.app.pipeline import ensure_model
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.loader import load_model

    if not (np.isfinite(args.duration) and args.duration > 0):
        raise BadInputError(f"--duration {args.duration}", "give the experiment's length in s, e.g. --duration 120")
    vehicle = load_vehicle(args.vehicle)
    base = _base_scenario(vehicle, args.scenario)
    if load_vehicle(base.vehicle).name != vehicle.name:
        raise BadInputError(f"scenario {base.name!r} is for {load_vehicle(base.vehicle).name}, not {vehicle.name}",
                            "give a scenario of this vehicle")
    ensure_model(vehicle, cache=args.cache, compile=False)
    model = load_model(vehicle, args.cache, compiled=False)
    M = np.array(model.function("M")(model.parameter_vector("p", vehicle.nominal_values())))
    excitation = design(base, M, args.duration)
    print(f"identification experiment for {vehicle.name} from scenario {base.name}, {args.duration:g} s:")
    print(excitation.table())
    d = base.disturbance
    if np.any(d.noise_intensity) or np.any(d.bias) or np.any(d.amplitude) or np.any(d.current):
        print(f"note: the disturbance of {base.name} stays in the experiment; it is a force identify does not know "
              "of, so remove it (and the current) for a clean synthetic experiment")
    path = write_experiment(base.path, excitation, args.out, args.duration)
    print(f"wrote {path}: run it with auvrac simulate {path}, then auvrac identify the result")
    return EXIT_CODES["ok"]
