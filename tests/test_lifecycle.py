"""Life cycle of generated code: reuse, rebuild, refusal of stale or foreign code, fallbacks."""

import json
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.app.pipeline import ensure_model
from auvrac.core.errors import BuildError, ForeignCodeError, StaleCodeError
from auvrac.core.vehicle import load_vehicle, vehicle_path
from auvrac.runtime.build import compile_library
from auvrac.runtime.loader import SlowFallbackWarning, load_model

REMUS = Path(vehicle_path("remus100")).read_text()


def edited(tmp_path, old, new, name="remus-edit.toml"):
    assert old in REMUS
    path = tmp_path / name
    path.write_text(REMUS.replace(old, new, 1))
    return load_vehicle(path)


def test_second_build_compiles_nothing(tmp_path):
    vehicle = load_vehicle("remus100")
    first = ensure_model(vehicle, cache=tmp_path)
    assert first.status == "compiled"  # committed sources are fresh: nothing is derived
    second = ensure_model(vehicle, cache=tmp_path)
    assert second.status == "up to date" and second.library == first.library
    assert compile_library(first.folder, json.loads((first.folder / "manifest.json").read_text()),
                           tmp_path)[1] is False


def test_numeric_edit_needs_no_regeneration(tmp_path):
    vehicle = edited(tmp_path, "Z_wdot = -29.720178", "Z_wdot = -31.0")
    report = ensure_model(vehicle, cache=tmp_path)
    assert report.status in ("compiled", "up to date")
    loaded = load_model(vehicle, cache=tmp_path)
    p = loaded.parameter_vector("p", vehicle.nominal_values())
    assert p[loaded.parameter_names("p").index("Z_wdot")] == -31.0


def test_structural_edit_is_refused_until_regenerated(tmp_path):
    vehicle = edited(tmp_path, '"K_p|p|" = -0.05', '"K_p|p|" = -0.05\nN_r = -2.0')
    with pytest.raises(StaleCodeError) as info:
        load_model(vehicle, cache=tmp_path)
    message = str(info.value)
    assert "auvrac generate" in message and "N_r" in message
    report = ensure_model(vehicle, cache=tmp_path)
    assert report.status == "generated"
    original = ensure_model(load_vehicle("remus100"), cache=tmp_path)
    assert report.library != original.library
    loaded = load_model(vehicle, cache=tmp_path)
    assert "N_r" in loaded.parameter_names("p")


@pytest.fixture
def private_bundle(tmp_path):
    """A structurally edited vehicle whose code lives only in a temporary cache."""
    vehicle = edited(tmp_path, '"K_p|p|" = -0.05', '"K_p|p|" = -0.05\nM_q = -1.0')
    report = ensure_model(vehicle, cache=tmp_path)
    return vehicle, report, tmp_path


def test_wrong_casadi_version_is_refused(private_bundle):
    vehicle, report, cache = private_bundle
    manifest_path = report.folder / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["versions"]["casadi"] = "3.6.0"
    manifest_path.write_text(json.dumps(manifest))
    with pytest.raises(StaleCodeError, match="CasADi 3.6.0"):
        load_model(vehicle, cache=cache)


def test_hand_edited_source_is_refused(private_bundle):
    vehicle, report, cache = private_bundle
    manifest = json.loads((report.folder / "manifest.json").read_text())
    source = report.folder / manifest["c_source"]
    source.write_text(source.read_text() + "\n/* tweak */\n")
    with pytest.raises(ForeignCodeError, match="never edited by hand"):
        load_model(vehicle, cache=cache)


