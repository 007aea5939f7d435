"""Units of every angle key, an analytic case with damping and buoyancy, V from the files, the files' contents.

Expected values here are computed in the test from their definitions, never
taken from the code under test.
"""

import csv
import dataclasses
import io
import json
import math
import tomllib

import numpy as np
import pytest

from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.scenario import load_scenario, parse_scenario
from auvrac.runtime.simulate import simulate

from conftest import DATA
from fossen import FossenNumpy, J
from raw_vehicle import read_raw_vehicle

BASE = (DATA / "current-schedule.toml").read_text()


def _scenario(text):
    return parse_scenario(tomllib.loads(text), str(DATA / "edited.toml"))


def test_every_angle_key_is_in_degrees():
    # Literal radians: 20 deg = 0.3490658503988659, -10 deg = -0.17453292519943295, ...
    doc = tomllib.loads(BASE)
    doc["initial"]["attitude_deg"] = [1.0, -2.0, 15.0]
    doc["controller"]["M0_attitude_deg"] = [0.0, 0.0, 10.0]
    doc["simulation"]["pitch_limit_deg"] = 80.0
    doc["disturbance"]["sinusoid"]["phase_deg"] = [0.0, 0.0, 90.0, 0.0, 0.0, 180.0]
    doc["reference"]["sines"] = [{"axis": "yaw", "amplitude_deg": 5.0, "frequency": 0.3, "phase_deg": 45.0},
                                 {"axis": "z", "amplitude": 0.5, "frequency": 0.2}]
    sc = parse_scenario(doc, "edited.toml")
    assert sc.reference.setpoints[0][3:].tolist() == pytest.approx([0.0, 0.08726646259971647, 0.3490658503988659])
    assert sc.reference.setpoints[2][5] == pytest.approx(-0.17453292519943295)
    assert sc.eta0[3:].tolist() == pytest.approx([0.017453292519943295, -0.03490658503988659, 0.2617993877991494])
    assert sc.controller.M0_attitude.tolist() == pytest.approx([0.0, 0.0, 0.17453292519943295])
    assert sc.simulation.pitch_limit == pytest.approx(1.3962634015954636)
    assert sc.disturbance.phase.tolist() == pytest.approx([0, 0, math.pi / 2, 0, 0, math.pi])
    yaw, z = sc.reference.sines
    assert (yaw.axis, yaw.amplitude, yaw.phase) == (5, pytest.approx(0.08726646259971647), pytest.approx(math.pi / 4))
    assert (z.axis, z.amplitude, z.phase) == (2, 0.5, 0.0)     # positions stay in m


def test_four_sines_on_one_axis_add_up_and_a_fifth_is_refused(ensured):
    # eta_des = x_f + sum A sin(w t + phi): the run's eta_des minus its filter state is the sum,
    # by hand, of the four yaw sines docs/formats.md allows on one axis.
    from auvrac.core.errors import ScenarioError
    from auvrac.runtime.scenario import Sine

    base = ensured(load_scenario("pe-theorem1"))
    sines = tuple(Sine(5, a, w, ph) for a, w, ph in ((0.1, 0.5, 0.0), (0.05, 1.1, 0.3), (0.02, 2.3, 1.0),
                                                      (0.01, 3.7, -0.4)))
    sc = dataclasses.replace(base, reference=dataclasses.replace(base.reference, sines=sines)).replace_run(
        duration=2.0)
    r = simulate(sc)
    expected = sum(a * np.sin(w * r.t + ph) for _, a, w, ph in ((s.axis, s.amplitude, s.frequency, s.phase)
                                                                 for s in sines))
    np.testing.assert_allclose(r["eta_des"][5] - r["filter"][5], expected, atol=1e-12)
    np.testing.assert_allclose(r["eta_des"][:5] - r["filter"][:5], 0.0, atol=1e-12)
    five = dataclasses.replace(sc, reference=dataclasses.replace(sc.reference, sines=(*sines, Sine(5, 0.01, 4.0, 0.0))))
    with pytest.raises(ScenarioError, match=r"more than 4 sines on one axis") as info:
        build_closed_loop(five)
    assert info.value.key == "reference.sines[4]"


