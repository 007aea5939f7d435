"""Regenerate what is stale, then compile: the glue between derive and runtime.

With :mod:`auvrac.app.cli` and :mod:`auvrac.app.study`, the only modules that
import both stages.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from auvrac.core.bundle_names import closed_loop_bundle_name, closed_loop_structure, model_bundle_name, model_structure
from auvrac.core.cores import worker_count
from auvrac.core.errors import CompilerNotFoundError, StaleCodeError
from auvrac.core.laws import law_info
from auvrac.core.vehicle import Vehicle, load_vehicle
from auvrac.runtime.build import compile_library, verify_file, write_bundle
from auvrac.runtime.cache import sources_dir
from auvrac.runtime.loader import find_manifest, warn_slow_fallback

if TYPE_CHECKING:
    from auvrac.runtime.scenario_types import Scenario

__all__ = ["GenerationReport", "ensure_model", "ensure_closed_loop", "ensure_for", "ensure_scenario", "ensure_all",
           "shipped_closed_loops"]


@dataclass(frozen=True)
class GenerationReport:
    """What :func:`ensure_model` did.

    Attributes
    ----------
    bundle : str
    status : str
        ``"up to date"``, ``"compiled"`` (sources were fresh, the library was
        built), ``"generated"`` (derived, generated and compiled), or with
        ``" (no compiler)"`` when the library could not be built, or
        ``" (not compiled)"`` when it was not asked for.
    folder : Path
        Where the sources are.
    library : Path or None
        The compiled library in the cache (None without a compiler, or not asked for).
    seconds : dict
        Wall time per stage.
    """

    bundle: str
    status: str
    folder: Path
    library: Path | None
    seconds: dict


def ensure_model(vehicle: Vehicle, out: str | os.PathLike | None = None,
                 cache: str | os.PathLike | None = None, force: bool = False,
                 compile: bool = True) -> GenerationReport:
    """Make sure the model bundle of ``vehicle`` is generated and compiled.

    Parameters
    ----------
    vehicle : Vehicle
    out : path, optional
        Folder for the sources (default ``<cache>/sources``; ``generated`` in
        a checkout refreshes the committed files).
    cache : path, optional
    force : bool
        Regenerate and rebuild even when up to date.
    compile : bool
        False: the sources only. A closed loop's runs evaluate the model a few
        times, on CasADi's virtual machine (``load_model(..., compiled=False)``),
        so a run needs no compiled model: 2-5 s of compiling saved per vehicle.

    Returns
    -------
    GenerationReport
    """
    def make():
        from auvrac.derive.model_functions import model_bundle  # SymPy, only when generating

        return model_bundle(vehicle)

    return _ensure(model_bundle_name(vehicle.name), model_structure(vehicle), make, out, cache, force, compile)


def ensure_closed_loop(vehicle: Vehicle, law: str, out: str | os.PathLike | None = None,
                       cache: str | os.PathLike | None = None, force: bool = False,
                       actuated: bool = False, sea: bool = False) -> GenerationReport:
    """Make sure the closed loop of ``vehicle`` under ``law`` is generated and compiled.

    Parameters are those of :func:`ensure_model`, plus ``law`` (a registered law,
    :mod:`auvrac.core.laws`), ``actuated`` (with the vehicle's ``[actuators]``
    between the law and the plant) and ``sea`` (with an irregular sea's kinematics).
    """
    def make():
        from auvrac.derive.closed_loop import closed_loop_bundle  # SymPy, only when generating

        return closed_loop_bundle(vehicle, law, actuated, sea)

    law_info(law)
    return _ensure(closed_loop_bundle_name(vehicle.name, law, actuated, sea),
                   closed_loop_structure(vehicle, law, actuated, sea), make, out, cache, force)


def ensure_for(vehicle: Vehicle, law: str, cache: str | os.PathLike | None = None,
               log: Callable[[str], None] | None = None, actuated: bool = False,
               sea: bool = False) -> list[GenerationReport]:
    """The model (its sources) and the closed loop (compiled) a scenario needs, each up to date; reports
    what changed.

    Parameters
    ----------
    vehicle : Vehicle
    law : str
    cache : path, optional
    log : callable, optional
        Receives a line per bundle that was not up to date.
    actuated : bool
        The closed loop with the vehicle's actuators.
    sea : bool
        The closed loop with an irregular sea's kinematics.
    """
    reports = [ensure_model(vehicle, cache=cache, compile=False),
               ensure_closed_loop(vehicle, law, cache=cache, actuated=actuated, sea=sea)]
    for report in reports:
        if report.status != "up to date" and log is not None:
            log(f"{report.bundle}: {report.status} "
                f"({', '.join(f'{k} {v:.1f} s' for k, v in report.seconds.items())})")
    return reports


def ensure_scenario(scenario: Scenario, cache: str | os.PathLike | None = None,
                    log: Callable[[str], None] | None = None, vehicle: Vehicle | None = None
                    ) -> list[GenerationReport]:
    """:func:`ensure_for` the closed loop a scenario runs: its vehicle and law, with its actuators
    (``[plant] actuators``) and its sea (``[sea]``) as it asks.

    Parameters
    ----------
    scenario : Scenario
    cache : path, optional
    log : callable, optional
        Receives a line per bundle that was not up to date.
    vehicle : Vehicle, optional
        Instead of loading the scenario's vehicle file again.
    """
    return ensure_for(vehicle or load_vehicle(scenario.vehicle), scenario.controller.law, cache=cache, log=log,
                      actuated=scenario.actuated, sea=scenario.sea is not None)


def shipped_closed_loops() -> list[tuple[str, str, bool, bool]]:
    """The closed loops shipped in the package's ``generated/`` folder: (vehicle, law, actuated, sea).

    Read from their manifests, so that ``auvrac generate --all`` refreshes every
    committed bundle and the staleness tests check every one.
    """
    import json

    from auvrac.runtime.cache import package_generated_dir

    out = []
    for folder in sorted(package_generated_dir().iterdir()):
        manifest = folder / "manifest.json"
        if manifest.is_file():
            structure = json.loads(manifest.read_text())["structure"]
            if structure["kind"] == "closed_loop":
                out.append((structure["vehicle"]["vehicle"], structure["law"], "actuators" in structure,
                            bool(structure.get("sea"))))
    return out


def ensure_all(pairs: list[tuple], cache: str | os.PathLike | None = None, log: Callable[[str], None] | None = None,
               workers: int | None = None) -> list[GenerationReport]:
    """:func:`ensure_for` for several (vehicle, law) pairs, each distinct bundle once, concurrently
    (the models' sources only, as there).

    The compiler runs as a subprocess, so threads build up to ``workers``
    bundles at a time (default: the cores, at most 2).

    Parameters
    ----------
    pairs : iterable of (Vehicle, str), (Vehicle, str, bool) or (Vehicle, str, bool, bool)
        Vehicle, law and, optionally, whether actuated and whether in a sea.
    cache : path, optional
    log : callable, optional
        Receives a line per bundle that was not up to date.
    workers : int, optional
    """
    from concurrent.futures import ThreadPoolExecutor

    tasks: dict[str, Callable[[], GenerationReport]] = {}
    for vehicle, law, *rest in pairs:
        actuated, sea = (bool(x) for x in (list(rest) + [False, False])[:2])
        tasks.setdefault(model_bundle_name(vehicle.name),
                         lambda v=vehicle: ensure_model(v, cache=cache, compile=False))
        tasks.setdefault(closed_loop_bundle_name(vehicle.name, law, actuated, sea),
                         lambda v=vehicle, w=law, a=actuated, b=sea: ensure_closed_loop(v, w, cache=cache,
                                                                                        actuated=a, sea=b))
    # The biggest (closed loops) first, so that the small ones fill the gaps.
    order = sorted(tasks, key=lambda name: name.endswith("_model"))
    with ThreadPoolExecutor(worker_count(workers)) as pool:
        reports = list(pool.map(lambda name: tasks[name](), order))
    for report in reports:
        if report.status != "up to date" and log is not None:
            log(f"{report.bundle}: {report.status} "
                f"({', '.join(f'{k} {v:.1f} s' for k, v in report.seconds.items())})")
    return reports


def _compile(folder: Path, manifest: dict, cache, force: bool) -> tuple[Path | None, bool]:
    try:
        return compile_library(folder, manifest, cache, force=force)
    except CompilerNotFoundError as exc:
        warn_slow_fallback(exc)
        return None, False


def _ensure(bundle: str, structure: dict, make: Callable, out, cache, force: bool,
            compile: bool = True) -> GenerationReport:
    from auvrac.derive.version import GENERATOR_VERSION

    extra = (Path(out),) if out is not None else ()
    seconds: dict[str, float] = {}
    if not force:
        try:
            folder, manifest = find_manifest(bundle, structure, cache, extra)
            fresh = manifest["versions"]["generator"] == GENERATOR_VERSION
            if fresh and (out is None or folder.parent.resolve() == Path(out).resolve()):
                # Sources edited or damaged since they were generated are regenerated.
                verify_file(folder, manifest["c_source"], manifest["c_sha256"])
                verify_file(folder, manifest["serialized"], manifest["serialized_sha256"])
                if not compile:
                    return GenerationReport(bundle, "up to date", folder, None, seconds)
                t = time.perf_counter()
                library, compiled = _compile(folder, manifest, cache, False)
                seconds["compile"] = time.perf_counter() - t
                status = "compiled" if compiled else ("up to date" if library else "up to date (no compiler)")
                return GenerationReport(bundle, status, folder, library, seconds)
        except StaleCodeError:  # stale, foreign (edited or damaged) or missing: generate anew
            pass
    from auvrac.derive.generate import generate

    t = time.perf_counter()
    spec = make()
    seconds["derive"] = time.perf_counter() - t
    t = time.perf_counter()
    code = generate(spec)
    seconds["generate"] = time.perf_counter() - t
    folder = write_bundle(Path(out) if out is not None else sources_dir(cache), code.manifest,
                          code.c_source, code.serialized, cache)
    if not compile:
        return GenerationReport(bundle, "generated (not compiled)", folder, None, seconds)
    t = time.perf_counter()
    library, _ = _compile(folder, code.manifest, cache, force)
    seconds["compile"] = time.perf_counter() - t
    return GenerationReport(bundle, "generated" if library else "generated (no compiler)", folder, library,
                            seconds)
