"""`auvrac identify` end to end on synthetic logs: REMUS 100's identification experiment
(examples/remus100-excite.toml, 120 s) with the sensor noise of a small AUV's navigation filter
added, written as CSV; the coefficients the logs determine come back within 3 %, the others stay
at the base's values under [unchecked], the new file fits a held-out run, and bad input is named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.core.vehicle import load_vehicle

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: INS and DVL of an AUV of this size: 2 cm and 0.1 deg; 1 cm/s and 0.05 deg/s (stated in the CSV's name).
NOISE_ETA = np.r_[0.02, 0.02, 0.02, np.deg2rad([0.1, 0.1, 0.1])]
NOISE_NU = np.r_[0.01, 0.01, 0.01, np.deg2rad([0.05, 0.05, 0.05])]
COLUMNS = ["t_s", "x_m", "y_m", "z_m", "phi_rad", "theta_rad", "psi_rad", "u_m/s", "v_m/s", "w_m/s", "p_rad/s",
           "q_rad/s", "r_rad/s", "X_N", "Y_N", "Z_N", "K_Nm", "M_Nm", "N_Nm"]


def noisy_csv(result, path: Path, seed: int) -> Path:
    rng = np.random.default_rng(seed)
    eta = result["eta"] + rng.normal(size=result["eta"].shape) * NOISE_ETA[:, None]
    nu = result["nu"] + rng.normal(size=result["nu"].shape) * NOISE_NU[:, None]
    np.savetxt(path, np.c_[result.t, eta.T, nu.T, result["tau"].T], delimiter=",", header=",".join(COLUMNS),
               comments="", fmt="%.12g")
    return path


def _held_out(folder: Path) -> Path:
    """Another experiment of the same kind: other frequencies (x 0.85), another set-point, 60 s."""
    import re

    text = (EXAMPLES / "remus100-excite.toml").read_text()
    text = re.sub(r"frequency = ([0-9.]+)", lambda m: f"frequency = {float(m.group(1)) * 0.85:.4f}", text)
    text = text.replace('name = "remus100-excite"', 'name = "remus100-held-out"')
    text = text.replace("position = [1.0, 0.5, 1.0]", "position = [-0.5, 1.0, 2.0]").replace(
        "duration = 120.0", "duration = 60.0")
    (folder / "held-out.toml").write_text(text)
    return folder / "held-out.toml"


@pytest.fixture(scope="module")
def runs(ensured_module, tmp_path_factory):
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.simulate import simulate

    excite = ensured_module(load_scenario(EXAMPLES / "remus100-excite.toml"))
    held_out = ensured_module(load_scenario(_held_out(tmp_path_factory.mktemp("held-out"))))
    return simulate(excite), simulate(held_out)


def test_identify_writes_a_vehicle_that_fits_a_held_out_run(runs, tmp_path, capsys, cache_dir):
    from auvrac.app.identify import replay_fit

    excite, held_out = runs
    log = noisy_csv(excite, tmp_path / "excite.csv", seed=1)
    out = tmp_path / "remus-identified.toml"
    assert main(["identify", str(log), "--vehicle", "remus100", "--out", str(out), "--cache", str(cache_dir)]) == 0
    text = capsys.readouterr().out
    assert "| Y_vdot |" in text and "Written:" in text and (tmp_path / "remus-identified-report.md").exists()
    base, new = load_vehicle("remus100"), load_vehicle(out)
    truth = base.nominal_values()
    got = new.nominal_values()
    changed = [c for c in ("Y_vdot", "Z_wdot", "M_qdot", "N_rdot", "Cd_y", "Cd_z") if got[c] != truth[c]]
    assert len(changed) >= 5, "the sway, heave, pitch and yaw inertia and the cross-flow drag are determined"
    for c in changed:
        assert abs(got[c] / truth[c] - 1) <= 0.03, c
    kept = [c for c in ("X_udot", "K_pdot", "K_p|p|") if got[c] == truth[c]]
    assert kept and all(c in new.unchecked for c in kept)          # too little excited: the base's, marked
    assert "excite.csv (sha256" in new.source and "integrated over 2 s windows" in new.source
    fit = replay_fit(out, noisy_csv(held_out, tmp_path / "held-out.csv", seed=2), cache=cache_dir)
    assert np.all(fit <= 0.05), fit


def test_determined_coefficients_over_seeded_noise(runs, cache_dir, tmp_path):
    """20 noise seeds: every coefficient taken is within 3 % of the truth in each trial, and the 95 %
    intervals cover the truth in most (measured: docs/identify.md)."""
    from auvrac.app.identify import identify

    excite, _ = runs
    truth = load_vehicle("remus100").nominal_values()
    covered, taken = [], []
    for seed in range(20):
        result = identify([noisy_csv(excite, tmp_path / f"s{seed}.csv", seed)], "remus100", cache=cache_dir,
                          replay=False)
        assert not result.nrmse and not result.replays
        est = result.estimate
        for k, c in enumerate(est.names):
            if result.determined[c]:
                taken.append(abs(est.theta[k] / truth[c] - 1))
                covered.append(est.interval[k, 0] <= truth[c] <= est.interval[k, 1])
    assert max(taken) <= 0.03
    assert np.mean(covered) >= 0.85


def test_a_ros2_bag_gives_the_estimates_of_the_csv(runs, tmp_path, cache_dir):
    """The same noisy log as a ROS 2 bag in ROS's frames (ENU, FLU; written by rosbags) and as CSV."""
    pytest.importorskip("rosbags", reason="the logs extra (rosbags) is part of the test extra")
    from bag_tools import write_bag

    from auvrac.app.identify import identify
    from auvrac.runtime.logs import read_log

    excite, _ = runs
    csv = noisy_csv(excite, tmp_path / "log.csv", seed=4)
    logged = read_log(csv)
    bag = write_bag(tmp_path / "log_bag", logged.t, logged.eta, logged.nu, logged.tau)
    back = read_log(bag)
    np.testing.assert_allclose(back.t, logged.t, atol=1e-9)
    np.testing.assert_allclose(back.eta, logged.eta, atol=1e-9)
    np.testing.assert_allclose(back.nu, logged.nu, atol=1e-12)
    np.testing.assert_allclose(back.tau, logged.tau, rtol=1e-12, atol=1e-12)
    a = identify([csv], "remus100", cache=cache_dir).estimate
    b = identify([bag], "remus100", cache=cache_dir, topics={"odometry": "/auv/odom", "frames": "enu"}).estimate
    np.testing.assert_allclose(b.theta, a.theta, rtol=1e-6)
    from auvrac.core.errors import BadInputError

    with pytest.raises(BadInputError, match="no topic '/nope'"):
        read_log(bag, topics={"odometry": "/nope"})
    with pytest.raises(BadInputError, match="frames = 'xyz'"):
        read_log(bag, topics={"frames": "xyz"})


