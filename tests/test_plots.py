"""The figures show the quantities their captions name, in the units on their axes.

Each figure's line data is compared with the same quantity computed here from
the Result (deg for angles, kN for forces, |Theta| / rho for the estimates),
so a wrong unit, a wrong sign or a wrong formula in a figure fails a test.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from auvrac.runtime import plots  # noqa: E402
from auvrac.runtime.scenario import load_scenario  # noqa: E402
from auvrac.runtime.simulate import simulate  # noqa: E402


@pytest.fixture(scope="module")
def run(ensured_module):
    return simulate(ensured_module(load_scenario("case1-rho1")).replace_run(duration=4.0))


def _lines(ax):
    return [line.get_ydata() for line in ax.get_lines()]


def test_noise_figure_is_d_in_kN(run):
    fig = plots.fig_noise(run, "t")
    top, bottom = fig.axes[:2]
    for i, y in enumerate(_lines(top)):
        np.testing.assert_allclose(y, run["d"][i] / 1e3)
    for i, y in enumerate(_lines(bottom)):
        np.testing.assert_allclose(y, run["d"][3 + i] / 1e3)
    plt.close(fig)


def test_attitude_figure_is_roll_and_the_pitch_and_yaw_errors_in_degrees(run):
    fig = plots.fig_attitude_errors({"a": run}, "t")
    roll, pitch, yaw = (_lines(a)[0] for a in fig.axes[:3])
    np.testing.assert_allclose(roll, run["eta"][3] * 180 / np.pi)
    np.testing.assert_allclose(pitch, run["e"][4] * 180 / np.pi)
    np.testing.assert_allclose(yaw, run["e"][5] * 180 / np.pi)
    plt.close(fig)


def test_estimate_figures_are_magnitudes_over_rho(run):
    rho = 1025.0
    fig = plots.fig_added_mass(run, rho, "t")
    adapted = run.metadata["adapted"]
    for a, name in zip(fig.axes, ["X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"], strict=True):
        j = adapted.index(name)
        estimate, true, nominal = _lines(a)
        np.testing.assert_allclose(estimate, np.abs(run["theta_hat"][j]) / rho)
        np.testing.assert_allclose(true, abs(run["theta_true"][j]) / rho)
        np.testing.assert_allclose(nominal, abs(run["theta_nominal"][j]) / rho)
    plt.close(fig)


def test_estimation_error_figure_is_the_absolute_and_relative_norm(run):
    fig = plots.fig_estimation_error(run, "t")
    err = run["theta_true"][:, None] - run["theta_hat"]
    absolute = np.sqrt(np.sum(err**2, axis=0))
    relative = np.sqrt(np.sum((err / np.abs(run["theta_true"])[:, None]) ** 2, axis=0))
    np.testing.assert_allclose(_lines(fig.axes[0])[0], absolute)
    np.testing.assert_allclose(_lines(fig.axes[1])[0], relative)
    assert relative.max() > 0.01                      # the run starts away from the plant's values
    plt.close(fig)


def test_rho_sweep_figure_is_the_mean_rms_attitude_error_per_rho_in_degrees():
    import xarray as xr

    from auvrac.runtime.campaign_summary import fig_rho_sweep

    rng = np.random.default_rng(1)
    rho = np.repeat([1e-3, 1e-1, 10.0], 4)
    rms = rng.uniform(1e-4, 1e-2, (rho.size, 6))
    ds = xr.Dataset({"factor_controller_rho": ("run", rho), "rms_error_after_settling": (("run", "axis"), rms)})
    fig = fig_rho_sweep(ds)
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    for k, axis in ((3, "roll"), (4, "pitch"), (5, "yaw")):
        np.testing.assert_allclose(lines[axis].get_xdata(), [1e-3, 1e-1, 10.0])
        expected = [np.rad2deg(rms[rho == r, k]).mean() for r in (1e-3, 1e-1, 10.0)]
        np.testing.assert_allclose(lines[axis].get_ydata(), expected)
    plt.close(fig)


def test_baseline_figure_centres_each_case_group_and_plots_rms_and_peak():
    def row(case, label, roll, peak):
        return {"case": case, "label": label, "peak_force_N": peak,
                "rms_error_after_settling": {"roll": roll, "pitch": 0.0, "yaw": 0.0}}

    laws = ("paper's law", "pd", "lqr")
    rows = [row(c, law, 3.0 * (k + 1) + j, 1000.0 * (j + 1)) for k, c in enumerate(("c1", "c2"))
            for j, law in enumerate(laws)]
    fig = plots.fig_baselines(rows)
    left, right = fig.axes[:2]
    bars = left.patches
    assert len(bars) == 6
    width = 0.8 / 3
    # law j of case k is centred at k + (j - 1) width: the group of three straddles the case's tick
    centres = sorted(b.get_x() + b.get_width() / 2 for b in bars)
    np.testing.assert_allclose(centres, [-width, 0, width, 1 - width, 1, 1 + width], atol=1e-12)
    heights = {round(b.get_x() + b.get_width() / 2, 9): b.get_height() for b in bars}
    assert heights[round(1 + width, 9)] == pytest.approx(np.sqrt((6.0 + 2) ** 2 / 3))   # RMS of (roll, 0, 0)
    assert sorted(b.get_height() for b in right.patches) == [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]   # kN
    plt.close(fig)
