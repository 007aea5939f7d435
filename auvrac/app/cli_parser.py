"""The ``auvrac`` command's arguments: one sub-parser per command, each option with its help.

:mod:`auvrac.app.cli` runs what is parsed here; ``args.command`` names the command.
"""

from __future__ import annotations

import argparse
import math

__all__ = ["build_parser", "DESCRIPTION"]

DESCRIPTION = "Robust adaptive motion control for underwater vehicles: model, verify, simulate, export."


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``auvrac`` command."""
    from auvrac.core.laws import law_names

    parser = argparse.ArgumentParser(prog="auvrac", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True)
    _add_check(sub)
    _add_generate(sub, law_names())
    _add_simulate(sub)
    _add_plot(sub)
    _add_reproduce(sub)
    _add_verify(sub, law_names())
    _add_export(sub, law_names())
    _add_identify(sub)
    _add_excite(sub)
    _add_campaign(sub)
    return parser


def _add_check(sub) -> None:
    """The ``check`` subcommand's arguments."""
    check = sub.add_parser("check", help="derive a vehicle's model and run its structural checks")
    check.add_argument("vehicle", nargs="?", help="shipped vehicle name or path to a .toml file")
    check.add_argument("--points", type=_positive_int, default=200, help="random points per numeric check")
    check.add_argument("--seed", type=int, default=0, help="seed of the random points")
    check.add_argument("--list", action="store_true", help="list the shipped vehicles")


def _add_generate(sub, law_names: list) -> None:
    """The ``generate`` subcommand's arguments."""
    gen = sub.add_parser("generate", help="generate and compile a vehicle's C code (idempotent)")
    gen.add_argument("vehicle", nargs="*", help="shipped vehicle names or .toml paths")
    gen.add_argument("--all", action="store_true",
                     help="every shipped vehicle, with the closed loops shipped in generated/")
    gen.add_argument("--out", help="folder for the sources (default: <cache>/sources; "
                     "'generated' in a checkout refreshes the committed files)")
    gen.add_argument("--cache", help="cache folder for compiled libraries (default $AUVRAC_CACHE "
                     "or ~/.cache/auvrac)")
    gen.add_argument("--force", action="store_true", help="regenerate and rebuild even when up to date")
    gen.add_argument("--actuated", action="store_true",
                     help="the closed loops with the vehicle's [actuators] (limits, allocation, lag)")
    gen.add_argument("--sea", action="store_true",
                     help="the closed loops with an irregular sea's wave kinematics (a scenario's [sea])")
    gen.add_argument("--controller", action="append", default=[], metavar="LAW",
                     help=f"also generate the closed loop under LAW ({', '.join(law_names)})")


def _add_simulate(sub) -> None:
    """The ``simulate`` subcommand's arguments."""
    sim = sub.add_parser("simulate", help="simulate a scenario (regenerating what is stale)")
    sim.add_argument("scenario", help="shipped scenario name or path to a .toml file")
    sim.add_argument("--out", default="results", help="folder for the result (NAME.nc; NAME.csv, the figures, and "
                     "the NPZ and JSON of earlier versions; default results/)")
    sim.add_argument("--duration", type=_positive_float, metavar="S", help="run this many seconds instead")
    sim.add_argument("--output-step", type=_positive_float, metavar="S", help="output every S seconds instead")
    sim.add_argument("--no-figures", action="store_true", help="do not draw the figure set")
    sim.add_argument("--overwrite", action="store_true", help="replace results of the same name")
    sim.add_argument("--cache", help="cache folder for compiled libraries")
    sim.add_argument("--controller-rate", type=float, metavar="HZ",
                     help="software in the loop: the exported law sampled at HZ against the continuous plant")
    sim.add_argument("--exported", metavar="DIR", help="with --controller-rate: a package from `auvrac export` "
                     "(default: exported now from the scenario)")
    sim.add_argument("--precision", choices=("double", "float"), default="double",
                     help="with --controller-rate: run the package built in double (default) or float")


