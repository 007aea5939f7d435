"""Every auvrac exception survives pickling, so an error raised in a worker (a campaign's
pool, a Dask worker, the study's and the verifier's processes) reaches the user as itself:
its class, its message, its fields and its exit status, never as an internal error."""

from __future__ import annotations

import concurrent.futures
import inspect
import multiprocessing
import pickle

import pytest

import auvrac.core.errors as errors
from auvrac.app.cli import Terminated
from auvrac.derive.to_casadi import UnsupportedExpressionError


def _subclasses(cls: type) -> list[type]:
    found = []
    for sub in cls.__subclasses__():
        found += [sub, *_subclasses(sub)]
    return found


ALL = sorted({errors.AuvracError, *_subclasses(errors.AuvracError)}, key=lambda c: c.__qualname__)


def _instance(cls: type) -> Exception:
    """An instance built the way the code builds one, whatever the constructor's signature."""
    names = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    if names[:4] == ["path", "key", "problem", "fix"]:
        return cls("/tmp/a-file.toml", "hydrodynamics.added_mass.X_udot", "must be <= 0, got 3.0", "use -3.0")
    return cls("the problem, with a comma, and 'quotes'", "the fix", file="/tmp/a-file.toml", key="a.key")


def _same(a: Exception, b: Exception) -> None:
    assert type(a) is type(b)
    assert str(a) == str(b)
    for field in ("problem", "fix", "file", "key", "exit_code"):
        assert getattr(a, field, None) == getattr(b, field, None), field


def test_the_tree_is_found():
    names = {c.__name__ for c in ALL}
    assert {"VehicleFileError", "ScenarioError", "CampaignError", "DiskFullError", "ClusterError",
            "OutputLockedError", "ForeignCodeError", "RunFailedError", "UserCodeError"} <= names


@pytest.mark.parametrize("cls", ALL, ids=lambda c: c.__name__)
def test_every_error_round_trips_through_pickle(cls):
    error = _instance(cls)
    for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
        _same(error, pickle.loads(pickle.dumps(error, protocol)))


def test_errors_outside_the_tree_round_trip_too():
    for error in (UnsupportedExpressionError("Piecewise is not supported"), Terminated()):
        again = pickle.loads(pickle.dumps(error))
        assert type(again) is type(error) and str(again) == str(error)


def _raise(cls_name: str) -> None:
    cls = getattr(errors, cls_name)
    raise _instance(cls)


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_raised_in_a_pool_worker_the_error_arrives_as_itself(method):
    context = multiprocessing.get_context(method)
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        for cls in ALL:
            with pytest.raises(cls) as caught:
                pool.submit(_raise, cls.__name__).result(timeout=60)
            _same(caught.value, _instance(cls))


@pytest.mark.slow
def test_raised_in_a_dask_worker_the_error_arrives_as_itself():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        for cls in ALL:
            with pytest.raises(cls) as caught:
                client.submit(_raise, cls.__name__, pure=False).result(timeout=60)
            _same(caught.value, _instance(cls))
