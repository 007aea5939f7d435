"""The derived SymPy model against an independent NumPy implementation of Fossen's formulas.

The reference (tests/reference) reads the raw vehicle files and converts their
values itself, so that units and SNAME names are not checked against themselves.
"""

import numpy as np
import pytest

from auvrac.core.vehicle import load_vehicle, vehicle_path

from conftest import DATA, VEHICLES, derived, numeric
from fossen import FossenNumpy
from raw_vehicle import read_raw_vehicle

POINTS = 200
#: Shipped vehicles plus a test vehicle with every centre off the origin (x_g, y_g, x_b, y_b != 0).
ALL = [*VEHICLES, str(DATA / "offset-rov.toml")]


def raw(name):
    return read_raw_vehicle(vehicle_path(name))


def states(seed, n=POINTS):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        eta = np.concatenate([rng.normal(0, 5, 3), rng.uniform(-1.3, 1.3, 3)])
        nu = np.concatenate([rng.normal(0, 1.5, 3), rng.normal(0, 0.4, 3)])
        yield rng, eta, nu


@pytest.fixture(params=ALL, ids=lambda p: p.rsplit("/", 1)[-1])
def any_vehicle(request):
    return request.param


def test_loader_values_equal_the_independent_reading(any_vehicle):
    v, r = load_vehicle(any_vehicle), raw(any_vehicle)
    np.testing.assert_allclose(v.added_mass_matrix(), r.M_A, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(v.rigid_body_mass_matrix(), r.M_RB, rtol=1e-14)
    for _, _, value, name in r.damping:
        assert v.damping[name] == pytest.approx(value, rel=1e-14), name


# Hand-derived, from dimensional = primed * (rho/2) L^k with rho/2 = 500 kg/m^3, L = 5.3 m
# (L^2 = 28.09, L^3 = 148.877, L^4 = 789.0481, L^5 = 4181.95493): k = 2 for a force per
# (velocity x velocity), 3 for a force per (velocity x rate) or a moment per (velocity x
# velocity), 4 for a moment per (velocity x rate); added mass 3 + [moment] + [rate].
NPS_AUV2_SI = {
    "X_u|u|": -3.85e-3 * 500 * 28.09,      # -54.07325 N/(m/s)^2
    "X_vv": 5.3e-2 * 500 * 28.09,          # 744.385
    "Y_uv": -0.10 * 500 * 28.09,           # -1404.5
    "Y_ur": 0.03 * 500 * 148.877,          # 2233.155 N/((m/s)(rad/s))
    "Z_uq": -0.14 * 500 * 148.877,         # -10421.39
    "K_up": -1.1e-2 * 500 * 789.0481,      # -4339.76455 N m/((m/s)(rad/s))
    "M_uw": 0.10 * 500 * 148.877,          # 7443.85 N m/(m/s)^2
    "M_vv": -2.6e-2 * 500 * 148.877,       # -1935.401
    "M_uq": -6.8e-2 * 500 * 789.0481,      # -26827.6354
    "N_ur": -1.6e-2 * 500 * 789.0481,      # -6312.3848
    "X_udot": -7.6e-3 * 500 * 148.877,     # -565.7326 kg
    "K_pdot": -1.0e-3 * 500 * 4181.95493,  # -2090.977 kg m^2
    "Y_rdot": 1.2e-3 * 500 * 789.0481,     # 473.42886 kg m
    "Z_qdot": -6.8e-3 * 500 * 789.0481,    # -2682.76354 kg m
}


@pytest.mark.parametrize("name, value", NPS_AUV2_SI.items())
def test_nps_auv2_dimensional_values_by_hand(name, value):
    v = load_vehicle("nps-auv2")
    got = v.added_mass.get(name, v.damping.get(name))
    assert got == pytest.approx(value, rel=1e-12), name
    assert raw("nps-auv2").value(name) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("part", ["plant", "controller"])
def test_body_frame_dynamics_match_numpy(any_vehicle, part):
    vehicle, body, _, _ = derived(any_vehicle, part)
    reference = raw(any_vehicle)
    if part == "controller":
        reference = reference.subset(vehicle.controller.coefficients)
    ref = FossenNumpy(reference, cross_flow=body.cross_flow_points > 0)
    num = numeric(any_vehicle, part)
    for rng, eta, nu in states(1):
        m = num(eta, nu)
        tau = rng.normal(size=6) * np.diag(m["M"])
        nu_dot = np.linalg.solve(m["M"], tau - m["C"] @ nu - m["D"] @ nu - m["g"].ravel())
        expected = ref.nu_dot(eta, nu, tau)
        np.testing.assert_allclose(nu_dot, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
        np.testing.assert_allclose(m["M"], ref.M, rtol=1e-12, atol=1e-14 * np.abs(ref.M).max())
        np.testing.assert_allclose(m["g"].ravel(), ref.g(eta), rtol=1e-9, atol=1e-12 * reference.W)


def test_restoring_moments_with_every_centre_off_the_origin():
    # g(eta) of Fossen eq. 4.6 at hand-picked attitudes, from the rotated forces by hand:
    # the body-frame weight is W R^T e_z, the buoyancy -B R^T e_z; moments r x f.
    vehicle, body, _, _ = derived(str(DATA / "offset-rov.toml"), "plant")
    num = numeric(str(DATA / "offset-rov.toml"), "plant")
    W, B = vehicle.weight, vehicle.buoyancy
    xg, yg, zg = vehicle.r_g
    xb, yb, zb = vehicle.r_b
    # Level: forces along body z only; moments from the x and y offsets.
    g0 = num(np.zeros(6), np.zeros(6))["g"].ravel()
    expected = [0, 0, -(W - B), -(yg * W - yb * B), xg * W - xb * B, 0]
    np.testing.assert_allclose(g0, expected, rtol=1e-12, atol=1e-12)
    # Pitch 90 deg nose up (cos = 0, sin = 1): weight along body -x.
    g1 = num(np.r_[0, 0, 0, 0, np.pi / 2, 0], np.zeros(6))["g"].ravel()
    expected = [W - B, 0, 0, 0, zg * W - zb * B, -(yg * W - yb * B)]
    np.testing.assert_allclose(g1, expected, rtol=1e-9, atol=1e-9)
    # Roll 90 deg (cos = 0, sin = 1): weight along body +y.
    g2 = num(np.r_[0, 0, 0, np.pi / 2, 0, 0], np.zeros(6))["g"].ravel()
    expected = [0, -(W - B), 0, zg * W - zb * B, 0, -(xg * W - xb * B)]
    np.testing.assert_allclose(g2, expected, rtol=1e-9, atol=1e-9)


def test_earth_frame_matches_numpy(any_vehicle):
    _, _, _, _ = derived(any_vehicle, "plant")
    ref = FossenNumpy(raw(any_vehicle))
    num = numeric(any_vehicle, "plant")
    for _, eta, nu in states(2, 50):
        m = num(eta, nu)
        M_eta, H = ref.earth(eta, nu)
        np.testing.assert_allclose(m["M_eta"], M_eta, rtol=1e-9, atol=1e-9 * np.abs(M_eta).max())
        # J_dot by central differences in the reference: error ~ h^2.
        np.testing.assert_allclose(m["H"].ravel(), H, rtol=1e-6, atol=1e-6 * np.abs(H).max())


def test_regressor_columns_are_the_parameter_sensitivities(any_vehicle):
    # zeta[:, j] is the change of H per unit change of Theta_p[j], by the NumPy model of the
    # controller's coefficient set (H is affine in every derivative: the difference is exact).
    vehicle, body, _, reg = derived(any_vehicle, "controller")
    num = numeric(any_vehicle, "controller")
    base = raw(any_vehicle).subset(vehicle.controller.coefficients)
    for _, eta, nu in states(3, 10):
        zeta = num(eta, nu)["zeta"]
        for j, p in enumerate(reg.adapted):
            hi = _bumped(base, p.name, 1.0)
            fd = FossenNumpy(hi, cross_flow=False).earth(eta, nu)[1] - FossenNumpy(base, cross_flow=False).earth(
                eta, nu)[1]
            np.testing.assert_allclose(zeta[:, j], fd, rtol=1e-5, atol=1e-6 * (np.abs(fd).max() + 1e-12))


def _bumped(vehicle, name, delta):
    import copy

    out = copy.deepcopy(vehicle)
    if name.endswith("dot"):
        i, j = "XYZKMN".index(name[0]), "uvwpqr".index(name[2])
        out.M_A[i, j] -= delta
        if i != j:
            out.M_A[j, i] -= delta
    else:
        out.damping = [(r, m, v + delta if w == name else v, w) for r, m, v, w in out.damping]
    return out


def test_model_domain_is_documented():
    _, body, _, _ = derived("nps-auv2", "plant")
    assert "pi/2" in body.domain
    assert float(body.pitch_singularity) == pytest.approx(np.pi / 2)


def test_expressions_stay_structured():
    # A blind expansion of J^-T M J^-1 gives > 1e5 operations; the structured form is far smaller.
    import sympy as sp
    _, _, earth, reg = derived("nps-auv2", "controller")
    assert sum(sp.count_ops(e) for e in earth.M_eta) < 2e4
    assert sp.count_ops(reg.zeta) < 2e4
