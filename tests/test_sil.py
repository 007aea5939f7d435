"""Software in the loop: the exported C law, sampled, against the continuous closed loop.

Tolerance from the sampling period dt: the hold delays the force by dt/2 on
average, and the closed loop turns a delay into a lag of the trajectory; we
allow the trajectory to trail the continuous one by at most TRAIL sampling
periods of its fastest motion: max |eta_sil - eta| <= TRAIL dt max |eta_dot|
(over the axes, in SI). And the difference must shrink with dt (first order:
halving dt halves it; allowed: to 3/4, because the dead zone and the robust
term switch at slightly different times). Measured: Case II trails by 0.8 (50 Hz)
and 0.6 (100 Hz) periods, BlueROV2 by 7.7 (100 Hz) and 3.9 (200 Hz): its robust
term's gain beta_hat^2 / c on a 0.4 kg m^2 pitch inertia is the fastest mode there.
"""

from pathlib import Path

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.app.pipeline import ensure_for
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.controller import Controller
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.sil import simulate_sil
from auvrac.runtime.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compiled-loops")]
TRAIL = 10.0


def _difference(ref, sil, rate) -> np.ndarray:
    """max over the run of |eta_sil - eta|, per axis, at the common times (every 0.1 s)."""
    common = np.arange(0, min(ref.t[-1], sil.t[-1]) + 1e-9, 0.1)
    a = np.round(common / (ref.t[1] - ref.t[0])).astype(int)
    b = np.round(common * rate).astype(int)
    return np.abs(ref["eta"][:, a] - sil["eta"][:, b]).max(axis=1)


@pytest.mark.parametrize("scenario_name, law, rates", [
    ("case2", "remark5", (50.0, 100.0)),
    ("bluerov2-theorem2", "theorem2", (100.0, 200.0)),
])
def test_sil_converges_to_the_continuous_loop(scenario_name, law, rates, tmp_path, cache_dir):
    sc = load_scenario(scenario_name)
    vehicle = load_vehicle(sc.vehicle)
    ensure_for(vehicle, law, cache=cache_dir, actuated=True)
    ensure_for(vehicle, law, cache=cache_dir)
    assert main(["export", sc.vehicle, "--law", law, "--out", str(tmp_path / "pkg"), "--cache", str(cache_dir),
                 "--scenario", sc.path]) == 0
    ctl = Controller(tmp_path / "pkg")
    ref = simulate(sc, cache=cache_dir)
    speed = np.abs(np.gradient(ref["eta"], ref.t, axis=1)).max()
    diffs = []
    for rate in rates:
        r = simulate_sil(sc, ctl, rate, cache=cache_dir)
        assert r.success, f"{rate} Hz: {r.message}"
        held = np.einsum("kij,jk->ik", r["B"], r["command"])          # B f, f the held commands
        np.testing.assert_allclose(r["tau"], held, atol=1e-9 * np.abs(r["tau"]).max())  # a pure hold, no lag
        diffs.append(_difference(ref, r, rate))
        bound = TRAIL / rate * speed
        assert np.max(diffs[-1]) <= bound, (rate, diffs[-1], bound)
    assert np.max(diffs[1]) <= 0.75 * np.max(diffs[0]), diffs


def test_cli_software_in_the_loop(tmp_path, cache_dir, capsys):
    out = tmp_path / "res"
    scenario = tmp_path / "short.toml"
    scenario.write_text(Path(load_scenario("case2").path).read_text().replace("duration = 100.0", "duration = 5.0"))
    assert main(["simulate", str(scenario), "--controller-rate", "100", "--out", str(out),
                 "--cache", str(cache_dir)]) == 0
    assert "software in the loop" in capsys.readouterr().err
    assert (out / "case2.npz").is_file()
