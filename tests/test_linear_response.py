"""The linearised vehicle's responses (``auvrac plot VEHICLE --bode``) and a run's animation
(``auvrac plot RESULT --animate``): step responses against closed forms, the first instant
against M^-1 of the vehicle, the Bode figure's numbers against H(j omega) by hand, the
figures and the GIF opened and looked into."""

from __future__ import annotations

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.runtime.linear_response import default_frequencies, growth_rate, step_horizon, step_response


def test_a_first_order_lag_steps_to_b_over_a():
    a, b = 0.7, 2.5
    t = np.array([0.0, 0.3, 1.0, 4.0, 20.0])
    y = step_response([[-a]], [[b]], [[1.0]], [[0.0]], t)[:, 0, 0]
    np.testing.assert_allclose(y, b / a * (1 - np.exp(-a * t)), rtol=1e-12, atol=1e-15)


def test_a_double_integrator_steps_to_t_squared_over_two():
    """Singular A: the augmented exponential still holds (position t^2/2, speed t)."""
    t = np.linspace(0, 5, 6)
    y = step_response([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), np.zeros((2, 1)), t)
    np.testing.assert_allclose(y[:, 0, 0], t ** 2 / 2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(y[:, 1, 0], t, rtol=1e-12, atol=1e-14)


def test_a_feedthrough_and_two_inputs_keep_their_places():
    A = np.diag([-1.0, -3.0])
    B = np.array([[1.0, 0.0], [0.0, 2.0]])
    D = np.array([[0.0, 0.5], [0.0, 0.0]])
    y = step_response(A, B, np.eye(2), D, [2.0])[0]
    np.testing.assert_allclose(y, [[1 - np.exp(-2.0), 0.5], [0.0, 2 / 3 * (1 - np.exp(-6.0))]], rtol=1e-12)
    with pytest.raises(ValueError, match="t = -1"):
        step_response(A, B, np.eye(2), D, [-1.0])


def test_horizon_and_growth_follow_the_modes():
    assert growth_rate(np.diag([-1.0, 0.25])) == pytest.approx(0.25)
    assert step_horizon(np.diag([-1.0, 0.25])) == pytest.approx(3 / 0.25 if 3 / 0.25 < 5 else 5.0)
    assert step_horizon(np.diag([-0.1, -0.1])) == pytest.approx(40.0)
    assert step_horizon(np.zeros((2, 2))) == pytest.approx(60.0)
    w = default_frequencies(np.diag([-0.1, -10.0]))
    assert w[0] == pytest.approx(1e-3) and w[-1] == pytest.approx(1e3)


def _added_mass(v) -> np.ndarray:
    """M_A = -[X_udot ...] from the vehicle file's coefficients, symmetric (Fossen 2021 eq. 6.35)."""
    M_A = np.zeros((6, 6))
    for name, value in v.added_mass.items():
        i, j = "XYZKMN".index(name[0]), "uvwpqr".index(name[2])
        M_A[i, j] = M_A[j, i] = -value
    return M_A


def test_the_vehicle_starts_at_M_inverse_and_the_bode_matches_its_formula(cache_dir):
    """Just after a unit step the velocity is M^-1 t (the vehicle's own mass matrix, rigid body and
    added mass); the frequency response at one omega equals C (j omega I - A)^-1 B by hand."""
    import auvrac
    from auvrac.runtime.linearize import frequency_response

    v = auvrac.load_vehicle("nps-auv2")
    lin = auvrac.linearize(v, np.zeros(6), [1.5, 0, 0, 0, 0, 0], tau="hold", cache=cache_dir)
    M = v.rigid_body_mass_matrix() + _added_mass(v)
    dt = 1e-4
    first = lin.step_response([dt])[0][6:] / dt            # nu per tau, per second: M^-1 as dt -> 0
    M_inv = lin.B[6:]
    np.testing.assert_allclose(first, M_inv, rtol=1e-3, atol=1e-12)
    np.testing.assert_allclose(M_inv, np.linalg.inv(M), rtol=1e-9, atol=1e-12)
    w = 0.37
    by_hand = lin.C @ np.linalg.inv(1j * w * np.eye(12) - lin.A) @ lin.B
    np.testing.assert_allclose(lin.frequency_response([w])[0], by_hand, rtol=1e-10)
    np.testing.assert_allclose(frequency_response(lin.A, lin.B, lin.C, lin.D, [w])[0], by_hand, rtol=1e-10)
    assert growth_rate(lin.A) > 0.05          # the torpedo's known sway-yaw instability at speed


@pytest.mark.slow
def test_plot_bode_draws_both_figures_and_refuses_a_bad_pose(tmp_path, capsys, cache_dir):
    from matplotlib.image import imread

    assert main(["plot", "nps-auv2", "--bode", "--speed", "1.5", "--out", str(tmp_path),
                 "--cache", str(cache_dir)]) == 0
    for kind in ("bode", "step"):
        image = imread(tmp_path / f"nps-auv2-{kind}.png")
        assert image.shape[0] > 300 and image[..., :3].std() > 0.05, kind
    capsys.readouterr()
    assert main(["plot", "nps-auv2", "--bode", "--at", "1,2,3", "--out", str(tmp_path)]) == 2
    assert "--at '1,2,3' is not a pose" in capsys.readouterr().err
    assert main(["plot", "nps-auv2", "--bode", "--at", "0,0,0,0,90,0", "--out", str(tmp_path)]) == 2
    assert "singularity" in capsys.readouterr().err


def _small_result():
    """A made-up run: a helix with a turning heading (no compiled loop needed)."""
    from auvrac.runtime.result import Result

    t = np.linspace(0, 10, 101)
    eta = np.vstack([np.cos(t), np.sin(t), 0.2 * t, 0 * t, 0 * t, t])
    return Result(t=t, y=np.zeros((0, t.size)), signals={"eta": eta, "eta_des": eta * 0.9}, state_names=(),
                  status=0, message="made up", stats={}, metadata={"scenario": {"name": "helix"}})


def test_the_animation_is_a_gif_of_the_run(tmp_path):
    from PIL import Image

    from auvrac.core.errors import BadInputError
    from auvrac.runtime.animation import animate

    path = animate(_small_result(), tmp_path / "helix.gif", seconds=2, fps=10)
    with Image.open(path) as gif:
        assert gif.n_frames == 20
        first = np.asarray(gif.convert("RGB"), float)
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"), float)
    assert first.std() > 5 and np.abs(first - last).mean() > 0.1        # drawn, and it moves
    with pytest.raises(BadInputError, match="written as .gif or .mp4"):
        animate(_small_result(), tmp_path / "helix.avi")
    with pytest.raises(BadInputError, match="fps"):
        animate(_small_result(), tmp_path / "helix.gif", fps=0)
    assert not (tmp_path / "helix.avi").exists()


def test_an_mp4_without_ffmpeg_says_so(tmp_path, monkeypatch):
    import shutil

    from auvrac.core.errors import BadInputError
    from auvrac.runtime.animation import animate

    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(BadInputError, match="MP4 needs ffmpeg"):
        animate(_small_result(), tmp_path / "helix.mp4")
