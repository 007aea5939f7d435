"""Irregular waves: Airy kinematics against the closed form, the spectra against wavespectra,
the sea's Hs and Tp from a long elevation record, and the force on a held vehicle by hand."""

import math

import numpy as np
import pytest
import sympy as sp

from auvrac.derive.waves import SeaSymbols, wave_field
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.sea_state import Sea, components, elevation_statistics, spectrum, wave_numbers

G = 9.81


def _one(a, w, k, beta, eps, h):
    col = lambda v: sp.Matrix([sp.Float(v)])  # noqa: E731
    return SeaSymbols(col(a), col(w), col(k), col(k * math.cos(beta)), col(k * math.sin(beta)), col(eps),
                      sp.Float(h))


def _airy(a, w, k, beta, eps, h, t, x, y, z):
    """Airy's closed form (Faltinsen 1990 table 2.1), NED with z down: velocity and its time derivative."""
    theta = w * t - k * (x * math.cos(beta) + y * math.sin(beta)) + eps
    if math.isinf(h):
        horizontal, vertical = math.exp(-k * z), math.exp(-k * z)
    else:
        horizontal, vertical = math.cosh(k * (h - z)) / math.sinh(k * h), math.sinh(k * (h - z)) / math.sinh(k * h)
    uh, wd = a * w * horizontal * math.cos(theta), a * w * vertical * math.sin(theta)
    duh, dwd = -a * w**2 * horizontal * math.sin(theta), a * w**2 * vertical * math.cos(theta)
    v = np.array([uh * math.cos(beta), uh * math.sin(beta), wd])
    v_t = np.array([duh * math.cos(beta), duh * math.sin(beta), dwd])
    return v, v_t, a * math.cos(theta)


@pytest.mark.parametrize("h", [12.0, 40.0, math.inf])
def test_one_component_is_airys_closed_form_at_several_depths(h):
    a, w, beta, eps = 0.4, 0.9, 0.7, 1.1
    k = float(wave_numbers(np.array([w]), h, G)[0])
    assert w**2 == pytest.approx(G * k * (math.tanh(k * h) if math.isfinite(h) else 1.0), rel=1e-12)
    t, x, y = 3.3, 5.0, -2.0
    for z in (0.0, 1.0, 4.0, 10.0):
        field = wave_field(sp.Float(t), sp.Matrix([x, y, z]), _one(a, w, k, beta, eps, 1e6 if math.isinf(h) else h))
        v, v_t, zeta = _airy(a, w, k, beta, eps, h, t, x, y, z)
        np.testing.assert_allclose(np.array(field.velocity, dtype=float).ravel(), v, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.array(field.velocity_t, dtype=float).ravel(), v_t, rtol=1e-12, atol=1e-14)
        assert float(field.elevation) == pytest.approx(zeta, rel=1e-12)
        # the gradient, against central differences of the closed form
        grad = np.array(field.gradient, dtype=float)
        for j, step in enumerate(np.eye(3) * 1e-5):
            p_hi, p_lo = np.array([x, y, z]) + step, np.array([x, y, z]) - step
            fd = (_airy(a, w, k, beta, eps, h, t, *p_hi)[0] - _airy(a, w, k, beta, eps, h, t, *p_lo)[0]) / 2e-5
            np.testing.assert_allclose(grad[:, j], fd, rtol=1e-6, atol=1e-9)


def test_above_the_surface_the_field_is_held_at_its_surface_value():
    sea = _one(0.5, 1.0, 1.0 / G, 0.0, 0.0, 1e6)
    above = wave_field(sp.Float(0.2), sp.Matrix([0.0, 0.0, -0.5]), sea)
    at = wave_field(sp.Float(0.2), sp.Matrix([0.0, 0.0, 0.0]), sea)
    assert np.allclose(np.array(above.velocity, dtype=float), np.array(at.velocity, dtype=float), rtol=1e-14)
    assert np.all(np.array(above.gradient, dtype=float)[:, 2] == 0)


