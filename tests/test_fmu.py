"""FMUs of the law and of the plant, checked by fmpy (a real FMI 2.0 importer): both
validate; the plant alone follows CVODES on the project's own compiled plant, and its
directional derivatives equal finite differences; the law FMU and the plant FMU coupled
reproduce the project's software-in-the-loop run; the parameters start at the package's
numbers and a tunable gain acts at the next step; bad input and a changed FMU are named."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy", reason="the fmu extra (fmpy) is part of the test extra: pip install -e '.[test]'")

from fmu_tools import LawFMU, PlantFMU, cosimulate  # noqa: E402

from auvrac.app.cli import main  # noqa: E402
from auvrac.app.fmu import check_fmu, export_law_fmu, export_plant_fmu  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]

_SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "remus100-fmu.toml"


@pytest.fixture(scope="module")
def plant_fmu(tmp_path_factory, cache_dir):
    return export_plant_fmu("nps-auv2", tmp_path_factory.mktemp("fmu") / "plant.fmu", cache=cache_dir,
                            actuators=False)


def test_both_fmus_validate_with_fmpy(plant_fmu, tmp_path, cache_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    law = export_law_fmu("nps-auv2", "remark5-floor", tmp_path / "law.fmu", rate=50, scenario="case2-sampled",
                         cache=cache_dir)
    assert validate_fmu(str(plant_fmu)) == [] and validate_fmu(str(law)) == []
    md = read_model_description(str(law))
    kinds = {v.name: (v.causality, v.variability) for v in md.modelVariables}
    assert kinds["eta[1]"] == ("input", "continuous") and kinds["tau[6]"] == ("output", "discrete")
    assert kinds["gains.K[0][0]"] == ("parameter", "tunable") and kinds["theta_hat[12]"][0] == "local"
    assert md.coSimulation.modelIdentifier == "nps_auv2_remark5_floor" and md.defaultExperiment.stepSize == "0.02"
    units = {v.name: v.unit for v in md.modelVariables}
    assert (units["eta[4]"], units["nu[1]"], units["tau[4]"]) == ("rad", "m/s", "N.m")
    pm = read_model_description(str(plant_fmu))
    derivative = {v.name: v.derivative.name for v in pm.modelVariables if v.derivative is not None}
    assert derivative == {**{f"der(eta[{k}])": f"eta[{k}]" for k in range(1, 7)},
                          **{f"nu_dot[{k}]": f"nu[{k}]" for k in range(1, 7)}}
    assert pm.modelExchange.providesDirectionalDerivative
    ok, reasons = check_fmu(law)
    assert ok, reasons


def test_the_plant_fmu_follows_cvodes_on_the_compiled_plant(plant_fmu, cache_dir):
    """Open loop under a constant tau from a moving state, 10 s: DOP853 on the FMU's derivatives
    against CVODES on the generated plant_dae, both at 1e-11."""
    import casadi as ca

    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.loader import load_model

    v = load_vehicle("nps-auv2")
    model = load_model(v, cache_dir)
    p = model.parameter_vector("p", v.nominal_values())
    tau = np.array([500.0, 50.0, 300.0, 20.0, -100.0, 80.0])
    x0 = np.r_[0, 0, 5, 0.1, -0.1, 0.3, 1.5, 0.2, -0.1, 0.05, 0.02, -0.1]
    grid = np.linspace(0, 10, 11)
    p_dae = np.r_[p, np.linalg.inv(np.array(model.function("M")(p))).ravel()]
    F = ca.integrator("F", "cvodes", model["nps_auv2_plant_dae"], 0, grid, {"abstol": 1e-11, "reltol": 1e-11})
    native = np.array(F(x0=x0, p=p_dae, u=np.tile(tau[:, None], (1, grid.size)))["xf"])
    plant = PlantFMU(plant_fmu, tau)
    x, path = x0, [x0]
    for a, b in zip(grid[:-1], grid[1:], strict=True):
        x = plant.advance(a, b, x)
        path.append(x)
    np.testing.assert_allclose(np.array(path).T, native, atol=1e-7, rtol=0)
    assert np.abs(native[:, -1] - x0).max() > 1.0                          # it did move


def test_the_plant_fmu_directional_derivatives_are_its_jacobian(plant_fmu):
    plant = PlantFMU(plant_fmu, [300.0, 0, 100.0, 0, 0, 10.0])
    x0 = np.r_[1, 2, 5, 0.2, -0.3, 0.7, 1.2, -0.2, 0.1, 0.05, -0.04, 0.1]
    f0 = plant.rhs(0.0, x0)
    vr = plant.vr
    unknowns = [vr[f"der(eta[{k}])"] for k in range(1, 7)] + [vr[f"nu_dot[{k}]"] for k in range(1, 7)]
    states = [vr[f"eta[{k}]"] for k in range(1, 7)] + [vr[f"nu[{k}]"] for k in range(1, 7)]
    h = 1e-6
    for j, known in enumerate(states):
        x = x0.copy()
        x[j] += h
        fd = (plant.rhs(0.0, x) - f0) / h
        plant.rhs(0.0, x0)
        exact = np.array(plant.fmu.getDirectionalDerivative(unknowns, [known], [1.0]))
        np.testing.assert_allclose(exact, fd, rtol=1e-4, atol=1e-5, err_msg=f"column {j}")
    out = np.array(plant.fmu.getDirectionalDerivative([vr["eta[3]"], vr["nu_dot[1]"]], [vr["eta[3]"], vr["tau[1]"]],
                                                      [2.0, 1.0]))
    assert out[0] == 2.0 and out[1] > 0                     # a state output: identity; surge force speeds up


def test_law_and_plant_fmus_coupled_reproduce_the_sil_run(tmp_path, cache_dir):
    """The law FMU stepped at 50 Hz, its thrust held over each period into the plant FMU (DOP853
    at 1e-11), the reference from the SIL run's filter: the states agree with SIL's (at
    1e-10) within 1e-9 of their range (measured: 1.0e-11 relative; 4.5e-8 while SIL restarted CVODES at
    every sample)."""
    from auvrac.app.export import export_law
    from auvrac.app.pipeline import ensure_for
    from auvrac.runtime.controller import Controller
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.sil import sil_vehicle, simulate_sil

    scenario = _SCENARIO
    sc = load_scenario(scenario)
    export_law("remus100", "theorem2-floor", tmp_path / "package", rate=50, scenario=scenario, cache=cache_dir)
    ensure_for(sil_vehicle(sc), "theorem2-floor", cache=cache_dir, actuated=True)
    sil = simulate_sil(sc, Controller(tmp_path / "package"), 50.0, cache=cache_dir)
    law = LawFMU(export_law_fmu("remus100", "theorem2-floor", tmp_path / "law.fmu", rate=50, scenario=scenario,
                                cache=cache_dir))
    plant = PlantFMU(export_plant_fmu("remus100", tmp_path / "plant.fmu", cache=cache_dir))
    X, Y = cosimulate(law, plant, sil), sil.y
    scale = np.abs(Y[:12]).max()
    assert np.abs(X - Y[:12]).max() <= 1e-9 * scale
    assert np.all(X[:3, -1] > 0.85 * np.array([1.0, 0.5, 1.0]))                 # most of the way in 6 s


def test_the_actuated_plant_fmu_and_the_law_fmu_reproduce_nps_auv2_sil(tmp_path, cache_dir):
    """nps-auv2 with its actuators (per-axis limits, 0.2 s lag) in the plant FMU, commanded by the law
    FMU at 50 Hz: the states agree with SIL's within 1e-9 of their range (measured: 4.2e-13 over 10 s of a 2 m dive)."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    from auvrac.app.export import export_law
    from auvrac.app.pipeline import ensure_for
    from auvrac.runtime.controller import Controller
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.sil import sil_vehicle, simulate_sil

    scenario = _SCENARIO.parent / "nps-auv2-fmu.toml"
    sc = load_scenario(scenario).replace_run(duration=10.0)
    export_law("nps-auv2", "remark5-floor", tmp_path / "package", rate=50, scenario=scenario, cache=cache_dir)
    ensure_for(sil_vehicle(sc), "remark5-floor", cache=cache_dir, actuated=True)
    sil = simulate_sil(sc, Controller(tmp_path / "package"), 50.0, cache=cache_dir)
    law = LawFMU(export_law_fmu("nps-auv2", "remark5-floor", tmp_path / "law.fmu", rate=50, scenario=scenario,
                                cache=cache_dir))
    path = export_plant_fmu("nps-auv2", tmp_path / "plant.fmu", cache=cache_dir)
    assert validate_fmu(str(path)) == []
    names = {v.name: v.causality for v in read_model_description(str(path)).modelVariables}
    assert names["thrust_cmd[6]"] == "input" and names["tau_ext[1]"] == "input" and names["tau[3]"] == "output"
    assert names["thrust[1]"] == "output" and "der(thrust[6])" in names
    plant = PlantFMU(path)
    X, Y = cosimulate(law, plant, sil), sil.y
    assert plant.nx == 18
    assert np.abs(X[:12] - Y[:12]).max() <= 1e-9 * np.abs(Y[:12]).max()
    f = np.array(plant.fmu.getReal([plant.vr[f"thrust[{k}]"] for k in range(1, 7)]))
    np.testing.assert_allclose(f, X[12:, -1], rtol=1e-12)                       # the lag states are the forces
    limits = np.array([3500.0, 1000.0, 5000.0, 1000.0, 3500.0, 3500.0])
    plant.set("thrust_cmd", 10 * limits)                                         # far beyond the limits
    x = X[:, -1].copy()
    x[12:] = limits                                                              # forces at the limit
    np.testing.assert_allclose(plant.rhs(10.0, x)[12:], 0.0, atol=1e-9)         # clipped: nothing more to follow