def test_a_set_point_in_degrees_is_reached_in_radians(ensured):
    # case2 asks for 20 deg of yaw: after 40 s the desired and the actual yaw are 0.349 rad.
    scenario = ensured(load_scenario("case2")).replace_run(duration=40.0)
    result = simulate(scenario)
    assert result["eta_des"][5, -1] == pytest.approx(math.radians(20.0), rel=1e-3)
    assert result["eta"][5, -1] == pytest.approx(math.radians(20.0), abs=math.radians(2.0))


def _analytic(t, e0, a):
    # m S_dot = -(k + 1/(2 rho)) S, e_dot = -e + S, S(0) = e0, e_dot(0) = 0.
    return e0[:, None] * (a[:, None] * np.exp(-t)[None, :] - np.exp(-a[:, None] * t[None, :])) / (a[:, None] - 1)


@pytest.mark.slow
def test_damping_and_net_buoyancy_are_compensated_exactly(ensured):
    scenario = ensured(load_scenario(DATA / "heave-damped-theorem1.toml"))
    loop = build_closed_loop(scenario)
    layout = loop.bundle.layout("x")
    setpoint = scenario.reference.setpoints[0]
    loop.x0[layout.slice("filter")] = setpoint
    result = simulate(scenario, closed_loop=loop)
    assert result.success
    m = 110.0  # 100 kg + 10 kg added, every translation
    a = (np.diag(scenario.controller.K)[:3] + 1 / (2 * scenario.controller.rho)) / m
    expected = _analytic(result.t, setpoint[:3], a)
    err = np.abs(result["e"][:3] - expected).max() / np.abs(setpoint).max()
    assert err < 1e-6, err
    # The controller holds the 19.62 N of net buoyancy and the 50 N/(m/s) of heave damping:
    # at rest on the set-point, tau_Z = B - W = 19.62 N (NED: z down, buoyancy up).
    assert result["tau"][2, -1] == pytest.approx(19.62, abs=0.05)


@pytest.mark.slow
def test_V_recomputed_from_the_trajectory(ensured):
    # V = e^T K e + 1/2 S^T M_eta S + (alpha - alpha_hat)^2/(2 gamma_a) + 1/2 Theta_tilde^T Gamma^-1
    # Theta_tilde + (beta - beta_hat)^2/(2 gamma_b) (paper eq. 11, 24), from the states, the raw files
    # and the Fossen reference for J and M_eta; alpha and beta as the run measured them.
    scenario = ensured(load_scenario(DATA / "current-schedule.toml"))
    result = simulate(scenario)
    doc = tomllib.loads((DATA / "current-schedule.toml").read_text())
    from closed_loop import ReferenceClosedLoop

    ref = ReferenceClosedLoop(DATA / "current-schedule.toml")
    K = np.diag(doc["controller"]["K"])
    Gamma_inv = np.eye(len(ref.adapted)) / doc["controller"]["Gamma"]
    computed = result["V"]  # (measures alpha and beta into the metadata)
    alpha, beta = result.metadata["alpha_true"]["alpha"], result.metadata["beta_true"]
    V = []
    names = result.state_names
    for k in range(result.t.size):
        x = result.y[:, k]
        eta, nu = x[:6], x[6:12]
        theta_hat = x[[i for i, n in enumerate(names) if n.startswith("theta_hat[")]]
        a_hat, b_hat = x[names.index("alpha_hat")], x[names.index("beta_hat")]
        f = x[[i for i, n in enumerate(names) if n.split("[")[0] == "filter"]]
        f_dot = x[[i for i, n in enumerate(names) if n.split("[")[0] == "filter_dot"]]
        e = f - eta
        S = (f_dot - J(eta) @ nu) + e
        Ji = np.linalg.inv(J(eta))
        M_eta = Ji.T @ ref.M_plant @ Ji
        th = ref.theta_true - theta_hat
        V.append(e @ K @ e + 0.5 * S @ M_eta @ S + (alpha - a_hat) ** 2 / (2 * doc["controller"]["gamma_alpha"])
                 + 0.5 * th @ Gamma_inv @ th + (beta - b_hat) ** 2 / (2 * doc["controller"]["gamma_beta"]))
    np.testing.assert_allclose(computed, V, rtol=1e-9)


