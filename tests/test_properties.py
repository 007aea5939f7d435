"""Property-based tests (hypothesis): properties that hold over a whole domain, with shrunk counterexamples.

- the model's structural identities at any attitude inside the domain
  (|theta| <= 80 deg), any speed and any parameter values within +-50 %;
- the thrust allocation as a projection: within the limits, exact where the
  command is attainable, idempotent, and no farther from the command (in its
  capacity-scaled norm) than any other feasible force;
- the strict readers: any unknown key, anywhere in a vehicle or scenario
  file, and any value of the wrong type is refused with the dotted key named.

Example counts come from the hypothesis profile: ``ci`` (the default, set in
tests/conftest.py) or ``thorough`` (``HYPOTHESIS_PROFILE=thorough``).
"""

import copy
import functools
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from auvrac.core.errors import ScenarioError, VehicleFileError
from auvrac.core.vehicle import load_vehicle, parse_vehicle, vehicle_path
from auvrac.derive.checks import NumericModel
from auvrac.runtime.closed_loop import allocator_for
from auvrac.runtime.scenario import parse_scenario, scenario_path

from conftest import VEHICLES, derived, numeric

finite = {"allow_nan": False, "allow_infinity": False}
angle = st.floats(-np.pi, np.pi, **finite)
pitch = st.floats(-np.deg2rad(80.0), np.deg2rad(80.0), **finite)
position = st.floats(-50.0, 50.0, **finite)
linear = st.floats(-3.0, 3.0, **finite)
angular = st.floats(-1.0, 1.0, **finite)


@st.composite
def states(draw):
    """(eta, nu) inside the model's domain, m, rad, m/s, rad/s."""
    eta = np.array([draw(position), draw(position), draw(position), draw(angle), draw(pitch), draw(angle)])
    nu = np.array([draw(linear), draw(linear), draw(linear), draw(angular), draw(angular), draw(angular)])
    return eta, nu


def _rel(residual, *terms):
    return float(np.abs(residual).max() / (max(float(np.abs(t).max()) for t in terms) + 1e-300))


@pytest.mark.parametrize("name", VEHICLES)
@given(state=states(), factors=st.lists(st.floats(0.5, 1.5, **finite), min_size=64, max_size=64),
       s=st.lists(st.floats(-1.0, 1.0, **finite), min_size=6, max_size=6))
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_earth_frame_identities_hold_over_the_domain(name, state, factors, s):
    """M_eta = M_eta^T > 0, s^T (M_eta_dot - 2 C_eta) s = 0 (Fossen eq. 7.206), and the frames agree."""
    eta, nu = state
    num = _with_M_eta_dot(name)
    params = num.nominal * np.asarray(factors[:num.nominal.size])
    m = num(eta, nu, params)
    assert _rel(m["M_eta"] - m["M_eta"].T, m["M_eta"]) < 1e-12
    assert np.linalg.eigvalsh(m["M_eta"]).min() > 0
    s = np.asarray(s)
    a, b = s @ m["M_eta_dot"] @ s, 2 * s @ m["C_eta"] @ s
    # relative to the size of the terms (a and b may both vanish, e.g. at rest)
    assert abs(a - b) <= 1e-10 * (s @ s) * (np.abs(m["M_eta_dot"]).max() + 2 * np.abs(m["C_eta"]).max()) + 1e-300
    np.testing.assert_allclose(m["J"] @ m["J_inv"], np.eye(6), atol=1e-12)
    # the earth-frame model predicts the same acceleration as J nu_dot + J_dot nu
    tau = np.diag(m["M"]) * 0.3
    nu_dot = np.linalg.solve(m["M"], tau - m["C"] @ nu - m["D"] @ nu - m["g"].ravel())
    eta_dot = m["J"] @ nu
    rhs = m["J_inv"].T @ tau - m["C_eta"] @ eta_dot - m["D_eta"] @ eta_dot - m["g_eta"].ravel()
    body = m["J"] @ nu_dot + m["J_dot"] @ nu
    assert _rel(np.linalg.solve(m["M_eta"], rhs) - body, m["J"] @ nu_dot, m["J_dot"] @ nu) < 1e-8


@functools.cache
def _with_M_eta_dot(name):
    """The plant's NumericModel with M_eta_dot (derived once per vehicle)."""
    return NumericModel(derived(name, "plant")[2], with_M_eta_dot=True)


@pytest.mark.parametrize("name", VEHICLES)
@given(state=states())
def test_regressor_split_holds_over_the_domain(name, state):
    """H = H0 + zeta Theta_p (paper eq. 6) at the nominal values."""
    num = numeric(name, "controller")
    eta, nu = state
    m = num(eta, nu)
    index = {p.name: i for i, p in enumerate(num.body.parameters)}
    theta = np.array([num.nominal[index[a]] for a in num.adapted])
    zt = m["zeta"] @ theta
    assert _rel(m["H"].ravel() - m["H0"].ravel() - zt, m["H0"], zt) < 1e-10


# ----------------------------------------------------------------------------- allocation

ALLOCATOR = allocator_for(load_vehicle("bluerov2-heavy"))
commands = st.lists(st.floats(-2.0, 2.0, **finite), min_size=6, max_size=6).map(
    lambda x: np.asarray(x) * ALLOCATOR.capacity)