def test_the_law_fmu_starts_at_the_package_numbers_and_tunes(tmp_path, cache_dir):
    from fmpy import read_model_description

    from auvrac.runtime.controller import Controller

    path = export_law_fmu("nps-auv2", "remark5-floor", tmp_path / "law.fmu", rate=50, scenario="case2-sampled",
                          cache=cache_dir)
    from auvrac.app.export import export_law

    export_law("nps-auv2", "remark5-floor", tmp_path / "package", rate=50, scenario="case2-sampled", cache=cache_dir)
    p = Controller(tmp_path / "package").parameter_vector()
    md = read_model_description(str(path))
    gains = [v for v in md.modelVariables if v.name.startswith("gains.")]
    np.testing.assert_array_equal([float(v.start) for v in gains], p)
    inputs = dict(eta=np.r_[0.1, 0, 1.5, 0, 0, 0.2], nu=np.zeros(6), eta_des=np.r_[0, 0, 2.0, 0, 0, 0.3],
                  eta_des_dot=np.zeros(6), eta_des_ddot=np.zeros(6))
    plain, tuned = LawFMU(path), LawFMU(path)
    k_zz = tuned.vr["gains.K[2][2]"]
    tuned.fmu.setReal([k_zz], [2 * float(next(v.start for v in gains if v.name == "gains.K[2][2]"))])
    a, b = plain.step(0.0, 0.02, **inputs), tuned.step(0.0, 0.02, **inputs)
    assert a["tau"][2] != b["tau"][2] and abs(b["tau"][0] - a["tau"][0]) < 1e-9 * (1 + abs(a["tau"][0]))
    with pytest.raises(Exception, match="fmi2Error|fmi2SetReal"):
        plain.fmu.setReal([plain.vr["tau[1]"]], [1.0])                  # an output cannot be set
    with pytest.raises(Exception, match="fmi2Error|fmi2DoStep"):
        plain.step(0.02, 0.02, **{**inputs, "eta": np.r_[np.nan, 0, 0, 0, 0, 0]})


