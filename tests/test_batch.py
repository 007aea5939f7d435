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


def test_work_beside_the_workers_runs_here_while_they_run(tmp_path):
    # forked_map_beside: the items on forked workers, in order; beside() here, once, meanwhile (each
    # worker writes a file when it starts and waits for beside's file, so neither can go first alone)
    import os
    import time

    from auvrac.runtime.batch import forked_map_beside

    started, done = tmp_path / "started", tmp_path / "beside"

    def item(k: int) -> tuple[int, int]:
        (started / f"{k}").write_text("")
        for _ in range(500):
            if done.exists():
                return k * k, os.getpid()
            time.sleep(0.01)
        raise RuntimeError("beside() never ran while the workers worked")

    def beside() -> str:
        for _ in range(500):
            if len(list(started.iterdir())) >= 1:
                done.write_text("")
                return "written"
            time.sleep(0.01)
        raise RuntimeError("no worker started before beside() ran")

    started.mkdir()
    values, value = forked_map_beside(item, range(4), beside, workers=2)
    assert [v for v, _ in values] == [0, 1, 4, 9] and value == "written"
    assert os.getpid() not in {pid for _, pid in values}


def test_an_error_beside_the_workers_stops_them_and_is_raised():
    import pytest

    from auvrac.runtime.batch import forked_map_beside

    def beside():
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        forked_map_beside(lambda k: k, range(3), beside, workers=2)
    values, value = forked_map_beside(lambda k: -k, range(3), lambda: "one process", workers=1)
    assert values == [0, -1, -2] and value == "one process"