@given(tau=commands)
def test_allocation_stays_within_the_limits_and_B_f_is_achieved(tau):
    a = ALLOCATOR(tau)
    assert np.all(a.force <= ALLOCATOR.hi + 1e-9) and np.all(a.force >= ALLOCATOR.lo - 1e-9)
    np.testing.assert_allclose(a.achieved, ALLOCATOR.B @ a.force, atol=1e-9 * ALLOCATOR.capacity.max())
    assert a.saturated.any() or a.attainable


@given(tau=commands)
def test_allocation_is_a_projection(tau):
    """Allocating the achieved force gives it back, and exactly where the command was attainable."""
    a = ALLOCATOR(tau)
    again = ALLOCATOR(a.achieved)
    np.testing.assert_allclose(again.achieved, a.achieved, atol=1e-6 * ALLOCATOR.capacity.max())
    if a.attainable:
        np.testing.assert_allclose(a.achieved, tau, atol=1e-9 * np.abs(tau).max() + 1e-12)


@given(tau=commands, other=st.lists(st.floats(0.0, 1.0, **finite), min_size=8, max_size=8))
def test_allocation_is_no_farther_than_any_feasible_force(tau, other):
    """The achieved force is the closest attainable one in the capacity-scaled 2-norm."""
    a = ALLOCATOR(tau)
    f = ALLOCATOR.lo + np.asarray(other[:ALLOCATOR.B.shape[1]]) * (ALLOCATOR.hi - ALLOCATOR.lo)
    distance = np.linalg.norm((a.achieved - tau) / ALLOCATOR.capacity)
    rival = np.linalg.norm((ALLOCATOR.B @ f - tau) / ALLOCATOR.capacity)
    assert distance <= rival + 1e-7


@given(tau=st.lists(st.floats(-0.05, 0.05, **finite), min_size=6, max_size=6))
def test_small_commands_are_attainable(tau):
    tau = np.asarray(tau) * ALLOCATOR.capacity
    a = ALLOCATOR(tau)
    assert a.attainable and not a.saturated.any()
    np.testing.assert_allclose(a.achieved, tau, atol=1e-9 * ALLOCATOR.capacity.max())


# ----------------------------------------------------------------------------- strict readers

def _document(path):
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def _tables(doc, prefix=""):
    """Every (dotted path, table) of a parsed TOML document, the top level included."""
    out = [(prefix, doc)]
    for key, value in doc.items():
        if isinstance(value, dict):
            out += _tables(value, f"{prefix}{key}.")
    return out


def _numbers(doc, prefix=""):
    out = []
    for key, value in doc.items():
        if isinstance(value, dict):
            out += _numbers(value, f"{prefix}{key}.")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out.append(f"{prefix}{key}")
    return out


def _set(doc, dotted, value):
    *head, last = dotted.split(".")
    for k in head:
        doc = doc[k]
    doc[last] = value


unknown_keys = st.from_regex(r"[a-z][a-z0-9_]{2,12}", fullmatch=True)
FILES = [("vehicle", str(vehicle_path(n)), parse_vehicle, VehicleFileError) for n in ("remus100", "bluerov2-heavy")] + [
    ("scenario", str(scenario_path(n)), parse_scenario, ScenarioError) for n in ("case2", "case2-saturated")]
SETTINGS = settings(suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("kind, path, parse, error", FILES, ids=[f[1].rsplit("/", 1)[-1] for f in FILES])
@SETTINGS
@given(data=st.data(), key=unknown_keys)
def test_any_unknown_key_is_refused_by_name(kind, path, parse, error, data, key):
    doc = _document(path)
    tables = [(p, t) for p, t in _tables(doc) if not _free_form(p)]
    where, table = data.draw(st.sampled_from(tables), label="table")
    assume(key not in table)
    bad = copy.deepcopy(doc)
    target = bad
    for k in [k for k in where.split(".") if k]:
        target = target[k]
    target[key] = 1.0
    with pytest.raises(error) as info:
        parse(bad, path)
    assert info.value.key == f"{where}{key}", str(info.value)


def _free_form(dotted: str) -> bool:
    """Tables whose keys are coefficient names (checked by the SNAME parser or against the vehicle)."""
    return dotted.rstrip(".").rsplit(".", 1)[-1] in {"added_mass", "damping", "unchecked", "coefficients", "scale"}


@pytest.mark.parametrize("kind, path, parse, error", FILES, ids=[f[1].rsplit("/", 1)[-1] for f in FILES])
@SETTINGS
@given(data=st.data(), junk=st.one_of(st.text(max_size=5), st.booleans(),
                                     st.lists(st.text(max_size=2), min_size=1, max_size=2)))
def test_any_number_of_the_wrong_type_is_refused_by_name(kind, path, parse, error, data, junk):
    doc = _document(path)
    where = data.draw(st.sampled_from(_numbers(doc)), label="key")
    bad = copy.deepcopy(doc)
    _set(bad, where, junk)
    with pytest.raises(error) as info:
        parse(bad, path)
    assert where.startswith(info.value.key) or info.value.key.startswith(where), (where, str(info.value))
