"""`auvrac export`: the package compiles warning-free as strict C99, runs, and computes the simulated law."""

import shutil
import subprocess

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.core.vehicle import vehicle_path
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.controller import Controller
from auvrac.runtime.scenario import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]
STRICT = "-O2 -std=c99 -Wall -Wextra -Werror -pedantic"


@pytest.fixture(scope="module")
def package(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("export") / "nps_remark5"
    assert main(["export", "nps-auv2", "--law", "remark5", "--out", str(out), "--cache", str(cache_dir)]) == 0
    return out


def test_package_builds_strict_and_its_example_runs(package):
    if shutil.which("make") is None:
        pytest.fail("make is needed to build the exported package's Makefile")
    proc = subprocess.run(["make", f"CFLAGS={STRICT}"], cwd=package, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warning" not in proc.stderr
    run = subprocess.run(["./nps_auv2_remark5_example"], cwd=package, capture_output=True, text=True, check=True)
    lines = run.stdout.splitlines()
    assert lines[0].startswith("t =  0.00 s") and len(lines) == 6


def test_step_computes_the_simulated_law_at_random_states(package, cache_dir):
    loop = build_closed_loop(load_scenario("case2"), cache_dir)
    ctl = Controller(package)
    x_layout = loop.bundle.layout("x")
    outputs = loop.bundle.function("outputs")
    dae = loop.bundle.function("dae")
    rng = np.random.default_rng(7)
    for _ in range(8):
        x = loop.x0.copy()
        x[x_layout.slice("eta")] = rng.uniform(-1, 1, 6) * [5, 5, 5, 0.5, 0.5, 1.5]
        x[x_layout.slice("nu")] = rng.uniform(-1, 1, 6) * [1, 0.5, 0.5, 0.2, 0.2, 0.2]
        x[x_layout.slice("theta_hat")] *= rng.uniform(0.5, 1.5, ctl.n_theta)
        x[x_layout.slice("alpha_hat")] = rng.uniform(0, 50)
        x[x_layout.slice("beta_hat")] = rng.uniform(0, 500)
        x[x_layout.slice("filter")] = rng.uniform(-1, 1, 6)
        x[x_layout.slice("filter_dot")] = rng.uniform(-1, 1, 6) * 0.1
        t = rng.uniform(0, 50)
        s = loop.segment_vector(0.0, 0.0, 0.0, rng.uniform(-1, 1, 6))
        u = np.zeros(loop.bundle.layout("u").size)
        out = outputs.call({"t": t, "x": x, "p": loop.p, "s": s, "u": u, "p_true": loop.p_true})
        ode = np.array(dae.call({"t": t, "x": x, "p": np.r_[loop.p, s], "u": u})["ode"]).ravel()
        theta = x[x_layout.slice("theta_hat")]
        ctl.set_state(t, theta, float(x[x_layout.slice("alpha_hat")][0]), float(x[x_layout.slice("beta_hat")][0]))
        dt = 1e-3
        res = ctl.step(x[x_layout.slice("eta")], x[x_layout.slice("nu")], np.array(out["eta_des"]).ravel(),
                       np.array(out["eta_des_dot"]).ravel(), np.array(out["eta_des_ddot"]).ravel(), dt)
        assert res["status"] == 0
        tau = np.array(out["tau"]).ravel()
        np.testing.assert_allclose(res["tau"], tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
        rate = (ctl.theta_hat - theta) / dt
        expected = ode[x_layout.slice("theta_hat")]
        np.testing.assert_allclose(rate, expected, rtol=1e-7, atol=1e-9 * np.abs(expected).max())


def test_nan_measurement_leaves_the_state_unchanged(package):
    ctl = Controller(package)
    before = ctl.theta_hat.copy(), ctl.state.t
    res = ctl.step([np.nan, 0, 0, 0, 0, 0], np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), 0.01)
    assert res["status"] == -1
    assert np.array_equal(ctl.theta_hat, before[0]) and ctl.state.t == before[1]
    assert ctl.step(np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), 0.0)["status"] == -2


def test_check_detects_a_changed_vehicle(tmp_path, cache_dir, capsys):
    vehicle = tmp_path / "nps-auv2.toml"
    vehicle.write_text(vehicle_path("nps-auv2").read_text())
    out = tmp_path / "pkg"
    assert main(["export", str(vehicle), "--law", "remark5", "--out", str(out), "--cache", str(cache_dir)]) == 0
    assert main(["export", "--check", str(out)]) == 0
    vehicle.write_text(vehicle.read_text().replace("rho = 1000.0", "rho = 1025.0", 1))
    capsys.readouterr()
    assert main(["export", "--check", str(out)]) == 1
    assert "STALE" in capsys.readouterr().out


@pytest.mark.parametrize("args, words", [
    (["nps-auv2", "--law", "remark5", "--rate", "0"], "give a sampling rate from"),
    (["nps-auv2", "--law", "remark5", "--rate", "1e9"], "give a sampling rate from"),
    (["nps-auv2", "--law", "remark5", "--name", "1bad"], "cannot name the package"),
    (["nps-auv2", "--law", "remark5", "--name", "_"], "cannot name the package"),
    (["nps-auv2", "--law", "remark5", "--name", "int"], "cannot name the package"),
    (["remus100", "--law", "remark5"], "no shipped scenario"),
])
def test_bad_export_input(tmp_path, cache_dir, capsys, args, words):
    assert main(["export", *args, "--out", str(tmp_path / "o"), "--cache", str(cache_dir)]) == 2
    assert words in capsys.readouterr().err


def test_slow_rate_warns_with_the_bandwidth(tmp_path, cache_dir, capsys):
    assert main(["export", "nps-auv2", "--law", "remark5", "--rate", "0.5", "--out", str(tmp_path / "o"),
                 "--cache", str(cache_dir)]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "rad/s" in err


def test_package_builds_with_cmake_and_links_into_a_program_of_ones_own(package, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (the Makefile build is tested above)")
    build = tmp_path / "build"
    for cmd in (["cmake", "-S", str(package), "-B", str(build), "-DCMAKE_C_FLAGS=-Wall -Wextra -Werror -pedantic"],
                ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    # A program of one's own against the library CMake built: the same first tau as the example.
    own = tmp_path / "own.c"
    own.write_text(
        '#include <stdio.h>\n#include "nps_auv2_remark5.h"\n'
        "int main(void) {\n"
        "    nps_auv2_remark5_params p; nps_auv2_remark5_state s; nps_auv2_remark5_output o;\n"
        "    nps_auv2_remark5_measurement m = {{0, 0, 7.0, 0, 0, 0.2}, {0}, 0.0};\n"
        "    nps_auv2_remark5_reference r = {{0, 0, 8.0, 0, 0, 0.35}, {0}, {0}};\n"
        "    nps_auv2_remark5_params_default(&p); nps_auv2_remark5_init(&s, &p);\n"
        "    if (nps_auv2_remark5_step(&m, &r, &s, &p, 0.01, &o) != 0) return 1;\n"
        '    printf("%.17g %.17g\\n", o.tau[2], o.tau[5]);\n'
        "    return 0;\n}\n")
    lib = next(build.glob("libnps_auv2_remark5.a"))
    exe = tmp_path / "own"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{package}", str(own), str(lib),
                    "-lm", "-o", str(exe)], check=True)
    tau_z, tau_n = map(float, subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split())
    ctl = Controller(package)
    res = ctl.step([0, 0, 7.0, 0, 0, 0.2], np.zeros(6), [0, 0, 8.0, 0, 0, 0.35], np.zeros(6), np.zeros(6), 0.01)
    assert res["status"] == 0
    np.testing.assert_allclose([tau_z, tau_n], res["tau"][[2, 5]], rtol=1e-14)


def test_step_returns_the_thruster_forces(tmp_path, cache_dir):
    # bluerov2-heavy: thrust = clip(P tau), P the weighted pseudo-inverse; B thrust = tau while no
    # limit acts, and a clipped force is flagged.
    from auvrac.core.vehicle import load_vehicle as vehicle_of

    assert main(["export", "bluerov2-heavy", "--law", "theorem2", "--out", str(tmp_path / "pkg"),
                 "--cache", str(cache_dir)]) == 0
    ctl = Controller(tmp_path / "pkg")
    v = vehicle_of("bluerov2-heavy")
    B = v.thrusters.allocation()
    assert ctl.actuator_names == list(v.thrusters.names)
    small = ctl.step([0, 0, 0.9, 0, 0, 0.1], np.zeros(6), [0, 0, 1.0, 0, 0, 0.2], np.zeros(6), np.zeros(6), 0.01)
    assert small["status"] == 0 and not small["saturated"]
    np.testing.assert_allclose(B @ small["thrust"], small["tau"], atol=1e-9 * np.abs(small["tau"]).max())
    ctl.reset()
    big = ctl.step([0, 0, -20.0, 0, 0, 0], np.zeros(6), [30.0, 0, 20.0, 0, 0, 0], np.zeros(6), np.zeros(6), 0.01)
    assert big["saturated"]
    assert np.all(big["thrust"] <= v.actuators.forward + 1e-12)
    assert np.all(big["thrust"] >= -v.actuators.reverse - 1e-12)


def test_set_parameters_replaces_the_whole_vector_and_refuses_a_wrong_size(package):
    ctl = Controller(package)
    p0 = ctl.parameter_vector()
    ctl.set_parameters(p0 * 1.5)
    np.testing.assert_array_equal(ctl.parameter_vector(), p0 * 1.5)
    for size in (p0.size - 1, p0.size + 1):
        with pytest.raises(ValueError, match=f"p has {size} entries"):
            ctl.set_parameters(np.ones(size))
    np.testing.assert_array_equal(ctl.parameter_vector(), p0 * 1.5)      # untouched by the refusals