def _add_plot(sub) -> None:
    """The ``plot`` subcommand's arguments."""
    from auvrac.runtime.figure_names import FIGURE_NAMES  # not run_figures: matplotlib costs 0.5 s per command

    plot = sub.add_parser("plot", help="draw the figure set of a saved run, its animation, or a vehicle's "
                                       "frequency and step responses")
    plot.add_argument("result", help="NAME.nc written by `auvrac simulate` (or NAME.npz of earlier versions); "
                                     "with --bode a vehicle (shipped name or .toml)")
    plot.add_argument("--what", metavar="FIG[,FIG]", help=f"only these: {', '.join(FIGURE_NAMES)} (default all)")
    plot.add_argument("--out", help="folder for the files (default: beside the result; with --bode the "
                                    "current folder)")
    plot.add_argument("--animate", nargs="?", const="gif", choices=("gif", "mp4"),
                      help="also write NAME.gif (or .mp4, with ffmpeg): the vehicle moving along its path")
    plot.add_argument("--bode", action="store_true",
                      help="the vehicle's Bode and step responses, linearised at --at and --speed")
    plot.add_argument("--at", metavar="X,Y,Z,ROLL,PITCH,YAW", default="0,0,0,0,0,0",
                      help="with --bode: the trim pose, m and deg (default 0,0,0,0,0,0)")
    plot.add_argument("--speed", type=float, default=0.0,
                      help="with --bode: the trim surge speed, m/s (default 0: hovering)")
    plot.add_argument("--cache", help="with --bode: cache folder for compiled libraries")


def _add_reproduce(sub) -> None:
    """The ``reproduce`` subcommand's arguments."""
    rep = sub.add_parser("reproduce", help="reproduce the paper's simulation study (figures, summary)")
    rep.add_argument("--out", default="reproduction", help="output folder (default reproduction/)")
    rep.add_argument("--cache", help="cache folder for compiled libraries")
    rep.add_argument("--duration", type=_positive_float, help="shorten every run to this many seconds")
    rep.add_argument("--workers", type=_positive_int, default=None,
                     help="processes for the runs and the verifier (default: the cores, at most 2)")
    rep.add_argument("--only", metavar="PART[,PART]", help="run only these parts of the study: paper (Figs. 1-6, "
                     "the verifier), saturation, pe, baselines, campaigns (default: all)")


def _add_verify(sub, law_names: list) -> None:
    """The ``verify`` subcommand's arguments."""
    ver = sub.add_parser("verify", help="verify the controllers' Lyapunov bounds symbolically")
    ver.add_argument("--controller", choices=law_names, help="one controller (default: the paper's three)")
    ver.add_argument("--as-printed", action="store_true",
                     help="also check each printed erratum of the paper (each must be rejected)")
    ver.add_argument("--json", help="write the certificates as JSON")
    ver.add_argument("--overwrite", action="store_true", help="replace an existing --json file")
    ver.add_argument("--file", help="verify a controller declared in a Python file (declare(sig) -> law)")
    ver.add_argument("--runs", action="store_true",
                     help="check the integrated inequalities along the shipped runs and alpha for nps-auv2")
    ver.add_argument("--cache", help="cache folder for compiled libraries (with --runs)")
    ver.add_argument("--points", type=_positive_int, default=10_000, help="random points of the counterexample "
                     "search")
    ver.add_argument("--seed", type=int, default=0)


def _add_export(sub, law_names: list) -> None:
    """The ``export`` subcommand's arguments."""
    exp = sub.add_parser("export", help="export a law as a standalone C99 package for the vehicle's computer")
    exp.add_argument("vehicle", nargs="?", help="shipped vehicle name or .toml path")
    exp.add_argument("--law", choices=law_names, help="the controller law")
    exp.add_argument("--out", help="folder for the package")
    exp.add_argument("--rate", type=float, default=100.0, help="sampling rate, Hz (default 100): of the example, "
                     "and the rate the sampled robust gain is checked at")
    exp.add_argument("--name", help="C prefix (default <vehicle>_<law>)")
    exp.add_argument("--scenario", help="scenario whose gains fill PREFIX_params_default (default: the shipped one)")
    exp.add_argument("--cache", help="cache folder for compiled libraries")
    exp.add_argument("--overwrite", action="store_true", help="replace the files of a package already in --out")
    exp.add_argument("--update", choices=("ab2", "euler"), default="ab2",
                     help="how the package integrates the estimates (params.update; default ab2, second order)")
    exp.add_argument("--check-sampled", action="store_true", help="after exporting, run the package at its "
                     "rate against the continuous plant, with the scenario's actuators and sensors, and compare")
    exp.add_argument("--check", metavar="DIR|FMU", help="whether an exported package (or FMU) is intact and still "
                     "matches its vehicle and law")
    exp.add_argument("--fmu", metavar="OUT.fmu", help="write an FMI 2.0 FMU instead of the package: with --law the "
                     "law (Co-Simulation), with --plant the vehicle (Model Exchange); needs the fmu extra")
    exp.add_argument("--plant", action="store_true", help="with --fmu: the vehicle's plant, not a law (actuator "
                     "commands in, through the [actuators] limits and lag, when the vehicle has the block)")
    exp.add_argument("--no-actuators", action="store_true", help="with --plant: the body force tau in, not "
                     "actuator commands")


