"""Load stage: find a bundle's manifest, check it, load the compiled functions.

The runtime refuses code that does not match what it is asked to run:

- a manifest whose ``structure`` differs from the vehicle's (a coefficient
  added or removed, another adapted set) is stale: run ``auvrac generate``;
- a manifest written by another CasADi version or manifest format is stale;
- a source file whose SHA-256 differs from its manifest is foreign;
- a manifest that cannot be read is named and skipped: other candidates
  (the package's committed sources) still serve.

Without a C compiler the serialised CasADi functions are evaluated by
CasADi's virtual machine instead, with one :class:`SlowFallbackWarning`.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from auvrac.core.bundle_names import model_bundle_name, model_structure
from auvrac.core.errors import CompilerNotFoundError, StaleCodeError
from auvrac.core.file_identity import KeptWhileUnchanged
from auvrac.core.layout import Layout
from auvrac.core.vehicle import Vehicle

from .build import compile_library, record_path, verify_file
from .cache import package_generated_dir, sources_dir

__all__ = ["LoadedBundle", "SlowFallbackWarning", "warn_slow_fallback", "find_manifest", "load_bundle", "load_model",
           "structure_diff", "MANIFEST_FORMAT", "FALLBACK_COST"]

#: Manifest layout this runtime reads.
MANIFEST_FORMAT = 3
#: Measured slowdown of CasADi's VM against compiled C (closed-loop RHS, see README).
FALLBACK_COST = "about 5 to 10 times slower"
_REQUIRED_KEYS = ("manifest_format", "bundle", "hash", "c_source", "c_sha256", "serialized",
                  "serialized_sha256", "library", "versions", "compiler_flags", "units", "structure", "layouts",
                  "functions")


#: Loaded bundles by what was asked for, kept while none of the files their loading read changed
#: (auvrac.core.file_identity): loading anew costs about 4 ms (manifests, checks, 17 libraries opened),
#: a fifth of a Case II run.
_LOADED = KeptWhileUnchanged(32)


class SlowFallbackWarning(RuntimeWarning):
    """Compiled code is unavailable; CasADi's virtual machine evaluates the functions."""


@dataclass
class LoadedBundle:
    """A loaded bundle: its functions by name and what they came from.

    Attributes
    ----------
    manifest : dict
    folder : Path
        Folder of the manifest and sources.
    functions : dict of str to casadi.Function
        The compiled functions; empty on CasADi's virtual machine, whose functions are
        deserialised when first asked for (and kept with those of :meth:`symbolic`).
    compiled : bool
        True for compiled C (``casadi.external``), False for CasADi's virtual
        machine (loaded with ``compiled=False``, or the fallback without a
        compiler).
    library : Path or None
    """

    manifest: dict
    folder: Path
    functions: dict[str, ca.Function]
    compiled: bool
    library: Path | None
    _layouts: dict = field(default_factory=dict, repr=False)
    _symbolic: dict = field(default_factory=dict, repr=False)

    def __getitem__(self, name: str) -> ca.Function:
        if name in self.functions:
            return self.functions[name]
        names = [entry["name"] for entry in self.manifest["functions"]]
        if not self.compiled and name in names:   # the VM: each function deserialised when first asked for
            return self._serialized(name)
        raise KeyError(f"bundle {self.manifest['bundle']} has no function {name!r}; it has "
                       f"{', '.join(names)}")

    @property
    def name(self) -> str:
        """The bundle's name."""
        return self.manifest["bundle"]

    def function(self, quantity: str) -> ca.Function:
        """The function ``{prefix}_{quantity}`` (the prefix is the manifest's: vehicle or bundle)."""
        return self[f"{self.manifest.get('metadata', {}).get('prefix', self.name)}_{quantity}"]

    def symbolic(self, quantity: str) -> ca.Function:
        """``{prefix}_{quantity}`` as its serialised CasADi expression graph (not the compiled C).

        Slower to evaluate, but differentiable to any order (the compiled
        functions carry only the derivatives generated with them): for
        linearisation (:mod:`auvrac.runtime.linearize`). The serialised file is
        checked against the manifest's hash first.
        """
        return self._serialized(f"{self.manifest.get('metadata', {}).get('prefix', self.name)}_{quantity}")

    def _serialized(self, name: str) -> ca.Function:
        """Function ``name`` deserialised from the checked file (read once, each function once)."""
        if not self._symbolic:            # the file read and checked once, the functions kept serialised
            verify_file(self.folder, self.manifest["serialized"], self.manifest["serialized_sha256"])
            self._symbolic.update(json.loads((self.folder / self.manifest["serialized"]).read_text()))
        if name not in self._symbolic:
            raise KeyError(f"bundle {self.name} has no function {name!r}")
        if isinstance(self._symbolic[name], str):
            self._symbolic[name] = ca.Function.deserialize(self._symbolic[name])
        return self._symbolic[name]

    def layout(self, vector: str) -> Layout:
        """The named layout of vector ``vector`` (from the manifest)."""
        if vector not in self._layouts:
            try:
                self._layouts[vector] = Layout.from_json(self.manifest["layouts"][vector])
            except KeyError:
                raise StaleCodeError(f"bundle {self.name} has no layout {vector!r}",
                                     "regenerate it with `auvrac generate VEHICLE --force`") from None
        return self._layouts[vector]

    def parameter_names(self, vector: str) -> list[str]:
        """Names of a vector's entries, in order."""
        return self.layout(vector).element_names()

    def parameter_vector(self, vector: str, values: Mapping[str, float]) -> np.ndarray:
        """Arrange named scalars ``values`` in the order of ``vector`` (extra names are ignored).

        Raises
        ------
        StaleCodeError
            If ``values`` lacks a name the code needs.
        """
        names = self.parameter_names(vector)
        missing = [n for n in names if n not in values]
        if missing:
            raise StaleCodeError(f"bundle {self.name} needs parameters {', '.join(missing)}, which the "
                                 "vehicle does not define", "run `auvrac generate VEHICLE`")
        return np.array([float(values[n]) for n in names])


