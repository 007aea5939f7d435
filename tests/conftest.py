"""Shared fixtures: derived models are cached for the session."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest
from hypothesis import settings

from auvrac.core.vehicle import load_vehicle, shipped_vehicles
from auvrac.derive.checks import NumericModel
from auvrac.derive.model import body_model, earth_model
from auvrac.derive.regressor import regressor

VEHICLES = shipped_vehicles()

# Hypothesis example counts: "ci" keeps the suite inside its time budget; "thorough"
# (HYPOTHESIS_PROFILE=thorough) searches ten times as long. Seeded (derandomize) in CI so a
# failure reproduces; the thorough profile explores new examples on every run.
settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True)
settings.register_profile("thorough", max_examples=400, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@functools.cache
def derived(name: str, part: str):
    """(vehicle, body, earth, regressor or None) for a shipped vehicle."""
    vehicle = load_vehicle(name)
    body = body_model(vehicle, part)
    earth = earth_model(body)
    reg = regressor(earth, vehicle.controller.adapted) if part == "controller" else None
    return vehicle, body, earth, reg


@functools.cache
def numeric(name: str, part: str) -> NumericModel:
    _, _, earth, reg = derived(name, part)
    return NumericModel(earth, reg)


@pytest.fixture(params=VEHICLES)
def vehicle_name(request) -> str:
    return request.param


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory):
    """A fresh cache for the session's compiled libraries (AUVRAC_CACHE).

    Under pytest-xdist the workers of one session share it (the cache is made for
    concurrent use: bundles are written and compiled under a per-bundle lock), so a
    library is compiled once per session, not once per worker.
    """
    if os.environ.get("PYTEST_XDIST_WORKER"):
        path = tmp_path_factory.getbasetemp().parent / "auvrac-cache"
        path.mkdir(exist_ok=True)
    else:
        path = tmp_path_factory.mktemp("auvrac-cache")
    shared = os.environ.get("AUVRAC_TEST_CACHE")
    if shared:
        # Compiled libraries shared between sessions (named by their C source's hash, so reuse is
        # safe; sources stay per session): the fast tier between edits (README) and the mutation
        # harnesses compile unchanged code once.
        libraries = Path(shared).resolve() / "lib"       # (a relative path is the working folder's)
        libraries.mkdir(parents=True, exist_ok=True)
        try:
            (path / "lib").symlink_to(libraries, target_is_directory=True)
        except FileExistsError:                     # the other xdist worker made it
            pass
    old = os.environ.get("AUVRAC_CACHE")
    os.environ["AUVRAC_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("AUVRAC_CACHE", None)
    else:
        os.environ["AUVRAC_CACHE"] = old


@functools.cache
def model_spec(name: str):
    from auvrac.derive.model_functions import model_bundle

    return model_bundle(load_vehicle(name))


@functools.cache
def _loaded_model(name: str, cache: str):
    from auvrac.app.pipeline import ensure_model
    from auvrac.runtime.loader import load_model

    vehicle = load_vehicle(name)
    ensure_model(vehicle, cache=cache)
    return load_model(vehicle, cache=cache)


@pytest.fixture
def loaded_model(cache_dir):
    """Load (compiling once per session) the model bundle of a shipped vehicle."""
    return lambda name: _loaded_model(name, str(cache_dir))


DATA = Path(__file__).parent / "data"


@functools.cache
def _ensured_loop(vehicle_path: str, law: str, cache: str, actuated: bool = False, sea: bool = False) -> None:
    from auvrac.app.pipeline import ensure_closed_loop, ensure_model

    vehicle = load_vehicle(vehicle_path)
    ensure_model(vehicle, cache=cache, compile=False)       # as ensure_for: a run needs the model's sources only
    ensure_closed_loop(vehicle, law, cache=cache, actuated=actuated, sea=sea)


@pytest.fixture
def ensured(cache_dir):
    """Generate and compile (once per session) what a scenario needs."""
    def ensure(scenario):
        _ensured_loop(scenario.vehicle, scenario.controller.law, str(cache_dir), scenario.actuated,
                      scenario.sea is not None)
        return scenario
    return ensure


@pytest.fixture(scope="module")
def ensured_module(cache_dir):
    """Like :func:`ensured`, for module-scoped fixtures."""
    def ensure(scenario):
        _ensured_loop(scenario.vehicle, scenario.controller.law, str(cache_dir), scenario.actuated,
                      scenario.sea is not None)
        return scenario
    return ensure


#: Tests of the fast tier that took 6 s or more each, or that share a fixture that does
#: (`pytest -m "not slow" --durations=0`, 2026-12-22): they
#: compile a thruster loop or run a child process per case. They run in the full suite (`.ci/run`), not
#: between edits. Node ids, parametrizations included where only some cases are slow.
SLOW_BY_MEASUREMENT = (
    "test_regression.py::test_runs_agree_with_the_stored_references[bluerov2-sampled]",
    "test_regression.py::test_runs_agree_with_the_stored_references[bluerov2-saturated-aw]",
    "test_regression.py::test_runs_agree_with_the_stored_references[bluerov2-saturated]",
    "test_regression.py::test_runs_agree_with_the_stored_references[bluerov2-heading-wrap]",
    "test_regression.py::test_runs_agree_with_the_stored_references[case2-sampled]",
    "test_regression.py::test_runs_agree_with_the_stored_references[case2-saturated-aw]",
    "test_actuators.py::test_plant_outside_the_projection_box_is_refused",
    "test_faults.py::test_bad_inputs_exit_2_with_a_message",
    "test_faults.py::test_a_damaged_closed_loop_is_rebuilt_before_a_run",
    "test_faults.py::test_the_suggested_command_repairs_an_edited_source",
    "test_faults.py::test_ctrl_c_stops_the_run_keeps_what_was_computed_and_exits_130",
    "test_faults.py::test_force_always_rebuilds",
    "test_faults.py::test_two_scenarios_of_the_same_name_do_not_overwrite_each_other",
    "test_faults.py::test_output_paths_are_checked_before_any_work",
    "test_batch.py::test_workers_give_the_same_results_in_the_same_order",
    "test_codegen.py::test_compiled_equals_sympy_at_random_states[nps-auv2]",
    "test_faults_input.py::test_every_path_argument_too_long_or_with_nul_is_refused_shortened[100k-argv5]",
    # measured again after the sea and the guidance landed (2026-12-22, 666 tests in 122 s): each compiles
    # a loop of its own (the sea's, the guided torpedo's) or runs 100-360 s of it
    "test_regression.py::test_runs_agree_with_the_stored_references[bluerov2-waves]",
    "test_regression.py::test_runs_agree_with_the_stored_references[bluerov2-waves-pd]",
    "test_regression.py::test_runs_agree_with_the_stored_references[nps-auv2-los]",
    "test_regression.py::test_runs_agree_with_the_stored_references[nps-auv2-los-plain]",
    "test_waves.py::test_the_generated_code_carries_the_closed_form_sum",
    "test_waves.py::test_the_force_on_a_held_vehicle_is_morisons",
    "test_waves.py::test_the_fluid_force_is_what_moves_the_plant",
    "test_waves.py::test_a_long_record_gives_back_hs_and_tp[7]",
    "test_waves.py::test_a_long_record_gives_back_hs_and_tp[8]",
    "test_waves.py::test_a_long_record_gives_back_hs_and_tp[9]",
    # measured 2026-12-22 (662 tests in 92 s): the persistent-excitation runs compile two BlueROV2 loops of
    # their own for the module's fixture (7.5 s)
    "test_persistent_excitation.py::test_estimates_converge_to_the_plant_within_5_percent_when_it_is_in_the_span",
    "test_persistent_excitation.py::test_the_reference_excites_every_adapted_parameter",
    "test_persistent_excitation.py::test_unmodelled_dynamics_bias_the_estimates_but_not_all_of_them",
    "test_persistent_excitation.py::test_learning_shows_in_the_tracking",
)


def pytest_collection_modifyitems(config, items):
    """Mark the tests of :data:`SLOW_BY_MEASUREMENT` slow (a name that no longer matches is an error)."""
    ids = {item.nodeid.split("tests/", 1)[-1]: item for item in items}
    selected_files = {nodeid.split("::")[0] for nodeid in ids}
    for nodeid in SLOW_BY_MEASUREMENT:
        if nodeid in ids:
            ids[nodeid].add_marker(pytest.mark.slow)
        elif nodeid.split("::")[0] in selected_files and not config.getoption("-k") and \
                not config.getoption("markexpr"):
            raise pytest.UsageError(f"conftest.SLOW_BY_MEASUREMENT names {nodeid}, which is not collected: "
                                    "update the list")