@pytest.mark.slow
def test_files_hold_the_result_value_by_value(ensured, tmp_path):
    scenario = ensured(load_scenario("case2")).replace_run(duration=3.0)
    result = simulate(scenario)
    paths = result.save(tmp_path)
    data = np.load(paths["npz"])
    for name in ("eta", "nu", "tau", "d", "e", "V", "theta_hat", "alpha_hat", "M_eta", "zeta", "Delta"):
        np.testing.assert_array_equal(data[name], result[name], err_msg=name)
    assert data["M_eta"].ndim == 3 and data["zeta"].ndim == 3
    rows = list(csv.reader(io.StringIO(paths["csv"].read_text())))
    header, values = rows[0], np.array(rows[1:], dtype=float).T
    col = {h: values[i] for i, h in enumerate(header)}
    np.testing.assert_array_equal(col["t"], result.t)
    np.testing.assert_array_equal(col["eta.z"], result["eta"][2])                    # m
    np.testing.assert_allclose(col["eta.theta_deg"], np.degrees(result["eta"][4]), rtol=1e-15)
    np.testing.assert_allclose(col["eta_des.psi_deg"], np.degrees(result["eta_des"][5]), rtol=1e-15)
    np.testing.assert_array_equal(col["tau.Z"], result["tau"][2])                    # N
    np.testing.assert_array_equal(col["tau.N"], result["tau"][5])                    # N m
    np.testing.assert_array_equal(col["V"], result["V"])
    meta = json.loads(paths["json"].read_text())
    assert meta["status"] == result.status and meta["message"] == result.message and meta["success"]
    assert meta["stats"]["nsteps"] == result.stats["nsteps"]
    assert "angles in deg" in meta["csv_units"]
    assert meta["arrays"]["M_eta"] == list(result["M_eta"].shape)


def test_every_input_of_the_code_hash_changes_it(monkeypatch):
    import casadi as ca

    import auvrac.derive.generate as gen

    from conftest import model_spec

    bundle = model_spec("remus100")
    base = gen.generate(bundle).hash
    changes = {
        "generator version": lambda: monkeypatch.setattr(gen, "GENERATOR_VERSION", "999"),
        "casadi version": lambda: monkeypatch.setattr(ca, "__version__", "0.0.0"),
        "compiler flags": lambda: monkeypatch.setattr(gen, "COMPILER_FLAGS", ("-O2", "-fPIC", "-shared")),
        "a unit's flags": lambda: monkeypatch.setattr(gen, "UNITS", {**gen.UNITS, "functions": ("F", ("-O2",))}),
    }
    for what, apply in changes.items():
        with monkeypatch.context() as m:
            monkeypatch = m
            apply()
            assert gen.generate(bundle).hash != base, what
    for what, edited in {
        "structure": dataclasses.replace(bundle, structure={**bundle.structure, "extra": 1}),
        "parameter names": dataclasses.replace(bundle, parameter_vectors={
            k: [dict(e, unit=e["unit"] + " ") for e in v] for k, v in bundle.parameter_vectors.items()}),
        "metadata": dataclasses.replace(bundle, metadata={**bundle.metadata, "extra": 1}),
        "source": dataclasses.replace(bundle, functions=bundle.functions[:-1]),
    }.items():
        assert gen.generate(edited).hash != base, what


def test_the_raw_reference_reads_the_same_vehicle():
    # (the reference model's own reading, used above, against a hand value)
    v = read_raw_vehicle(DATA / "heave-damped.toml")
    assert v.value("Z_w") == -50.0 and v.M_A[2, 2] == 10.0
    assert FossenNumpy(v).g(np.zeros(6))[2] == pytest.approx(-(981.0 - 1000.62))
