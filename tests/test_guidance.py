"""Line-of-sight guidance: the geometry by value, the legs' timing, the scenario keys, and ILOS
against LOS under a cross current."""

import math
import tomllib

import numpy as np
import pytest
import sympy as sp

from auvrac.core.errors import ScenarioError
from auvrac.derive.guidance import GuidanceSymbols, guidance
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.guidance_legs import Guidance, leg_vector, legs
from auvrac.runtime.path_metrics import leg_metrics
from auvrac.runtime.scenario import load_scenario, parse_scenario, scenario_path
from auvrac.runtime.simulate import simulate


def _symbols(**values):
    names = ("lookahead", "kappa", "speed", "on", "x_k", "y_k", "course", "along0", "depth", "e_int")
    return GuidanceSymbols(*(sp.Float(values[n]) for n in names))


@pytest.mark.parametrize("course_deg, kappa, e_int", [(30.0, 0.0, 0.0), (-120.0, 0.7, 2.5), (179.0, 1.3, -1.0)])
def test_the_los_geometry_by_value(course_deg, kappa, e_int):
    rng = np.random.default_rng(4)
    x_k, y_k, Delta, U, s0, t = 10.0, -5.0, 15.0, 1.2, 3.0, 7.5
    course = math.radians(course_deg)
    eta = np.r_[rng.uniform(-30, 30, 2), 4.0, 0.1, -0.05, rng.uniform(-3, 3)]
    g = guidance(_symbols(lookahead=Delta, kappa=kappa, speed=U, on=1, x_k=x_k, y_k=y_k, course=course,
                          along0=s0, depth=12.0, e_int=e_int), sp.Matrix(eta), sp.Float(t), sp.zeros(6, 1))
    # by hand: the vehicle in the leg's frame (rotate by -course)
    d = eta[:2] - [x_k, y_k]
    along, cross = d @ [math.cos(course), math.sin(course)], d @ [-math.sin(course), math.cos(course)]
    assert float(g.along) == pytest.approx(along, rel=1e-12)
    assert float(g.cross) == pytest.approx(cross, rel=1e-12)
    psi_d = course - math.atan((cross + kappa * e_int) / Delta)
    assert float(g.heading) == pytest.approx(psi_d, rel=1e-12)
    assert float(g.e_int_dot) == pytest.approx(Delta * cross / (Delta**2 + (cross + kappa * e_int) ** 2), rel=1e-12)
    ahead = s0 + U * t - along
    assert float(g.along_error) == pytest.approx(ahead, rel=1e-12)
    expected = [eta[0] + ahead * math.cos(eta[5]), eta[1] + ahead * math.sin(eta[5]), 12.0, 0, 0, psi_d]
    np.testing.assert_allclose(np.array(g.setpoint, dtype=float).ravel(), expected, rtol=1e-12, atol=1e-12)


def test_guidance_off_gives_the_scenarios_setpoint_and_holds_e_int():
    sp_in = sp.Matrix([1.0, 2.0, 3.0, 0.0, 0.1, 0.2])
    g = guidance(_symbols(lookahead=10, kappa=1, speed=1, on=0, x_k=0, y_k=0, course=0.3, along0=0, depth=5,
                          e_int=0.4), sp.Matrix([3.0, 4.0, 5.0, 0, 0, 0]), sp.Float(2.0), sp_in)
    assert np.array(g.setpoint, dtype=float).ravel().tolist() == np.array(sp_in, dtype=float).ravel().tolist()
    assert float(g.e_int_dot) == 0.0


def test_legs_switch_when_the_along_path_point_reaches_each_waypoint():
    g = Guidance("los", np.array([[0.0, 0.0, 5.0], [30.0, 40.0, 6.0], [30.0, 0.0, 7.0]]), speed=2.0, lookahead=10.0)
    grid = np.arange(0, 60.01, 0.3)
    run = legs(g, grid)
    # leg 0 is 50 m long: reached at t = 25 s, the first output at or after it is 25.2 s (k = 84)
    assert [leg.k for leg in run] == [0, 84, 150]   # and 90 m at t = 45 s, on the grid: k = 150
    np.testing.assert_allclose(run[0].vector, [1, 0, 0, math.atan2(40, 30), 0.0, 6.0])
    np.testing.assert_allclose(run[1].vector, [1, 30, 40, -math.pi / 2, 2.0 * 25.2 - 50.0, 7.0], atol=1e-12)
    end = run[2]
    assert end.vector[0] == 0 and end.setpoint.tolist() == [30.0, 0.0, 7.0, 0.0, 0.0, -math.pi / 2]
    # a call starting 3 s into leg 1 sees the point 6 m further on at its t_int = 0
    assert run[1].t == grid[84] and run[1].speed == 2.0
    assert leg_vector(run[1], grid[84] + 3.0)[4] == pytest.approx(run[1].vector[4] + 6.0)


