"""`auvrac excite`: the experiment's design by value (band, three periods in the run, amplitudes
within the caps and the actuator budget), the written scenario, and refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auvrac.app.cli import main
from auvrac.app.excite import AMPLITUDE_CAP, FORCE_FRACTION, SINES_PER_AXIS, design
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.scenario import load_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _mass(loaded_model, name: str) -> np.ndarray:
    model = loaded_model(name)
    return np.array(model.function("M")(model.parameter_vector("p", load_vehicle(name).nominal_values())))


def test_the_design_keeps_to_the_band_the_run_and_the_actuators(loaded_model):
    sc = load_scenario("case2")
    M = _mass(loaded_model, "nps-auv2")
    ex = design(sc, M, 120.0)
    K = np.asarray(sc.controller.K, float)
    K = np.diag(K) if K.ndim == 2 else K
    band = np.minimum(np.minimum(sc.reference.omega, K / np.diag(M)), 1.0)
    np.testing.assert_allclose(ex.bandwidth, band)
    assert ex.frequencies.shape == (6, SINES_PER_AXIS)
    assert np.all(ex.frequencies >= 6 * np.pi / 120.0 * (1 - 1e-12))          # three periods in the run
    assert np.all(ex.frequencies <= band[:, None] * 1.0001)
    assert len(np.unique(ex.frequencies.round(9))) == ex.frequencies.size   # no two sines share a frequency
    assert np.all(ex.amplitudes <= AMPLITUDE_CAP / SINES_PER_AXIS + 1e-15)
    force = np.diag(M) * ex.amplitudes * np.sum(ex.frequencies ** 2, axis=1)
    np.testing.assert_allclose(ex.peak_force, force)
    assert np.all(force <= FORCE_FRACTION * ex.capacity * (1 + 1e-12))
    limits = np.array([3500.0, 1000.0, 5000.0, 1000.0, 3500.0, 3500.0])    # nps-auv2's axis limits
    np.testing.assert_allclose(ex.capacity, limits)
    assert np.any(np.isclose(force, FORCE_FRACTION * limits))              # the budget binds on some axis


def test_excite_writes_a_scenario_that_loads(tmp_path, capsys, cache_dir):
    out = tmp_path / "remus-experiment.toml"
    assert main(["excite", "remus100", "--scenario", str(EXAMPLES / "remus100-fmu.toml"), "--out", str(out),
                 "--duration", "90", "--cache", str(cache_dir)]) == 0
    text = capsys.readouterr().out
    assert "inertial force / capacity" in text and "no limit" in text
    sc = load_scenario(out)
    assert sc.name == "remus-experiment" and sc.simulation.duration == 90.0
    assert len(sc.reference.sines) == 6 * SINES_PER_AXIS
    assert sorted({s.axis for s in sc.reference.sines}) == list(range(6))
    assert sc.controller.law == load_scenario(EXAMPLES / "remus100-fmu.toml").controller.law
    assert main(["excite", "remus100", "--out", str(tmp_path / "x.toml")]) == 2
    assert "no shipped scenario of remus100" in capsys.readouterr().err
    assert main(["excite", "remus100", "--scenario", "case2", "--out", str(tmp_path / "y.toml")]) == 2
    assert "is for nps-auv2, not remus100" in capsys.readouterr().err
    assert main(["excite", "nps-auv2", "--out", str(tmp_path / "z.txt")]) == 2
    assert "ends in .toml" in capsys.readouterr().err
    assert not (tmp_path / "z.txt").exists()