def test_bad_input_is_named(tmp_path, capsys, runs):
    excite, _ = runs
    log = noisy_csv(excite, tmp_path / "log.csv", seed=0)
    cases = [
        (["identify", str(log), "--vehicle", "remus100", "--coefficients", "X_udot,Q_rr"], "Q_rr: not a hydrodynamic"),
        (["identify", str(log), "--vehicle", "remus100", "--out", str(tmp_path / "x.txt")], "ends in .toml"),
        (["identify", str(tmp_path / "none.csv"), "--vehicle", "remus100"], "does not exist"),
        (["identify", str(log), "--vehicle", "remus100", "--window", "0"], "--window 0"),
        (["identify", str(log), "--vehicle", "remus100", "--window", "500"], "does not fit a log"),
        (["identify", str(log), "--vehicle", "remus100", "--coefficients", "x_nose"], "not a hydrodynamic"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err, argv


def _clean(name: str, folder: Path) -> Path:
    """A shipped scenario without its disturbance and uncertainty (forces identify cannot know of)."""
    from auvrac.runtime.scenario import load_scenario

    keep, skip = [], False
    for line in Path(load_scenario(name).path).read_text().splitlines():
        if line.startswith("["):
            skip = line.startswith(("[uncertainty", "[disturbance", "[sensors"))
        if not skip:
            keep.append(line)
    path = folder / f"{name}-clean.toml"
    path.write_text("\n".join(keep).replace(f'name = "{name}"', f'name = "{name}-clean"') + "\n")
    return path


@pytest.mark.parametrize("vehicle, base, expected", [
    ("bluerov2-heavy", "bluerov2-theorem2", ("Z_wdot", "N_rdot", "N_r|r|")),
    ("nps-auv2", EXAMPLES / "nps-auv2-fmu.toml", ("M_qdot", "N_rdot")),
])
def test_the_other_vehicles_through_excite(vehicle, base, expected, tmp_path, capsys, cache_dir, ensured):
    """auvrac excite -> simulate -> noisy CSV -> identify, one seed: what is taken is within 3 % (measured
    0.3 % for both), at least the coefficients of ``expected`` are taken, and the rest is kept and marked."""
    from auvrac.runtime.scenario import load_scenario
    from auvrac.runtime.simulate import simulate

    base = base if isinstance(base, Path) else _clean(base, tmp_path)
    experiment = tmp_path / f"{vehicle}-experiment.toml"
    assert main(["excite", vehicle, "--scenario", str(base), "--out", str(experiment), "--cache", str(cache_dir)]) == 0
    log = noisy_csv(simulate(ensured(load_scenario(experiment))), tmp_path / "log.csv", seed=3)
    out = tmp_path / f"{vehicle}-identified.toml"
    capsys.readouterr()
    assert main(["identify", str(log), "--vehicle", vehicle, "--out", str(out), "--cache", str(cache_dir)]) == 0
    truth, got, new = load_vehicle(vehicle).nominal_values(), load_vehicle(out).nominal_values(), load_vehicle(out)
    taken = [c for c in got if c in truth and got[c] != truth[c]]
    assert set(expected) <= set(taken), taken
    for c in taken:
        assert abs(got[c] / truth[c] - 1) <= 0.03, c
    kept = [c for c in ("X_udot", "K_pdot") if got[c] == truth[c]]
    assert all(c in new.unchecked for c in kept)