def test_fmu_export_refuses_bad_input_and_check_names_a_change(tmp_path, capsys, cache_dir, plant_fmu, monkeypatch):
    from fault_tools import exit_status

    assert main(["export", "nps-auv2", "--plant", "--fmu", str(tmp_path / "plant.zip")]) == 2
    assert "ends in .fmu" in capsys.readouterr().err
    assert main(["export", "nps-auv2", "--plant", "--fmu", str(plant_fmu)]) == 2
    assert "exists; nothing was written" in capsys.readouterr().err
    assert main(["export", "nps-auv2", "--plant", "--law", "remark5", "--fmu", str(tmp_path / "x.fmu")]) == 2
    assert "one of --law LAW or --plant" in capsys.readouterr().err
    tampered = tmp_path / "tampered.fmu"
    with zipfile.ZipFile(plant_fmu) as z, zipfile.ZipFile(tampered, "w") as out:
        for name in z.namelist():
            data = z.read(name)
            out.writestr(name, data.replace(b"nps-auv2", b"nps-auv3") if name == "modelDescription.xml" else data)
    assert exit_status(["export", "--check", str(tampered)]) == 1
    assert "modelDescription.xml differ from what was exported" in capsys.readouterr().out
    vehicle = tmp_path / "nps-auv2.toml"
    from auvrac.core.vehicle import load_vehicle

    shutil.copy(load_vehicle("nps-auv2").path, vehicle)
    mine = export_plant_fmu(vehicle, tmp_path / "mine.fmu", cache=cache_dir)
    assert check_fmu(mine) == (True, [])
    vehicle.write_text(vehicle.read_text() + "\n# edited\n")
    ok, reasons = check_fmu(mine)
    assert not ok and "changed since the export" in reasons[0]
    (tmp_path / "not.fmu").write_bytes(b"plain text")
    assert main(["export", "--check", str(tmp_path / "not.fmu")]) == 2
    assert "not a zip archive" in capsys.readouterr().err
    import importlib.resources

    def no_fmpy(name):
        raise ModuleNotFoundError("No module named 'fmpy'")

    monkeypatch.setattr(importlib.resources, "files", no_fmpy)
    assert main(["export", "nps-auv2", "--plant", "--fmu", str(tmp_path / "y.fmu")]) == 2
    assert "pip install 'auvrac[fmu]'" in capsys.readouterr().err
    assert not (tmp_path / "y.fmu").exists()
