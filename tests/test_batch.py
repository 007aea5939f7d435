"""runtime.batch.simulate_many: the same runs on worker processes as one after the other."""

import numpy as np

from auvrac.runtime.batch import simulate_many
from auvrac.runtime.scenario import load_scenario


def _final_depth_error(result):
    return float(result["e"][2, -1])


def test_workers_give_the_same_results_in_the_same_order(ensured, cache_dir):
    runs = {name: ensured(load_scenario(name)).replace_run(duration=4.0) for name in ("case2", "case1-rho1")}
    alone = simulate_many(runs, cache_dir, workers=1)
    pooled = simulate_many(runs, cache_dir, workers=2)
    assert list(pooled) == ["case2", "case1-rho1"]
    for name in runs:
        assert pooled[name].message == alone[name].message
        np.testing.assert_array_equal(pooled[name]["e"], alone[name]["e"])   # same code, same numbers
    reduced = simulate_many(runs, cache_dir, workers=2, reduce=_final_depth_error)
    assert reduced == {name: float(alone[name]["e"][2, -1]) for name in runs}