def structure_diff(expected: object, found: object, path: str = "") -> list[str]:
    """Human-readable differences between two JSON-like structures.

    Parameters
    ----------
    expected, found : JSON-like
        structures to compare
    path : str
        dotted key prefix
    """
    if isinstance(expected, dict) and isinstance(found, dict):
        out = []
        for key in sorted(set(expected) | set(found)):
            sub = f"{path}.{key}" if path else key
            if key not in found:
                out.append(f"{sub}: missing in the generated code")
            elif key not in expected:
                out.append(f"{sub}: only in the generated code")
            else:
                out += structure_diff(expected[key], found[key], sub)
        return out
    if isinstance(expected, list) and isinstance(found, list) and expected != found:
        added = [x for x in expected if x not in found]
        removed = [x for x in found if x not in expected]
        if added or removed:
            return [f"{path}: " + "; ".join(
                ([f"now has {added}"] if added else []) + ([f"no longer has {removed}"] if removed else []))]
        return [f"{path}: order changed"]
    return [] if expected == found else [f"{path}: {found!r} -> {expected!r}"]


def _folders(bundle: str, cache, extra_dirs) -> list[Path]:
    """Every folder a bundle's manifest may be in, in the order they are searched."""
    return [*(Path(d) / bundle for d in extra_dirs), sources_dir(cache) / bundle, package_generated_dir() / bundle]


def _candidates(bundle: str, cache, extra_dirs) -> list[Path]:
    return [f for f in _folders(bundle, cache, extra_dirs) if (f / "manifest.json").is_file()]


def read_manifest(folder: Path) -> dict:
    """Read and minimally check a bundle folder's manifest.

    Parameters
    ----------
    folder : Path

    Raises
    ------
    StaleCodeError
        Naming the file, if it is not JSON or lacks a key this runtime needs.
    """
    path = folder / "manifest.json"
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StaleCodeError(f"{path} cannot be read ({exc})", "regenerate it with `auvrac generate "
                             "VEHICLE --force` or delete the folder") from exc
    if not isinstance(manifest, dict):
        raise StaleCodeError(f"{path} is not a manifest", "delete the folder and regenerate")
    if manifest.get("manifest_format") != MANIFEST_FORMAT:
        raise StaleCodeError(f"{path}: manifest format {manifest.get('manifest_format')}, this runtime "
                             f"reads {MANIFEST_FORMAT}", "regenerate it with `auvrac generate VEHICLE --force`")
    missing = [k for k in _REQUIRED_KEYS if k not in manifest]
    if missing:
        raise StaleCodeError(f"{path} lacks {', '.join(missing)}",
                             "regenerate it with `auvrac generate VEHICLE --force` or delete the folder")
    return manifest


def find_manifest(bundle: str, structure: dict, cache: str | os.PathLike | None = None,
                  extra_dirs: tuple = (), regenerate_hint: str = "auvrac generate VEHICLE"
                  ) -> tuple[Path, dict]:
    """Find the manifest of ``bundle`` generated for ``structure`` by this CasADi.

    Searched in order: ``extra_dirs``, ``<cache>/sources``, the package's
    ``generated/`` folder; of the manifests that match, the newest generator
    version wins (the first found among equals). Unreadable manifests are
    skipped and named in the error if nothing fits.

    Parameters
    ----------
    bundle : str
        Bundle name, e.g. ``nps_auv2_model``.
    structure : dict
        What the code must have been generated from.
    cache : path, optional
    extra_dirs : tuple of path
    regenerate_hint : str
        The command that regenerates it, for the error message.

    Returns
    -------
    folder : Path
    manifest : dict

    Raises
    ------
    StaleCodeError
        Listing, for each candidate found, why it does not fit.
    """
    reasons, matches = [], []
    for folder in _candidates(bundle, cache, extra_dirs):
        try:
            manifest = read_manifest(folder)
        except StaleCodeError as exc:
            reasons.append(exc.problem)
            continue
        if manifest["versions"].get("casadi") != ca.__version__:
            reasons.append(f"{folder}: generated with CasADi {manifest['versions'].get('casadi')}, "
                           f"installed is {ca.__version__}")
            continue
        diff = structure_diff(structure, manifest["structure"])
        if diff:
            reasons.append(f"{folder}: generated for another structure ({'; '.join(diff)})")
            continue
        matches.append((folder, manifest))
    if matches:
        # Sources left in the cache by an older auvrac lose to newer ones (e.g. the package's).
        return max(matches, key=lambda m: int(m[1]["versions"]["generator"]))
    found = "\n  ".join(reasons) if reasons else "no generated code found"
    raise StaleCodeError(f"no up-to-date generated code for {bundle}:\n  {found}",
                         f"run `{regenerate_hint}` to generate it")