def _add_identify(sub) -> None:
    """The ``identify`` subcommand's arguments."""
    ide = sub.add_parser("identify", help="hydrodynamic coefficients from logged runs, written as a vehicle file")
    ide.add_argument("logs", nargs="+", metavar="LOG", help="auvrac results (.nc), CSV files with the unit in "
                     "every column name (docs/formats.md), or ROS 1/2 bags (the logs extra)")
    ide.add_argument("--topics", metavar="MAP.toml", help="for bags: odometry = TOPIC, wrench = TOPIC, frames = "
                     "enu|ned (default: the bag's nav_msgs/Odometry and geometry_msgs/Wrench, ENU)")
    ide.add_argument("--vehicle", required=True, help="the base vehicle (shipped name or .toml)")
    ide.add_argument("--coefficients", default="all", help="comma-separated names, or all (default): every "
                     "added-mass, damping and cross-flow coefficient of the base")
    ide.add_argument("--out", help="the new vehicle file (.toml); its report goes beside it as NAME-report.md")
    ide.add_argument("--window", type=float, default=2.0, help="integration window, s (default 2)")
    ide.add_argument("--max-relative-std", type=float, default=0.015,
                     help="a coefficient whose standard error is larger than this fraction of it keeps the "
                          "base's value (default 0.015: a 95 % interval within about +-3 %)")
    ide.add_argument("--cache", help="cache folder for compiled libraries")


def _add_excite(sub) -> None:
    """The ``excite`` subcommand's arguments."""
    exc = sub.add_parser("excite", help="design an identification experiment (multi-sines within the actuators)")
    exc.add_argument("vehicle", help="shipped vehicle name or .toml path")
    exc.add_argument("--scenario", help="scenario whose law and gains run the experiment (default: a shipped one)")
    exc.add_argument("--out", required=True, help="the experiment's scenario file (.toml)")
    exc.add_argument("--duration", type=float, default=120.0, help="length of the experiment, s (default 120)")
    exc.add_argument("--cache", help="cache folder for compiled libraries")


def _add_campaign(sub) -> None:
    """The ``campaign`` subcommand's arguments."""
    cam = sub.add_parser("campaign", help="parameter sweeps and Monte Carlo on local cores or a Dask cluster")
    cam.add_argument("campaign", nargs="?", help="campaign file (.toml) or shipped name")
    cam.add_argument("--workers", type=_positive_int, help="local worker processes (default: the cores; at most "
                     "256, and never more than the runs to do)")
    cam.add_argument("--scheduler", help="a Dask scheduler's address, tcp://host:port (from `dask scheduler`)")
    cam.add_argument("--connect-timeout", type=_positive_float, default=10.0, metavar="S",
                     help="seconds to wait for the scheduler to answer, and for its first worker (default 10)")
    cam.add_argument("--worker-timeout", type=_positive_float, default=60.0, metavar="S",
                     help="seconds the cluster may be without workers before the campaign stops (default 60)")
    cam.add_argument("--out", help="output folder (default campaigns/NAME)")
    cam.add_argument("--resume", action="store_true", help="skip the runs already done in --out")
    cam.add_argument("--keep-trajectories", type=_positive_int, metavar="K",
                     help="also keep e and tau at every K-th output")
    cam.add_argument("--no-lyapunov", action="store_true", help="skip the along-run Lyapunov margin")
    cam.add_argument("--cache", help="cache folder for compiled libraries")
    cam.add_argument("--summary", metavar="DIR", help="print the table and draw the figures of a finished campaign")
