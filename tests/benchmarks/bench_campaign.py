"""Campaign machinery: overhead per run, speed-up with workers, Dask LocalCluster against the pool.

    .venv/bin/python tests/benchmarks/bench_campaign.py [N_CASE2 [N_CASE1]]

Case II (N_CASE2 = 200 runs: the whole of case2-montecarlo, by default) and Case I (N_CASE1 = 12 runs
of rho-sweep), without the
Lyapunov margin (a bare simulate() has none) and, for Case II, with it.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvrac.app.pipeline import ensure_for
from auvrac.core.vehicle import load_vehicle
from auvrac.runtime.campaign import run_campaign
from auvrac.runtime.campaign_file import apply_overrides, load_campaign
from auvrac.runtime.closed_loop import build_closed_loop
from auvrac.runtime.simulate import simulate


def _subset(name: str, n: int):
    c = load_campaign(name)
    c.values = {k: v[:n] for k, v in c.values.items()}
    return c


def _timed(fn, *args, **kwargs) -> float:
    t = time.perf_counter()
    fn(*args, **kwargs)
    return time.perf_counter() - t


def _bare(scenarios) -> None:
    for s in scenarios:
        simulate(s, closed_loop=build_closed_loop(s))


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    try:
        sizes = [int(a) for a in sys.argv[1:3]] + [200, 12][len(sys.argv[1:3]):]
        for name, n in (("case2-montecarlo", sizes[0]), ("rho-sweep", sizes[1])):
            c = _subset(name, n)
            ensure_for(load_vehicle(c.base.vehicle), c.base.controller.law)
            loop = build_closed_loop(c.base)
            scenarios = [apply_overrides(c.base, c.overrides(i)) for i in range(c.size)]
            simulate(scenarios[0], closed_loop=loop)
            bare = _timed(_bare, scenarios)
            one = _timed(run_campaign, c, tmp / f"{name}-1", workers=1, lyapunov=False)
            two = _timed(run_campaign, c, tmp / f"{name}-2", workers=2, lyapunov=False)
            print(f"{name}: {c.size} runs; bare simulate() {bare / c.size * 1e3:.1f} ms per run; campaign, 1 worker "
                  f"{one / c.size * 1e3:.1f} ms per run (overhead {100 * (one / bare - 1):.0f} %, pool start-up "
                  f"included); 2 workers {c.size / two:.1f} runs/s, speed-up {one / two:.2f}x")
            if name == "case2-montecarlo":
                lyap = _timed(run_campaign, c, tmp / f"{name}-lyap", workers=2)
                print(f"  with the along-run Lyapunov margin: {c.size / lyap:.1f} runs/s on 2 workers")
                import dask.config
                from distributed import Client, LocalCluster

                from auvrac.runtime.dask_settings import COMPUTE_BOUND

                for label, settings in (("Dask's defaults", {}), ("dask_settings.COMPUTE_BOUND", COMPUTE_BOUND)):
                    with dask.config.set(settings), LocalCluster(
                            n_workers=2, threads_per_worker=1, processes=True,
                            dashboard_address=None) as cluster, Client(cluster) as client:
                        run_campaign(_subset(name, 16), tmp / f"warm{label}", client=client, lyapunov=False)
                        on_dask = _timed(run_campaign, c, tmp / f"{name}-dask{label}", client=client,
                                         lyapunov=False)
                    print(f"  Dask LocalCluster, 2 workers, {label}: {c.size / on_dask:.1f} runs/s "
                          f"({100 * (on_dask / two - 1):+.0f} % against the local pool, whose time includes its "
                          "start-up)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
