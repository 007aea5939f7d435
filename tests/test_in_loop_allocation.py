"""The thrust allocation inside the generated right-hand side (derive/active_set.py).

Three references, each independent of the active-set code under test:

- SciPy's bounded-variable least squares on the same problem (1) (exact, a finite active-set
  method of its own): the generated solution must match it to the solve's rounding, 1e-7 in
  scaled units (forces / largest limit);
- the runtime's exact two-stage allocation (closest attainable force, then least effort;
  runtime/allocation.py): problem (1) weighs the effort by EPS = 1e-6 instead of
  lexicographically, so the two differ by O(EPS) times the layout's conditioning; measured on
  bluerov2-heavy at most 2.5e-5 of the largest limit, asserted at 1e-4;
- hand-computed cases (one thruster per axis, an attainable command met exactly).
"""

from __future__ import annotations

import functools
import tomllib

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from auvrac.core.errors import ScenarioError
from auvrac.core.vehicle import load_vehicle
from auvrac.derive.active_set import EPS, allocate, kkt_residual, passes_for, passes_taken
from auvrac.derive.functions import _bvls_allocation
from auvrac.runtime.allocation import Allocator
from auvrac.runtime.closed_loop import allocator_for, build_closed_loop
from auvrac.runtime.scenario import load_scenario, parse_scenario
from auvrac.runtime.simulate import simulate

BLUEROV = allocator_for(load_vehicle("bluerov2-heavy"))


def _function(m: int) -> ca.Function:
    Bs, t = ca.SX.sym("Bs", 6, m), ca.SX.sym("t", 6)
    lo, hi = ca.SX.sym("lo", m), ca.SX.sym("hi", m)
    f = allocate(Bs, t, lo, hi, passes_for(m))
    return ca.Function("allocate", [Bs, t, lo, hi], [f, kkt_residual(Bs, t, lo, hi, f)])


ALLOCATE_8 = _function(8)


@functools.cache
def _passes(m: int, counting: int = 40) -> ca.Function:
    """The passes a command's solution takes, counted with far more passes than are generated (built when
    first used, not at collection)."""
    Bs, t = ca.SX.sym("Bs", 6, m), ca.SX.sym("t", 6)
    lo, hi = ca.SX.sym("lo", m), ca.SX.sym("hi", m)
    return ca.Function("passes", [Bs, t, lo, hi], [passes_taken(Bs, t, lo, hi, counting)])


commands = st.tuples(st.lists(st.floats(-1, 1), min_size=6, max_size=6), st.floats(-2, 1.5)).map(
    lambda a: np.array(a[0]) * 10 ** a[1])


@settings(max_examples=300, deadline=None)
@given(commands)
@example(np.array([2.5, 0.0, 10.0, 0.0, -10.0, 0.0]))
def test_active_set_solves_problem_1_like_bvls(t_s):
    # Within the limits always. A command whose solution takes at most the generated passes is solved
    # as BVLS solves it, with a residual that says so; one that takes more (found by this test:
    # t_s = [2.5, 0, 10, 0, -10, 0] needs 16 of 12) is reported by its residual, which the run sees.
    A = BLUEROV
    f, residual = (np.array(v).ravel() for v in ALLOCATE_8(A.Bs, t_s, A.lo_s, A.hi_s))
    assert np.all(f >= A.lo_s) and np.all(f <= A.hi_s)
    if int(_passes(8)(A.Bs, t_s, A.lo_s, A.hi_s)) <= passes_for(8):
        np.testing.assert_allclose(f, _bvls_allocation(A.Bs, t_s, A.lo_s, A.hi_s), atol=1e-7)
        assert residual[0] <= 1e-9                                      # converged in its passes
    else:
        assert residual[0] > 1e-9                                       # and the residual shows it


@settings(max_examples=300, deadline=None)
@given(commands)
def test_in_loop_allocation_agrees_with_the_exact_two_stage_allocation(t_s):
    A = BLUEROV
    assume(int(_passes(8)(A.Bs, t_s, A.lo_s, A.hi_s)) <= passes_for(8))   # the others: the test above
    f = np.array(ALLOCATE_8(A.Bs, t_s, A.lo_s, A.hi_s)[0]).ravel() * A.scale
    exact = A(t_s * A.capacity)
    assert np.abs(f - exact.force).max() <= 1e-4 * A.scale.max()
    if exact.attainable:                                                # met, to O(EPS) of the capacity
        assert np.abs(A.B @ f - t_s * A.capacity).max() <= 10 * EPS * A.capacity.max()


def test_one_thruster_per_axis_is_a_clip():
    # B = diag(2, 1, 1, 1, 1, 1): problem (1) decouples; by hand f_j = clip(t_j / B_jj) up to EPS
    B = np.diag([2.0, 1, 1, 1, 1, 1])
    A = Allocator(B, np.full(6, 10.0), np.full(6, 5.0))
    f6 = _function(6)
    tau = np.array([30.0, -3.0, 12.0, -8.0, 0.0, 4.0])
    f = np.array(f6(A.Bs, tau / A.capacity, A.lo_s, A.hi_s)[0]).ravel() * A.scale
    np.testing.assert_allclose(f, [10.0, -3.0, 10.0, -5.0, 0.0, 4.0], rtol=1e-5)


@pytest.fixture(scope="module")
def bluerov2_run(ensured_module):
    scenario = ensured_module(load_scenario("bluerov2-saturated")).replace_run(duration=15.0)
    return simulate(scenario)


pytestmark = pytest.mark.xdist_group("compiled-loops")


