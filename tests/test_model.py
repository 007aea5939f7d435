"""The derived SymPy model against an independent NumPy implementation of Fossen's formulas."""

import numpy as np
import pytest

from conftest import derived, numeric
from fossen_numpy import FossenNumpy

POINTS = 200


def states(seed, n=POINTS):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        eta = np.concatenate([rng.normal(0, 5, 3), rng.uniform(-1.3, 1.3, 3)])
        nu = np.concatenate([rng.normal(0, 1.5, 3), rng.normal(0, 0.4, 3)])
        yield rng, eta, nu


@pytest.mark.parametrize("part", ["plant", "controller"])
def test_body_frame_dynamics_match_numpy(vehicle_name, part):
    vehicle, body, _, _ = derived(vehicle_name, part)
    ref = FossenNumpy(vehicle, body.coefficients,
                      cross_flow=body.cross_flow_points > 0)
    num = numeric(vehicle_name, part)
    for rng, eta, nu in states(1):
        m = num(eta, nu)
        tau = rng.normal(size=6) * np.diag(m["M"])
        nu_dot = np.linalg.solve(m["M"], tau - m["C"] @ nu - m["D"] @ nu - m["g"].ravel())
        expected = ref.nu_dot(eta, nu, tau)
        np.testing.assert_allclose(nu_dot, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
        np.testing.assert_allclose(m["M"], ref.M, rtol=1e-12)
        np.testing.assert_allclose(m["g"].ravel(), ref.g(eta), rtol=1e-9, atol=1e-9 * vehicle.weight)


def test_earth_frame_matches_numpy(vehicle_name):
    vehicle, body, _, _ = derived(vehicle_name, "plant")
    ref = FossenNumpy(vehicle)
    num = numeric(vehicle_name, "plant")
    for _, eta, nu in states(2, 50):
        m = num(eta, nu)
        M_eta, H = ref.earth(eta, nu)
        np.testing.assert_allclose(m["M_eta"], M_eta, rtol=1e-9, atol=1e-9 * np.abs(M_eta).max())
        # J_dot by central differences in the reference: error ~ h^2.
        np.testing.assert_allclose(m["H"].ravel(), H, rtol=1e-6, atol=1e-6 * np.abs(H).max())


def test_regressor_columns_are_the_parameter_sensitivities(vehicle_name):
    # zeta[:, j] is the change of H per unit change of Theta_p[j], by the NumPy model.
    vehicle, body, _, reg = derived(vehicle_name, "controller")
    num = numeric(vehicle_name, "controller")
    for _, eta, nu in states(3, 10):
        zeta = num(eta, nu)["zeta"]
        for j, p in enumerate(reg.adapted):
            values = {**vehicle.added_mass, **vehicle.damping}
            lo, hi = dict(values), dict(values)
            lo[p.name] -= 1.0
            hi[p.name] += 1.0
            def H_of(vals, eta=eta, nu=nu):
                v2 = type(vehicle)(**{**vehicle.__dict__,
                                      "added_mass": {k: vals[k] for k in vehicle.added_mass},
                                      "damping": {k: vals[k] for k in vehicle.damping}})
                return FossenNumpy(v2, body.coefficients, cross_flow=False).earth(eta, nu)[1]
            fd = (H_of(hi) - H_of(lo)) / 2.0
            np.testing.assert_allclose(zeta[:, j], fd, rtol=1e-5, atol=1e-6 * (np.abs(fd).max() + 1e-12))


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
