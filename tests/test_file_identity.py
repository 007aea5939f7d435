"""Files read once and kept by their identity (auvrac/core/file_identity.py): every change is still seen.

The vehicle files (auvrac.core.vehicle.load_vehicle) and the loaded bundles
(runtime/loader.load_bundle) are kept per process, so that a campaign's runs
do not parse and open the same files again. A kept value is only returned
while none of the files it came from changed; these tests change each of
them and ask again.
"""

from __future__ import annotations

import json
import os
import shutil
import warnings
from pathlib import Path

import casadi as ca
import pytest

import auvrac.core.file_identity as file_identity
import auvrac.core.vehicle as vehicle_module
from auvrac.core.file_identity import identity, settled_identities
from auvrac.core.vehicle import load_vehicle, vehicle_path
from auvrac.runtime import loader
from auvrac.runtime.build import RebuiltLibraryWarning
from auvrac.runtime.cache import package_generated_dir


@pytest.fixture
def settled(monkeypatch):
    """Every file counts as changed long ago (as in a campaign, whose files are older than 2 s)."""
    monkeypatch.setattr(file_identity, "RACY_NS", -1)


def _copy_vehicle(tmp_path: Path, name: str = "nps-auv2") -> Path:
    target = tmp_path / f"{name}.toml"
    shutil.copyfile(vehicle_path(name), target)
    return target


def _scaled_mass(path: Path, factor: float) -> float:
    """Rewrite ``mass = ...`` in a vehicle file; returns the new mass, kg."""
    lines = path.read_text().splitlines()
    [k] = [i for i, line in enumerate(lines) if line.startswith("mass")]
    mass = float(lines[k].split("=")[1].split("#")[0]) * factor
    lines[k] = f"mass = {mass!r}"
    path.write_text("\n".join(lines) + "\n")
    return mass


def test_identities_name_missing_files_and_refuse_fresh_ones(tmp_path):
    path = tmp_path / "a.toml"
    assert identity(path) is None
    path.write_text("x = 1\n")
    assert settled_identities([path]) is None           # written just now: not to be trusted
    assert settled_identities([tmp_path / "absent"]) == (None,)


def test_a_vehicle_read_again_is_parsed_again_after_any_change(tmp_path, settled, monkeypatch):
    path = _copy_vehicle(tmp_path)
    first = load_vehicle(path)
    monkeypatch.setattr(vehicle_module, "load_toml", lambda *a: pytest.fail("parsed again"))
    kept = load_vehicle(path)                           # unchanged: from what was kept
    assert repr(kept) == repr(first) and kept is not first
    kept.damping.clear()                                # a caller's change reaches no other caller
    assert load_vehicle(path).damping == first.damping
    monkeypatch.undo()
    monkeypatch.setattr(file_identity, "RACY_NS", -1)
    mass = _scaled_mass(path, 1.004)
    assert load_vehicle(path).mass == pytest.approx(mass) != first.mass


def test_a_change_in_the_extended_file_is_seen(tmp_path, settled):
    base = _copy_vehicle(tmp_path)
    variant = tmp_path / "variant.toml"
    variant.write_text(f'extends = "{base.name}"\nname = "variant"\ndescription = "a variant"\n')
    before = load_vehicle(variant).mass
    mass = _scaled_mass(base, 1.003)
    assert load_vehicle(variant).mass == pytest.approx(mass) != before


@pytest.fixture
def compiled_model(cache_dir, tmp_path):
    """A private cache with remus100's model compiled (a copy of the session's library)."""
    from auvrac.app.pipeline import ensure_model

    ensure_model(load_vehicle("remus100"), cache=cache_dir)
    manifest = json.loads((package_generated_dir() / "remus100_model" / "manifest.json").read_text())
    cache = tmp_path / "cache"
    (cache / "lib").mkdir(parents=True)
    for suffix in ("", ".json"):
        shutil.copy2(cache_dir / "lib" / (manifest["library"] + suffix), cache / "lib")
    return cache, cache / "lib" / manifest["library"]


def test_a_bundle_loaded_again_is_the_one_kept_until_a_file_changes(compiled_model, settled, monkeypatch):
    cache, library = compiled_model
    vehicle = load_vehicle("remus100")
    first = loader.load_model(vehicle, cache)
    assert first.compiled and first.library == library
    with monkeypatch.context() as m:
        m.setattr(ca, "external", lambda *a: pytest.fail("opened again"))
        assert loader.load_model(vehicle, cache) is first
    # Damaged (replaced by a truncated copy: truncating in place the file this process has mapped
    # would kill it, which is why test_faults damages libraries under the command line): rebuilt.
    damaged = library.with_name("damaged.tmp")
    damaged.write_bytes(library.read_bytes()[:1000])
    os.replace(damaged, library)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = loader.load_model(vehicle, cache)
    assert again is not first and any(issubclass(w.category, RebuiltLibraryWarning) for w in caught)
    assert library.stat().st_size > 100_000
    # A manifest that appears where the search looks first is found, although nothing else changed.
    shutil.copytree(package_generated_dir() / "remus100_model", cache / "sources" / "remus100_model")
    moved = loader.load_model(vehicle, cache)
    assert moved.folder == cache / "sources" / "remus100_model" and moved is not again


def test_a_bundle_in_another_cache_is_another_bundle(compiled_model, tmp_path, settled):
    cache, _ = compiled_model
    other = tmp_path / "other"
    shutil.copytree(cache, other)
    vehicle = load_vehicle("remus100")
    a, b = loader.load_model(vehicle, cache), loader.load_model(vehicle, other)
    assert a is not b and b.library.parent == other / "lib"