@pytest.mark.slow
def test_the_run_allocates_as_the_exact_allocator_does(bluerov2_run):
    r = bluerov2_run
    assert r.metadata["actuators"]["allocation"] == "in-loop"
    assert r.metadata["actuators"]["max_residual"] <= 1e-9
    A = BLUEROV
    exact = [A(r["tau_cmd"][:, k]) for k in range(r.t.size)]
    force = np.array([a.force for a in exact]).T
    assert np.abs(r["command"] - force).max() <= 1e-4 * A.scale.max()
    attainable = np.array([a.attainable for a in exact])
    assert 0.2 < 1 - attainable.mean() < 1                              # the run saturates, not always
    # the indicator agrees with the exact allocation but within SATURATION_MISS of the boundary
    miss = np.array([np.abs((A.B @ a.force - tau) / A.capacity).max()
                     for a, tau in zip(exact, r["tau_cmd"].T, strict=True)])
    clear = (miss < 1e-5) | (miss > 1e-3)
    np.testing.assert_array_equal(r["attainable"][clear] == 1, attainable[clear])


@pytest.mark.slow
def test_held_allocation_is_still_available(ensured_module):
    scenario = ensured_module(load_scenario("bluerov2-saturated")).replace_run(duration=2.0)
    loop = build_closed_loop(scenario)
    loop.hold()
    r = simulate(scenario, closed_loop=loop)
    assert r.success and r.metadata["actuators"]["allocation"] == "held"
    # the command held over each output interval is the exact allocation of the law's command there
    A = BLUEROV
    for k in (0, 10, 39):
        np.testing.assert_allclose(r["command"][:, k], A(r["tau_cmd"][:, k]).force, atol=1e-9)


def _scenario_text(extra: str, actuators: str = "true") -> dict:
    text = open(load_scenario("bluerov2-saturated").path).read()
    return tomllib.loads(text.replace("actuators = true", f"actuators = {actuators}\n{extra}"))


def test_allocation_key_is_checked():
    with pytest.raises(ScenarioError, match=r"plant\.allocation.*in-loop"):
        parse_scenario(_scenario_text('allocation = "sometimes"'))
    with pytest.raises(ScenarioError, match=r"plant\.allocation.*no actuators"):
        parse_scenario(_scenario_text('allocation = "held"', actuators="false"))
    assert parse_scenario(_scenario_text('allocation = "held"')).allocation == "held"
    assert parse_scenario(_scenario_text("")).allocation == "in-loop"


def test_per_axis_clip_deadband_and_flags_by_hand():
    import sympy as sp

    from auvrac.derive.actuators import in_loop_allocation

    tau = sp.Matrix(sp.symbols("t0:6", real=True))
    a = in_loop_allocation(sp.eye(6), tau, sp.Matrix([10] * 6), sp.Matrix([5] * 6), sp.Matrix([1] * 6),
                           per_axis=True)
    f = sp.lambdify(list(tau), [a.command, a.saturation, a.saturated])
    command, saturation, saturated = f(0.5, -3.0, 12.0, -8.0, 0.0, 10.0)
    # 0.5 is inside the 1 N deadband; 12 and -8 are clipped to 10 and -5; 10 sits at its limit
    np.testing.assert_allclose(np.ravel(command), [0.0, -3.0, 10.0, -5.0, 0.0, 10.0])
    np.testing.assert_array_equal(np.ravel(saturated), [0, 0, 1, 1, 0, 1])
    assert saturation == 1
    assert f(0.5, -3.0, 9.0, -4.0, 0.0, 10.0)[1] == 0            # at a limit is still attainable


@pytest.mark.slow
def test_jacF_and_the_outputs_agree_with_the_allocation_inlined(bluerov2_run):
    # derive/spec_to_casadi.py: the compiled jacF is the chain rule through the allocation, and the
    # outputs call one shared allocation. References: CasADi's jacobian of the inlined right-hand side
    # (the serialized SX function), and the outputs with the allocation inlined, at the run's states,
    # saturated and not.
    from auvrac.derive.closed_loop import closed_loop_bundle
    from auvrac.derive.spec_to_casadi import casadi_function
    from auvrac.runtime.simulate import _segment_matrix

    r = bluerov2_run
    loop = build_closed_loop(load_scenario("bluerov2-saturated"))
    dae = loop.bundle._serialized(f"{loop.bundle.manifest['metadata']['prefix']}_dae")
    assert dae.is_a("SXFunction")
    t, x, z, p, u = (dae.sx_in(i) for i in range(5))
    reference = ca.Function("reference", [t, x, z, p, u], [ca.jacobian(dae(t, x, z, p, u)[0], x)])
    jacF = ca.external("jacF", str(loop.bundle.library))
    outputs = loop.bundle.function("outputs")
    spec = next(s for s in closed_loop_bundle(loop.vehicle, "theorem2", actuated=True).functions
                if s.name.endswith("_outputs"))
    inlined = casadi_function(spec)
    S, u = _segment_matrix(loop, r.t, r.t.size), np.zeros(loop.bundle.layout("u").size)
    saturated = np.flatnonzero(r["attainable"] == 0)
    free = np.flatnonzero(r["attainable"] == 1)
    assert saturated.size and free.size
    for k in (*saturated[:: max(1, saturated.size // 6)], *free[:: max(1, free.size // 6)]):
        args = [r.t[k], r.y[:, k], ca.DM(0, 1), np.r_[loop.p, S[:, k]], u]
        want, got = np.array(reference(*args)), np.array(jacF(*args)[0])
        assert np.abs(want).max() > 0
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        args = [r.t[k], r.y[:, k], loop.p, S[:, k], u, loop.p_true]
        for a, b in zip(outputs(*args), inlined(*args), strict=True):
            np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-12)