def test_no_compiler_falls_back_with_a_warning(private_bundle, monkeypatch):
    vehicle, report, cache = private_bundle
    compiled = load_model(vehicle, cache=cache)
    report.library.unlink()
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.warns(SlowFallbackWarning, match="slower"):
        fallback = load_model(vehicle, cache=cache)
    assert not fallback.compiled and compiled.compiled
    p = compiled.parameter_vector("p", vehicle.nominal_values())
    args = (np.r_[1, 2, 3, 0.1, 0.2, 0.3], np.r_[1.0, 0.1, 0.2, 0.05, 0.02, 0.03], np.ones(6), p)
    name = "remus100_forward_dynamics"
    np.testing.assert_allclose(np.array(fallback[name](*args)[1]), np.array(compiled[name](*args)[1]),
                               rtol=1e-12)


def test_compile_failure_reports_stderr(private_bundle):
    vehicle, report, cache = private_bundle
    broken = cache / "broken" / report.folder.name
    shutil.copytree(report.folder, broken)
    manifest = json.loads((broken / "manifest.json").read_text())
    source = broken / manifest["c_source"]
    source.write_text(source.read_text() + "\nthis is not C;\n")
    import hashlib
    manifest["c_sha256"] = hashlib.sha256(source.read_bytes()).hexdigest()
    manifest["library"] = "libbroken.so"
    with pytest.raises(BuildError, match="error"):
        compile_library(broken, manifest, cache)
    assert not (cache / "lib" / "libbroken.so").exists()


def test_a_library_that_does_not_load_is_refused_with_the_loaders_message(private_bundle, tmp_path):
    # A "compiler" that exits 0 but writes garbage: the load check in a child process fails, and
    # the error quotes the loader's last line, not just an exit status.
    vehicle, report, cache = private_bundle
    manifest = json.loads((report.folder / "manifest.json").read_text())
    manifest["library"] = "libgarbage.so"
    cc = tmp_path / "garbage-cc"
    cc.write_text('#!/bin/sh\nwhile [ "$1" != "-o" ]; do shift; done\necho "not a library" > "$2"\n')
    cc.chmod(0o755)
    with pytest.raises(BuildError, match="does not load") as info:
        compile_library(report.folder, manifest, cache, compiler=str(cc))
    message = str(info.value)
    assert "exit status" not in message and len(message.split("does not load:")[1].strip()) > 10, message
    assert not (cache / "lib" / "libgarbage.so").exists()