def warn_slow_fallback(exc: CompilerNotFoundError) -> None:
    """Warn that runs use CasADi's virtual machine for want of a compiler.

    The text is the same for every bundle, so Python's default warning filter
    shows it once per process, however many bundles fall back.

    Parameters
    ----------
    exc : CompilerNotFoundError
        What was not found, and the fix.
    """
    warnings.warn(f"{exc.problem}: the runs use CasADi's virtual machine instead, {FALLBACK_COST} than "
                  f"compiled C. Fix: {exc.fix}", SlowFallbackWarning, stacklevel=1)


def _fallback(folder: Path, manifest: dict, exc: CompilerNotFoundError) -> LoadedBundle:
    warn_slow_fallback(exc)
    return LoadedBundle(manifest, folder, {}, compiled=False, library=None)


def load_bundle(bundle: str, structure: dict, cache: str | os.PathLike | None = None,
                extra_dirs: tuple = (), regenerate_hint: str = "auvrac generate VEHICLE",
                compiled: bool = True) -> LoadedBundle:
    """Find, check, build if needed, and load a bundle.

    Parameters
    ----------
    bundle : str
    structure : dict
        See :func:`find_manifest`.
    cache : path, optional
    extra_dirs : tuple of path
    regenerate_hint : str
    compiled : bool
        False: nothing is built; the functions are the serialised expression
        graphs, evaluated by CasADi's virtual machine (each deserialised when
        first asked for). For functions evaluated a few times, where compiling
        would cost seconds: the model's mass matrices when a closed loop is
        built.

    Returns
    -------
    LoadedBundle

    Raises
    ------
    StaleCodeError, ForeignCodeError, BuildError

    Warns
    -----
    SlowFallbackWarning
        When no C compiler is available and no intact compiled library is cached.

    Notes
    -----
    A bundle loaded before in this process (the fallback for want of a compiler
    excepted) is returned again as long as none of the files its loading read
    changed: the manifests the search could choose, the sources and, compiled,
    the library and its record.
    """
    folders = _folders(bundle, cache, extra_dirs)
    key = (json.dumps(structure, sort_keys=True, default=str), tuple(map(str, folders)), ca.__version__,
           MANIFEST_FORMAT, compiled)
    kept = _LOADED.get(key)
    if kept is not None:
        return kept
    folder, manifest = find_manifest(bundle, structure, cache, extra_dirs, regenerate_hint)
    verify_file(folder, manifest["c_source"], manifest["c_sha256"], regenerate_hint)
    verify_file(folder, manifest["serialized"], manifest["serialized_sha256"], regenerate_hint)
    sources = [*(f / "manifest.json" for f in folders), folder / manifest["c_source"], folder / manifest["serialized"]]
    if not compiled:
        loaded = LoadedBundle(manifest, folder, {}, compiled=False, library=None)
        _LOADED.put(key, sources, loaded)
        return loaded
    try:
        library, _ = compile_library(folder, manifest, cache)
    except CompilerNotFoundError as exc:
        return _fallback(folder, manifest, exc)
    functions = {entry["name"]: ca.external(entry["name"], str(library)) for entry in manifest["functions"]}
    loaded = LoadedBundle(manifest, folder, functions, compiled=True, library=library)
    # Every file the choice and the checks above read: the manifests that could be chosen (one
    # that appears counts), the sources, the library and its record.
    _LOADED.put(key, [*sources, library, record_path(library)], loaded)
    return loaded


def load_model(vehicle: Vehicle, cache: str | os.PathLike | None = None, compiled: bool = True) -> LoadedBundle:
    """Load the model bundle of ``vehicle`` (generated by ``auvrac generate``).

    Parameters
    ----------
    vehicle : Vehicle
    cache : path, optional
    compiled : bool
        False: not built, evaluated by CasADi's virtual machine (see :func:`load_bundle`).

    Returns
    -------
    LoadedBundle
        Functions ``{vehicle}_{quantity}``; see the manifest for their ports.
    """
    return load_bundle(model_bundle_name(vehicle.name), model_structure(vehicle), cache,
                       regenerate_hint=f"auvrac generate {vehicle.path}", compiled=compiled)
