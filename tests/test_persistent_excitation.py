"""Persistent excitation: the estimates converge to the plant's values when the plant lies in the
regressor's span (pe-theorem1), and what they converge to when it does not (pe-theorem2).

The excitation is recomputed here from the run's regressor output, independently of the
reproduction's summary: the Gram matrix of zeta over the run, each parameter in units of its
plant value, must be well conditioned for the convergence to mean anything.
"""

import numpy as np
import pytest

from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate

pytestmark = pytest.mark.xdist_group("compiled-loops")


@pytest.fixture(scope="module")
def pe_runs(ensured_module):
    return {name: simulate(ensured_module(load_scenario(name))) for name in ("pe-theorem1", "pe-theorem2")}


def _relative_errors(r) -> np.ndarray:
    return (r["theta_hat"] - r["theta_true"][:, None]) / np.abs(r["theta_true"])[:, None]


def test_pe_vehicle_extends_bluerov2_and_adapts_its_quadratic_damping():
    sc = load_scenario("pe-theorem1")
    v, base = load_vehicle(sc.vehicle), load_vehicle("bluerov2-heavy")
    assert tuple(v.controller.adapted) == ("X_u|u|", "Y_v|v|", "Z_w|w|", "N_r|r|")
    assert v.damping == base.damping and v.added_mass == base.added_mass and v.mass == base.mass


def test_estimates_converge_to_the_plant_within_5_percent_when_it_is_in_the_span(pe_runs):
    r = pe_runs["pe-theorem1"]
    assert r.success, r.message
    rel = _relative_errors(r)
    assert np.all(np.abs(rel[:, 0]) > 0.2)                   # they start 23-100 % off (the nominal values)
    assert np.all(np.abs(rel[:, -1]) < 0.05), dict(zip(r.metadata["adapted"], rel[:, -1], strict=True))
    # and stay there over the last quarter of the run, not just at its end
    assert np.all(np.abs(rel[:, r.t >= 75.0]) < 0.05)


def test_the_reference_excites_every_adapted_parameter(pe_runs):
    for name, r in pe_runs.items():
        zeta = r["zeta"] * np.abs(r["theta_true"])[None, None, :]      # N per unit relative change
        dt = np.diff(r.t)
        mid = 0.5 * (zeta[1:] + zeta[:-1])
        gram = np.einsum("nip,niq,n->pq", mid, mid, dt)               # trapezoid-like, independent of study.py
        eig = np.linalg.eigvalsh(gram)
        assert eig[0] > 1.0 and eig[-1] / eig[0] < 1e6, (name, eig)


def test_unmodelled_dynamics_bias_the_estimates_but_not_all_of_them(pe_runs):
    # pe-theorem2: added mass +-30 %, inertia +-20 %, a biased sine. The translational estimates,
    # well excited, still end within 5 %; the yaw one absorbs the unmodelled yaw torque.
    r = pe_runs["pe-theorem2"]
    assert r.success, r.message
    rel = dict(zip(r.metadata["adapted"], _relative_errors(r)[:, -1], strict=True))
    for p in ("X_u|u|", "Y_v|v|", "Z_w|w|"):
        assert abs(rel[p]) < 0.05, (p, rel[p])
    assert abs(rel["N_r|r|"]) > 0.5
    assert np.abs(r["e"][:3, r.t >= 50.0]).max() < 0.05           # the robust term holds the tracking


def test_learning_shows_in_the_tracking(pe_runs):
    # pe-theorem1: as the damping estimates converge the position error of the same reference falls
    # (measured 0.29 m over 20-50 s, 0.02 m after 80 s)
    r = pe_runs["pe-theorem1"]
    early = np.abs(r["e"][:3, (r.t >= 20.0) & (r.t < 50.0)]).max()
    late = np.abs(r["e"][:3, r.t >= 80.0]).max()
    assert late < 0.2 * early