def test_cli_generate_is_idempotent(tmp_path, capsys):
    assert main(["generate", "bluerov2-heavy", "--cache", str(tmp_path)]) == 0
    assert main(["generate", "bluerov2-heavy", "--cache", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "up to date" in out.splitlines()[-1]


@pytest.mark.slow
def test_two_generations_at_once_do_not_corrupt_each_other(tmp_path):
    vehicle = edited(tmp_path, '"K_p|p|" = -0.05', '"K_p|p|" = -0.05\nY_v = -3.0', "remus-conc.toml")
    cmd = [sys.executable, "-c", "import sys; from auvrac.app.cli import main; sys.exit(main(sys.argv[1:]))",
           "generate", vehicle.path, "--cache", str(tmp_path), "--force"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), results
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = load_model(vehicle, cache=tmp_path)
    assert loaded.compiled
    folder = loaded.folder
    assert sorted(p.name for p in folder.iterdir() if not p.name.startswith(".")) == sorted(
        ["manifest.json", loaded.manifest["c_source"], loaded.manifest["serialized"]])


def test_cvodes_drives_the_compiled_plant(loaded_model):
    # Open-loop REMUS 100 from a disturbed state: CVODES on the compiled DAE and its jac_,
    # against scipy's RK45 on the compiled forward dynamics.
    from scipy.integrate import solve_ivp

    vehicle = load_vehicle("remus100")
    loaded = loaded_model("remus100")
    p = loaded.parameter_vector("p", vehicle.nominal_values())
    M = np.array(loaded["remus100_M"](p))
    p_dae = np.concatenate([p, np.linalg.inv(M).ravel()])
    x0 = np.r_[0, 0, 5, 0.2, -0.1, 0.3, 1.5, 0.2, -0.1, 0.1, 0.05, -0.2]
    grid = np.linspace(0, 5, 51)
    F = ca.integrator("F", "cvodes", loaded["remus100_plant_dae"], 0, grid,
                      {"abstol": 1e-10, "reltol": 1e-10})
    xf = np.array(F(x0=x0, p=p_dae, u=np.zeros((6, grid.size)))["xf"])
    fd = loaded["remus100_forward_dynamics"]

    def rhs(t, x):
        eta_dot, nu_dot = fd(x[:6], x[6:], np.zeros(6), p)
        return np.r_[np.array(eta_dot).ravel(), np.array(nu_dot).ravel()]

    ref = solve_ivp(rhs, (0, 5), x0, t_eval=grid, rtol=1e-11, atol=1e-11, method="DOP853")
    np.testing.assert_allclose(xf, ref.y, atol=1e-7)


def test_newest_generator_wins_over_old_cached_sources(tmp_path):
    # Sources an older auvrac left in the cache must not shadow the package's fresh ones.
    from auvrac.core.bundle_names import model_structure
    from auvrac.runtime.cache import package_generated_dir
    from auvrac.runtime.loader import find_manifest

    fresh = package_generated_dir() / "remus100_model"
    old = tmp_path / "sources" / "remus100_model"
    shutil.copytree(fresh, old)
    manifest = json.loads((old / "manifest.json").read_text())
    manifest["versions"]["generator"] = "0"
    (old / "manifest.json").write_text(json.dumps(manifest))
    folder, found = find_manifest("remus100_model", model_structure(load_vehicle("remus100")), tmp_path)
    assert folder == fresh and found["versions"]["generator"] != "0"


def test_a_run_compiles_the_closed_loop_and_not_the_model(tmp_path, monkeypatch):
    # ensure_for / ensure_all (every run, the study, the campaigns) build the closed loops; the model's
    # sources are checked (generated when stale) but its library is not built: a closed loop's
    # build evaluates the model twice, on CasADi's VM.
    import auvrac.app.pipeline as pipeline

    built = []
    monkeypatch.setattr(pipeline, "_compile", lambda folder, manifest, cache, force: (built.append(
        manifest["bundle"]), (None, False))[1])
    vehicle = load_vehicle("nps-auv2")
    for reports in (pipeline.ensure_for(vehicle, "theorem1", cache=tmp_path),
                    pipeline.ensure_all([(vehicle, "remark5"), (vehicle, "theorem1")], cache=tmp_path)):
        model = [r for r in reports if r.bundle == "nps_auv2_model"]
        assert len(model) == 1 and model[0].status == "up to date" and model[0].library is None
    assert sorted(built) == ["nps_auv2_remark5", "nps_auv2_theorem1", "nps_auv2_theorem1"]
    ensure_model(vehicle, cache=tmp_path)                      # `auvrac generate` still builds the model
    assert built[-1] == "nps_auv2_model"


def test_the_model_on_the_vm_evaluates_as_compiled(tmp_path, loaded_model):
    compiled = loaded_model("nps-auv2")
    vm = load_model(load_vehicle("nps-auv2"), cache=tmp_path, compiled=False)
    assert vm.compiled is False and vm.library is None
    assert not list(tmp_path.rglob("*.so"))                    # nothing was built
    p = compiled.parameter_vector("p", load_vehicle("nps-auv2").nominal_values())
    eta = np.array([0.3, -0.2, 1.0, 0.2, -0.3, 0.7])
    for quantity, args in (("M", (p,)), ("M_eta_model", (eta, vm.parameter_vector("p_model", load_vehicle(
            "nps-auv2").nominal_values())))):
        np.testing.assert_allclose(np.array(vm.function(quantity)(*args)),
                                   np.array(compiled.function(quantity)(*args)), rtol=1e-14, atol=0)
    assert load_model(load_vehicle("nps-auv2"), cache=tmp_path, compiled=False) is vm   # kept
    with pytest.raises(KeyError, match="has no function 'nps_auv2_nothing'; it has .*nps_auv2_M_eta_model"):
        vm["nps_auv2_nothing"]
