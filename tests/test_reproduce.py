"""The paper's study: `auvrac reproduce` end to end, and its acceptance bounds.

Bounds are derived from the physics (see auvrac/app/study.py): per axis the
closed loop is M S_dot = -K S + d, e_dot = -e + S, so white noise of intensity
q gives an RMS error sqrt(q / (2 K (K + M))); the adaptive terms only add
gain. Case II is ultimately bounded by the Remark 5 dead zone radius epsilon
(plus the boundary layer of the robust term), here 3 epsilon on ||e||.
"""

import dataclasses
import json

import numpy as np
import pytest

from auvrac.app.cli import main
from auvrac.app.study import CASES, PE_CASES, SATURATION_CASES, SETTLE_TIME, baseline_verdicts
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate

# One reproduction per run: every test of this file on the same xdist worker.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("reproduction")]

ATTITUDE = ("roll", "pitch", "yaw")


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("reproduction")
    assert main(["reproduce", "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_every_promised_file_is_written(reproduction):
    out, summary = reproduction
    for k in range(1, 13):
        assert (out / "figures" / f"fig{k}.png").stat().st_size > 10_000
    for case in CASES + SATURATION_CASES + PE_CASES:
        for ext in ("npz", "json", "csv"):
            assert (out / "results" / f"{case}.{ext}").is_file()
    md = (out / "summary.md").read_text()
    assert "Where the result differs from the paper's claims" in md
    assert set(summary["cases"]) == set(CASES + SATURATION_CASES + PE_CASES)
    pe = summary["persistent_excitation"]["pe-theorem1"]["estimates"]
    assert all(e["relative_error"] < 0.05 and not e["started_at_true"] for e in pe.values())
    fr = summary["frequency_response"]
    assert fr["closed_loop_poles_max_real_1_per_s"] < 0
    assert all(0.1 < b < 100 for b in fr["bandwidth_rad_per_s"].values())
    assert "the linearised vehicle (Fig. 12)" in md
    assert "persistent excitation (Fig. 11)" in md and "| X_u\\|u\\| |" in md
    assert "Beyond the paper: actuator limits" in md and "Beyond the paper: campaigns" in md
    assert (out / "campaigns" / "case2-montecarlo" / "case2-montecarlo.nc").is_file()
    # every file the user's, as the summary is (figures are drawn into private temporaries first)
    mode = (out / "summary.json").stat().st_mode & 0o777
    assert {p.stat().st_mode & 0o777 for p in out.rglob("*") if p.is_file()} == {mode}


def test_a_part_of_the_study_runs_alone(tmp_path, cache_dir):
    # --only paper,pe: the paper's cases and the PE runs, their figures (1-6, 11), their sections, nothing else
    out = tmp_path / "part"
    assert main(["reproduce", "--only", "pe,paper", "--duration", "4", "--out", str(out)]) == 0
    figures = sorted(int(p.stem[3:]) for p in (out / "figures").glob("fig*.png"))
    assert figures == [1, 2, 3, 4, 5, 6, 11]
    assert sorted(p.stem for p in (out / "results").glob("*.npz")) == sorted(CASES + PE_CASES)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parts"] == ["paper", "pe"] and set(summary["cases"]) == set(CASES + PE_CASES)
    assert "verifier" in summary and "persistent_excitation" in summary
    assert not {"baselines", "campaigns", "saturation", "frequency_response"} & set(summary)
    md = (out / "summary.md").read_text()
    assert "Parts of the study run: paper, pe (`auvrac reproduce --only paper,pe`" in md
    assert not (out / "campaigns").exists()


def test_a_study_without_runs_has_a_summary():
    # --only campaigns: no case of the study runs; the summary still has its header and settling time
    from auvrac.app.study import summarize
    from auvrac.app.study.summary import summary_markdown as _markdown

    summary = summarize({}, {})
    assert summary["cases"] == {} and summary["comparison_with_paper"] == [] and summary["settle_time_s"] == 20.0
    md = _markdown({**summary, "parts": ["campaigns"]})
    assert "--only campaigns" in md and "Where the result differs" not in md


def test_baselines_are_compared(reproduction):
    _, summary = reproduction
    rows = {(b["case"], b["law"]): b for b in summary["baselines"]}
    assert {law for _, law in rows} == {"theorem1", "remark5", "computed-torque", "slotine-li", "slotine-li-robust",
                                        "pd-gravity", "lqr"}
    # Case II's biased sine (3 kN peak in heave): without adaptation or robust term the depth error after
    # settling is about peak / K_z = 3000 / 47000 = 6 cm; Remark 5's is bounded by its dead zone (2 cm).
    ct, r5 = rows[("case2", "computed-torque")], rows[("case2", "remark5")]
    assert ct["max_abs_error_after_settling"]["z"] > 2 * r5["max_abs_error_after_settling"]["z"]
    assert 0.03 < ct["max_abs_error_after_settling"]["z"] < 0.1
    # PD and LQR (same stiffness K) have no model feedforward: the same order of depth error as computed torque
    for law in ("pd-gravity", "lqr"):
        z = rows[("case2", law)]["max_abs_error_after_settling"]["z"]
        assert 0.5 * ct["max_abs_error_after_settling"]["z"] < z < 2 * ct["max_abs_error_after_settling"]["z"], law


def test_iae_is_the_integral_of_the_absolute_error(reproduction):
    out, summary = reproduction
    data = np.load(out / "results" / "case2.npz")
    t, e = data["t"], data["e"]
    # Simpson's rule on the stored trajectory (a different quadrature from the summary's trapezoid)
    from scipy.integrate import simpson

    iae = summary["cases"]["case2"]["iae"]
    assert iae["z"] == pytest.approx(simpson(np.abs(e[2]), x=t), rel=1e-3)
    assert iae["yaw"] == pytest.approx(np.degrees(simpson(np.abs(e[5]), x=t)), rel=1e-3)
    rows = {(b["case"], b["law"]): b for b in summary["baselines"]}
    assert rows[("case2", "remark5")]["iae"]["z"] < rows[("case2", "computed-torque")]["iae"]["z"]


def test_the_comparison_holds_over_a_monte_carlo_not_one_run(reproduction):
    _, summary = reproduction
    mc = summary["baseline_montecarlo"]
    laws = mc["laws"]
    assert mc["runs"] == 20 and set(laws) == {"remark5", "computed-torque", "slotine-li", "slotine-li-robust",
                                              "pd-gravity", "lqr"}
    assert all(m["failed"] == 0 for m in laws.values())
    # over every draw Remark 5's worst depth error is below the best of the laws without a robust term
    for law in ("computed-torque", "slotine-li", "pd-gravity", "lqr"):
        assert laws["remark5"]["max_m"] < 0.5 * laws[law]["median_m"], law
    assert laws["slotine-li-robust"]["max_m"] < laws["remark5"]["median_m"]


def test_campaigns_answer_with_numbers(reproduction):
    _, summary = reproduction
    mc = summary["campaigns"]["case2-montecarlo"]
    assert mc["runs"] >= 200 and mc["failed"] == 0
    assert mc["max_depth_error_after_settling_m"]["max"] < 3 * 0.02 + 0.01   # the dead zone's bound (3 epsilon)
    rho = {r["rho"]: r for r in summary["campaigns"]["rho-sweep"]["rho"]}
    # 1/(2 rho) only matters against K (8300-98000) when rho is small: the roll error falls tenfold by 1e-5
    assert rho[1e-6]["roll"] < 0.1 * rho[1.0]["roll"]
    assert abs(rho[10.0]["roll"] / rho[0.1]["roll"] - 1) < 0.01


def test_anti_windup_is_shown_to_work(reproduction):
    out, summary = reproduction
    sat = summary["saturation"]
    plain, aw = sat["case2-saturated"], sat["case2-saturated-aw"]
    assert plain["axis"] == "z" and plain["unit"] == "N"
    assert plain["peak_achieved"] <= 5000.0 * (1 + 1e-9) and aw["peak_achieved"] <= 5000.0 * (1 + 1e-9)
    assert plain["peak_commanded"] > 2 * 5000.0
    assert plain["beta_hat_max"] > 100 * aw["beta_hat_max"]
    assert aw["max_abs_error_after_recovery"] < plain["max_abs_error_after_recovery"]
    plain, aw = sat["bluerov2-saturated"], sat["bluerov2-saturated-aw"]
    assert plain["axis"] == "x"
    for s in (plain, aw):       # T200: no thrust beyond its own limit, forward or reverse
        assert 0.99 < s["thrust_max_fraction_of_limit"] <= 1 + 1e-12
    assert plain["alpha_hat_max"] > 2 * aw["alpha_hat_max"]           # measured 3.6x
    # allocated in the loop, and converged there; both recover (README, "Actuators")
    assert plain["allocation"] == aw["allocation"] == "in-loop"
    assert max(plain["allocation_residual_max"], aw["allocation_residual_max"]) <= 1e-9
    assert max(plain["max_abs_error_after_recovery"], aw["max_abs_error_after_recovery"]) < 0.5
    assert sat["case2-saturated"]["allocation"] == "held"
    md = (out / "summary.md").read_text()
    assert "BlueROV2 Heavy: eight T200 thrusters" in md and "min along-run margin" in md
    assert "The thrust allocation runs inside the right-hand side" in md


def test_case1_errors_settle_below_the_noise_bound(reproduction):
    # The prediction is derived in tests/test_noise.py (Lyapunov equation of the linearised loop).
    from test_noise import predicted_rms, stiffness

    out, summary = reproduction
    for case in ("case1-rho1", "case1-rho0.3"):
        m = summary["cases"][case]
        sc = load_scenario(case)
        data = np.load(out / "results" / f"{case}.npz")
        after = data["t"] >= SETTLE_TIME
        M = np.array([np.diag(x) for x in data["M_eta"][after]]).mean(axis=0)
        K, q, k = np.diag(sc.controller.K), sc.disturbance.noise_intensity, stiffness(sc)
        for i, axis in zip((3, 4, 5), ATTITUDE, strict=True):
            predicted = np.degrees(predicted_rms(K[i] + 1 / (2 * sc.controller.rho), M[i], q[i], k[i]))
            assert 0.6 * predicted < m["rms_error_after_settling"][axis] < 1.3 * predicted, (case, axis)
            assert m["max_abs_error_after_settling"][axis] <= 5 * predicted, (case, axis)  # 5 sigma


def test_the_reported_rho_ratio_is_that_of_the_saved_runs(reproduction):
    # rho = 0.3 against 1 changes the gain by 1.2 in 8300: the effect (~1e-4) is below what the
    # linear prediction can resolve here; tests/test_noise.py shows rho at a value that matters.
    # The summary's number must be the one the saved trajectories give.
    out, summary = reproduction
    rms = {}
    for case in ("case1-rho1", "case1-rho0.3"):
        data = np.load(out / "results" / f"{case}.npz")
        after = data["t"] >= SETTLE_TIME
        rms[case] = np.sqrt((data["e"][3:, after] ** 2).mean(axis=1))
    for i, axis in enumerate(ATTITUDE):
        assert summary["rho_rms_ratio"][axis] == pytest.approx(rms["case1-rho0.3"][i] / rms["case1-rho1"][i],
                                                               rel=1e-12)


def test_case2_errors_stay_bounded_after_the_disturbance(reproduction):
    out, summary = reproduction
    data = np.load(out / "results" / "case2.npz")
    eps = load_scenario("case2").controller.epsilon
    after = data["t"] >= SETTLE_TIME
    assert np.linalg.norm(data["e"][:, after], axis=0).max() <= 3 * eps
    for name in ("theta_hat", "alpha_hat", "beta_hat"):
        assert np.all(np.isfinite(data[name]))
    assert np.abs(data["theta_hat"]).max() < 10 * np.abs(data["theta_true"]).max()
    m = summary["cases"]["case2"]
    assert m["beta_hat_final"] < 10 * m["beta_true"]


def test_dead_zone_stops_beta_hat_where_theorem2_does_not(reproduction):
    out, _ = reproduction
    data = np.load(out / "results" / "case2.npz")
    frozen = np.abs(np.diff(data["beta_hat"])) <= 1e-5 * data["beta_hat"].max()
    base = load_scenario("case2")
    no_dead_zone = dataclasses.replace(base, controller=dataclasses.replace(base.controller, law="theorem2"))
    growing = simulate(no_dead_zone)["beta_hat"]
    assert frozen.mean() > 0.3
    assert (np.diff(growing) > 0).mean() > 0.99  # beta_hat_dot = gamma_b ||S|| never stops


def test_verifier_and_integrated_inequalities_in_the_summary(reproduction):
    out, summary = reproduction
    assert all(v["passed"] for v in summary["verifier"].values())
    runs = summary["along_runs"]["runs"]
    assert set(runs) == set(CASES) and all(r["holds"] for r in runs.values())
    assert summary["along_runs"]["inertia_mismatch"]["alpha1"] > 0
    # The margins recomputed from the saved V and bound: V(0) + int bound - V(t), trapezoid rule
    # over each output interval with the bound just after its start and just before its end.
    for case in CASES:
        data = np.load(out / "results" / f"{case}.npz")
        t, V = data["t"], data["V"]
        integral = np.r_[0.0, np.cumsum((data["bound"][:-1] + data["bound_left"][1:]) / 2 * np.diff(t))]
        margin = V[0] + integral - V
        assert margin[1:].min() == pytest.approx(runs[case]["smallest"], rel=1e-9, abs=1e-9)
        assert margin.min() >= -1e-6 * (V[0] + np.abs(integral).max())


def test_integrated_inequality_can_fail(ensured):
    from auvrac.runtime.lyapunov import integrated_inequality

    scenario = ensured(load_scenario("case2")).replace_run(duration=10.0)
    result = simulate(scenario)
    assert integrated_inequality(result, scenario)["holds"]
    result.signals["V"] = result["V"] + np.linspace(0, 10 * result["V"][0], result.t.size)  # V grows
    assert not integrated_inequality(result, scenario)["holds"]


def test_baseline_verdicts_win_tie_and_lose_by_ten_percent():
    def row(law, label, z, energy, status="The run reached the end time."):
        return {"case": "case2", "law": law, "label": label, "control_energy_force_N2s": energy,
                "max_abs_error_after_settling": {"z": z}, "status": status}

    rows = [row("remark5", "paper's law", 0.02, 100.0), row("a", "a", 0.0225, 50.0), row("b", "b", 0.019, 100.0),
            row("c", "c", 0.01, 200.0), row("d", "d", 1e-3, 1.0, "Stopped at t = 0.6 s: the control force ...")]
    v = baseline_verdicts(rows)
    assert v[0].startswith("case2, remark5 against a: wins on max depth error (0.02 against 0.0225 m), loses on")
    assert "against b: ties on max depth error" in v[1] and "ties on control energy" in v[1]
    assert "against c: loses on max depth error" in v[2] and "wins on control energy" in v[2]
    assert v[3] == ("case2, remark5 against d: wins: the run of d stopped early "
                    "(Stopped at t = 0.6 s: the control force ...)")
    assert len(v) == 4
