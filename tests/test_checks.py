"""The structural checks pass on the shipped vehicles and fail on broken models."""

import dataclasses

import sympy as sp

from auvrac.core.vehicle import load_vehicle
from auvrac.derive.checks import NumericModel, _exact_checks, _numeric_checks, run_checks
from auvrac.derive.model import body_model, earth_model

from conftest import derived


def test_all_checks_pass_for_shipped_vehicles(vehicle_name):
    results, timings = run_checks(load_vehicle(vehicle_name), points=200)
    failed = [r for r in results if not r.passed]
    assert not failed, failed
    names = {r.name for r in results}
    assert {"C(nu) = -C(nu)^T", "nu^T C(nu) nu = 0", "s^T (M_eta_dot - 2 C_eta) s = 0",
            "H = H0 + zeta Theta_p", "eta_dd(earth) = J nu_dot + J_dot nu", "M_eta = M_eta^T > 0"} <= names


def test_checks_catch_a_non_skew_coriolis_matrix():
    vehicle, body, _, _ = derived("remus100", "plant")
    broken = dataclasses.replace(body, C=body.C + sp.diag(*[body.nu[0]] * 6))
    results = {r.name: r for r in _exact_checks(broken)}
    assert not results["C(nu) = -C(nu)^T"].passed
    assert not results["nu^T C(nu) nu = 0"].passed


def test_checks_catch_a_wrong_earth_frame_coriolis():
    vehicle = load_vehicle("remus100")
    body = body_model(vehicle, "plant")
    earth = earth_model(body)
    # Drop the -M J^-1 J_dot term from C_eta: the identities must fail.
    wrong = dataclasses.replace(earth)
    vars(wrong)["C_eta"] = body.J_inv.T * body.C * body.J_inv       # C_eta is formed when first read: set it
    assert wrong.C_eta != earth.C_eta
    results = {r.name: r for r in _numeric_checks(NumericModel(wrong, with_M_eta_dot=True), "plant", 20,
                                                  1e-9, 0)}
    assert not results["s^T (M_eta_dot - 2 C_eta) s = 0"].passed
    assert not results["eta_dd(earth) = J nu_dot + J_dot nu"].passed
    assert not results["H = C_eta eta_dot + D_eta eta_dot"].passed