def _with(table: str, text: str) -> dict:
    """bluerov2-waves' document with ``[table]`` replaced by ``text``."""
    doc = tomllib.loads(scenario_path("bluerov2-waves").read_text())
    doc.pop("sea")
    doc[table] = tomllib.loads(text)
    return doc


@pytest.mark.parametrize("table, key, words", [
    ('kind = "los"\nwaypoints = [[0, 0, 1], [10, 0, 1]]\nspeed = 1.0\nlookahead = 5.0\nkappa = 0.5',
     "guidance.kappa", "plain LOS"),
    ('kind = "ilos"\nwaypoints = [[0, 0, 1], [10, 0, 1]]\nspeed = 1.0\nlookahead = 5.0', "guidance.kappa", "ILOS"),
    ('kind = "los"\nwaypoints = [[0, 0, 1]]\nspeed = 1.0\nlookahead = 5.0', "guidance.waypoints", "two"),
    ('kind = "los"\nwaypoints = [[0, 0, 1], [0, 0, 3]]\nspeed = 1.0\nlookahead = 5.0', "guidance.waypoints",
     "same x, y"),
    ('kind = "los"\nwaypoints = [[0, 0, 1], [10, 0, 1]]\nspeed = 0.0\nlookahead = 5.0', "guidance.speed", "> 0"),
    ('kind = "pure-pursuit"\nwaypoints = [[0, 0, 1], [10, 0, 1]]\nspeed = 1.0\nlookahead = 5.0', "guidance.kind",
     "one of"),
    ('kind = "los"\nwaypoints = [[0, 0, 1], [10, 0, 1]]\nspeed = 1.0\nlookahead = 5.0\nlookahed = 3.0',
     "lookahed", ""),
])
def test_bad_guidance_tables_name_the_key(table, key, words):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_with("guidance", table))
    assert key in str(info.value) and words in str(info.value)


@pytest.mark.parametrize("table, key, words", [
    ('spectrum = "pierson-moskowitz"\nHs = 1.0\nTp = 6.0\ngamma = 2.0', "sea.gamma", "Pierson-Moskowitz"),
    ('spectrum = "jonswap"\nHs = 1.0\nTp = 6.0\ngamma = 9.0', "sea.gamma", "[1, 7]"),
    ('spectrum = "jonswap"\nHs = 1.0\nTp = 6.0\ncomponents = 40', "sea.components", "24"),
    ('spectrum = "jonswap"\nHs = 1.0\nTp = 6.0\nband = [1.2, 3.0]', "sea.band", "bracket"),
    ('spectrum = "jonswap"\nHs = 1.0\nTp = 6.0\nwater_depth = "shallow"', "sea.water_depth", "deep"),
    ('spectrum = "jonswap"\nHs = -1.0\nTp = 6.0', "sea.Hs", "> 0"),
    ('spectrum = "bretschneider"\nHs = 1.0\nTp = 6.0', "sea.spectrum", "jonswap"),
])
def test_bad_sea_tables_name_the_key(table, key, words):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_with("sea", table))
    assert key in str(info.value) and words in str(info.value)


def test_a_sea_table_reads_back():
    sc = parse_scenario(_with("sea", 'spectrum = "jonswap"\nHs = 1.5\nTp = 7.0\ndirection_deg = 90.0\n'
                                     'spreading = 4.0\ncomponents = 12\nseed = 5\nwater_depth = "deep"\n'))
    sea = sc.sea
    assert (sea.Hs, sea.Tp, sea.gamma, sea.spreading, sea.components, sea.seed) == (1.5, 7.0, 3.3, 4.0, 12, 5)
    assert sea.direction == pytest.approx(math.pi / 2) and math.isinf(sea.depth)


@pytest.mark.slow
def test_ilos_removes_the_steady_cross_track_error_of_los(ensured):
    steady = {}
    for name in ("nps-auv2-los", "nps-auv2-los-plain"):
        scenario = ensured(load_scenario(name))
        result = simulate(scenario, closed_loop=build_closed_loop(scenario))
        assert result.success, result.message
        metrics = leg_metrics(result)
        steady[name] = [m["steady_cross_track"] for m in metrics if m["leg"] in (0, 2)]   # the long legs
        # the integral restarts at each leg
        e_int = result["guidance.e_int"].ravel()
        for m in metrics[1:]:
            k = int(np.searchsorted(result.t, m["t0"]))
            assert e_int[k] == 0.0
    # measured: LOS +3.71 m and -3.51 m, ILOS +0.20 m and -0.28 m (the current pushes east)
    assert all(abs(e) > 2.0 for e in steady["nps-auv2-los-plain"]), steady
    assert all(abs(e) < 0.5 for e in steady["nps-auv2-los"]), steady
    assert np.sign(steady["nps-auv2-los-plain"][0]) == -np.sign(steady["nps-auv2-los-plain"][1])
