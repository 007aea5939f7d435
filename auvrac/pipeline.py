"""Regenerate what is stale, then load: the glue between derive and runtime.

With :mod:`auvrac.cli`, the only module that imports both stages.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from auvrac.bundles import closed_loop_bundle_name, closed_loop_structure, model_bundle_name, model_structure
from auvrac.runtime.build import compile_library, write_bundle
from auvrac.runtime.cache import sources_dir
from auvrac.runtime.errors import StaleCodeError
from auvrac.runtime.loader import find_manifest
from auvrac.vehicle import Vehicle

__all__ = ["GenerationReport", "ensure_model", "ensure_closed_loop"]


@dataclass(frozen=True)
class GenerationReport:
    """What :func:`ensure_model` did.

    Attributes
    ----------
    bundle : str
    status : str
        ``"up to date"``, ``"compiled"`` (sources were fresh, the library was
        built) or ``"generated"`` (derived, generated and compiled).
    folder : Path
        Where the sources are.
    library : Path
        The compiled library in the cache.
    seconds : dict
        Wall time per stage.
    """

    bundle: str
    status: str
    folder: Path
    library: Path
    seconds: dict


def ensure_model(vehicle: Vehicle, out: str | os.PathLike | None = None,
                 cache: str | os.PathLike | None = None, force: bool = False) -> GenerationReport:
    """Make sure the model bundle of ``vehicle`` is generated and compiled.

    Parameters
    ----------
    vehicle : Vehicle
    out : path, optional
        Folder for the sources (default ``<cache>/sources``; ``generated`` in
        a checkout refreshes the committed files).
    cache : path, optional
    force : bool
        Regenerate even when up to date.

    Returns
    -------
    GenerationReport
    """
    from auvrac.derive.model_functions import model_bundle

    return _ensure(model_bundle_name(vehicle.name), model_structure(vehicle),
                   lambda: model_bundle(vehicle), out, cache, force)


def ensure_closed_loop(vehicle: Vehicle, law: str, out: str | os.PathLike | None = None,
                       cache: str | os.PathLike | None = None, force: bool = False) -> GenerationReport:
    """Make sure the closed loop of ``vehicle`` under ``law`` is generated and compiled.

    Parameters are those of :func:`ensure_model`, plus ``law`` (``theorem1``,
    ``theorem2``, ``remark5``, ``theorem2-alpha-dz``, ``remark5-alpha-dz``).
    """
    from auvrac.derive.closed_loop import closed_loop_bundle

    return _ensure(closed_loop_bundle_name(vehicle.name, law), closed_loop_structure(vehicle, law),
                   lambda: closed_loop_bundle(vehicle, law), out, cache, force)


def _ensure(bundle: str, structure: dict, make: Callable, out, cache, force: bool) -> GenerationReport:
    from auvrac.derive.generate import GENERATOR_VERSION, generate

    extra = (Path(out),) if out is not None else ()
    seconds: dict[str, float] = {}
    if not force:
        try:
            folder, manifest = find_manifest(bundle, structure, cache, extra)
            fresh = manifest["versions"]["generator"] == GENERATOR_VERSION
            if fresh and (out is None or folder.parent.resolve() == Path(out).resolve()):
                t = time.perf_counter()
                library, compiled = compile_library(folder, manifest, cache)
                seconds["compile"] = time.perf_counter() - t
                return GenerationReport(bundle, "compiled" if compiled else "up to date", folder,
                                        library, seconds)
        except StaleCodeError:
            pass
    t = time.perf_counter()
    spec = make()
    seconds["derive"] = time.perf_counter() - t
    t = time.perf_counter()
    code = generate(spec)
    seconds["generate"] = time.perf_counter() - t
    folder = write_bundle(Path(out) if out is not None else sources_dir(cache), code.manifest,
                          code.c_source, code.serialized)
    t = time.perf_counter()
    library, _ = compile_library(folder, code.manifest, cache)
    seconds["compile"] = time.perf_counter() - t
    return GenerationReport(bundle, "generated", folder, library, seconds)