@pytest.mark.parametrize("kind, gamma", [("jonswap", 3.3), ("jonswap", 2.0), ("pierson-moskowitz", 1.0)])
def test_the_spectra_equal_wavespectras(kind, gamma):
    from wavespectra.construct.frequency import jonswap, pierson_moskowitz

    sea = Sea(kind, Hs=1.7, Tp=8.5, gamma=gamma)
    f = np.linspace(0.02, 1.5, 3000)
    ref = (jonswap(f, fp=1 / sea.Tp, gamma=gamma, hs=sea.Hs) if kind == "jonswap"
           else pierson_moskowitz(f, fp=1 / sea.Tp, hs=sea.Hs)).values / (2 * np.pi)   # m^2/Hz -> m^2 s/rad
    ours = spectrum(2 * np.pi * f, sea)
    alive = ref > 1e-12 * ref.max()                         # below, both underflow towards 0
    ratio = ours[alive] / ref[alive]
    assert np.ptp(ratio) / ratio.mean() < 1e-9              # the same shape
    m0 = np.trapezoid(ours, 2 * np.pi * f)
    assert 4 * np.sqrt(m0) == pytest.approx(sea.Hs, rel=0.01)   # DNV's A_gamma normalisation: Hs within 1 %


def test_components_follow_the_spreading_and_keep_the_bands_energy():
    sea = Sea("jonswap", Hs=2.0, Tp=7.0, direction=0.5, spreading=2.0, components=24, seed=3)
    c = components(sea, G)
    beta = np.arctan2(c["ky"], c["kx"])
    assert np.all(np.abs(beta - 0.5) < np.pi / 2)
    assert np.all(np.abs(np.hypot(c["kx"], c["ky"]) - c["k"]) < 1e-12)
    wp = 2 * np.pi / sea.Tp
    band = np.linspace(0.6 * wp, 3.0 * wp, 200001)
    assert np.sum(c["amplitude"] ** 2 / 2) == pytest.approx(np.trapezoid(spectrum(band, sea), band), rel=1e-6)
    long_crested = components(Sea("jonswap", Hs=2.0, Tp=7.0, direction=0.5, seed=3), G)
    assert np.allclose(np.arctan2(long_crested["ky"], long_crested["kx"]), 0.5)


@pytest.fixture(scope="module")
def sea_loop(ensured_module):
    return build_closed_loop(ensured_module(load_scenario("bluerov2-waves")))


def _outputs(loop, t, eta, nu, wanted):
    f = loop.bundle.function("outputs")
    s = loop.segment_vector(0.0, 0.0, 0.0, eta)
    x = loop.x0.copy()
    layout = loop.bundle.layout("x")
    x[layout.slice("eta")], x[layout.slice("nu")], x[layout.slice("filter")] = eta, nu, eta
    out = f(t=t, x=x, p=loop.p, s=s, u=np.zeros(loop.bundle.layout("u").size), p_true=loop.p_true)
    return {k: np.asarray(out[k]).ravel() for k in wanted}


def _sea_components(loop):
    layout = loop.bundle.layout("p")
    return {k: loop.p[layout.slice(f"sea.{k}")] for k in ("amplitude", "omega", "k", "kx", "ky", "phase")}


def _airy_sum(c, h, t, position):
    """The closed form summed over the loop's components: velocity, its time derivative, elevation."""
    each = [_airy(c["amplitude"][i], c["omega"][i], c["k"][i], math.atan2(c["ky"][i], c["kx"][i]), c["phase"][i],
                  h, t, *position) for i in range(c["k"].size)]
    return tuple(sum(e[j] for e in each) for j in range(3))


def test_the_generated_code_carries_the_closed_form_sum(sea_loop):
    c = _sea_components(sea_loop)
    h = sea_loop.scenario.sea.depth
    for t, eta in ((0.0, [0.0, 0.0, 2.0, 0, 0, 0]), (17.3, [3.0, -4.0, 6.0, 0.1, -0.05, 1.2])):
        got = _outputs(sea_loop, t, np.array(eta, float), np.zeros(6), ("v_w", "elevation"))
        v, _, zeta = _airy_sum(c, h, t, eta[:3])
        np.testing.assert_allclose(got["v_w"], v, rtol=1e-10, atol=1e-12)
        assert got["elevation"][0] == pytest.approx(zeta, rel=1e-10, abs=1e-12)


