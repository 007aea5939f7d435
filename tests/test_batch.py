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


def _fig_with_title(title):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.suptitle(title)
    return fig


def test_figures_drawn_on_workers_are_the_figures_drawn_here(tmp_path):
    from auvrac.runtime.plots import save_figures

    jobs = {tmp_path / k / f"{t}.png": (_fig_with_title, (t,)) for k in ("one", "two") for t in ("a", "b", "c")}
    here = save_figures({p.with_name("here-" + p.name): job for p, job in jobs.items()}, workers=1)
    pooled = save_figures(jobs, workers=2)
    assert pooled == list(jobs)
    for a, b in zip(here, pooled, strict=True):
        assert a.read_bytes() == b.read_bytes() and b.stat().st_size > 5_000