def _morison_by_hand(vehicle, scale, R, v_fluid, a_fluid):
    """rho V (1 + C_a) a + drag(u) on a held vehicle, in body axes, from the vehicle file's numbers
    (times the scenario's scale factors: the plant's values)."""
    am = {n: v * scale.get(n, 1.0) for n, v in vehicle.added_mass.items()}
    d = {n: v * scale.get(n, 1.0) for n, v in vehicle.damping.items()}
    A = -np.array([am.get(n, 0.0) for n in ("X_udot", "Y_vdot", "Z_wdot")])
    m_d = vehicle.buoyancy / vehicle.gravity
    a_b, u_r = R.T @ a_fluid, -(R.T @ v_fluid)           # the vehicle's velocity relative to the water
    force = (m_d + A) * a_b
    for i, (lin, quad) in enumerate((("X_u", "X_u|u|"), ("Y_v", "Y_v|v|"), ("Z_w", "Z_w|w|"))):
        force[i] += d.get(lin, 0.0) * u_r[i] + d.get(quad, 0.0) * abs(u_r[i]) * u_r[i]
    moment = np.cross(np.array(vehicle.r_b), m_d * a_b) + np.cross(A * u_r, u_r)   # buoyancy arm, Munk moment
    return np.r_[force, moment]


def test_the_force_on_a_held_vehicle_is_morisons(sea_loop):
    vehicle = sea_loop.vehicle
    c = _sea_components(sea_loop)
    h = sea_loop.scenario.sea.depth
    for t, psi in ((4.0, 0.0), (11.7, 0.9)):
        eta = np.array([1.0, 2.0, 2.0, 0.0, 0.0, psi])
        v, a, _ = _airy_sum(c, h, t, eta[:3])
        R = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
        got = _outputs(sea_loop, t, eta, np.zeros(6), ("tau_fluid",))["tau_fluid"]
        expected = _morison_by_hand(vehicle, sea_loop.scenario.uncertainty.scale, R, v, a)
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


def test_the_fluid_force_is_what_moves_the_plant(sea_loop):
    # nu_dot in the sea minus nu_dot in calm water, at nu = 0: M^-1 tau_fluid (the law sees no waves)
    loop = sea_loop
    eta, t = np.array([0.5, -0.5, 2.0, 0.02, -0.03, 0.4]), 9.0
    layout = loop.bundle.layout("p")
    calm_p = loop.p.copy()
    calm_p[layout.slice("sea.amplitude")] = 0.0
    f = loop.bundle.function("diagnostics")
    x = loop.x0.copy()
    xl = loop.bundle.layout("x")
    x[xl.slice("eta")], x[xl.slice("filter")] = eta, eta
    s = loop.segment_vector(0.0, 0.0, 0.0, eta)
    u = np.zeros(loop.bundle.layout("u").size)
    nu_dot = [np.asarray(f(t=t, x=x, p=p, s=s, u=u, p_true=loop.p_true)["nu_dot"]).ravel() for p in (loop.p, calm_p)]
    tau_fluid = _outputs(loop, t, eta, np.zeros(6), ("tau_fluid",))["tau_fluid"]
    np.testing.assert_allclose(loop.M_plant @ (nu_dot[0] - nu_dot[1]), tau_fluid, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_a_long_record_gives_back_hs_and_tp(sea_loop, seed):
    from auvrac.runtime.evaluate import BatchEvaluator
    from auvrac.runtime.sea_state import sea_values

    loop = sea_loop
    sea = loop.scenario.sea
    sea = Sea(sea.spectrum, sea.Hs, sea.Tp, sea.gamma, sea.direction, sea.spreading, sea.components, seed,
              sea.depth)
    p = loop.p.copy()
    layout = loop.bundle.layout("p")
    for key, value in sea_values(sea, loop.vehicle.gravity, layout.block("sea.amplitude").shape[0]).items():
        p[layout.slice(key)] = value
    t = np.arange(0.0, 4 * 3600.0, 0.25)                   # four hours, the vehicle held at 2 m depth
    x = np.repeat(loop.x0[:, None], t.size, axis=1)
    xl = loop.bundle.layout("x")
    x[xl.slice("eta")] = np.array([0.0, 0.0, 2.0, 0, 0, 0])[:, None]
    s = np.repeat(loop.segment_vector(0.0, 0.0, 0.0, np.zeros(6))[:, None], t.size, axis=1)
    u = np.zeros((loop.bundle.layout("u").size, t.size))
    f = BatchEvaluator(loop.bundle.function("outputs"), t.size, {"p", "p_true"}, ["elevation"])
    zeta = np.asarray(f(t=t, x=x, p=p, s=s, u=u, p_true=loop.p_true)["elevation"]).ravel()
    stats = elevation_statistics(t, zeta)
    assert stats["Hs"] == pytest.approx(sea.Hs, rel=0.05)
    bin_width = (sea.band[1] - sea.band[0]) * 2 * np.pi / sea.Tp / sea.components
    assert abs(2 * np.pi / stats["Tp"] - 2 * np.pi / sea.Tp) <= bin_width
