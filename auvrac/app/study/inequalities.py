"""The integrated Lyapunov inequalities along the shipped runs, and the size of alpha for nps-auv2."""

from __future__ import annotations

from auvrac.app.pipeline import ensure_scenario
from auvrac.runtime.scenario import load_scenario
from auvrac.runtime.simulate import simulate


def along_runs(cases, cache=None, results: dict | None = None) -> dict:
    """Integrated Lyapunov inequalities along runs, and alpha's size for nps-auv2.

    Parameters
    ----------
    cases : list of str
        scenario names
    cache : path, optional
        cache of compiled libraries
    results : dict of str to Result, optional
        runs to reuse instead of simulating again
    """
    from auvrac.runtime.closed_loop import build_closed_loop
    from auvrac.runtime.lyapunov import inertia_mismatch, integrated_inequality

    out = {"runs": {}}
    for name in cases:
        sc = load_scenario(name)
        ensure_scenario(sc, cache=cache)
        r = results[name] if results and name in results else simulate(sc, cache=cache)
        check = integrated_inequality(r)
        out["runs"][name] = {"law": sc.controller.law, "holds": check["holds"], "smallest": check["smallest"],
                             "at_t": check["at_t"], "relative": check["relative"],
                             "alpha": r.metadata["alpha_true"]["alpha"], "beta": r.metadata["beta_true"]}
    loop = build_closed_loop(load_scenario("case2"), cache)
    out["inertia_mismatch"] = inertia_mismatch(
        loop.model, loop.model.parameter_vector("p_model", loop.vehicle.nominal_values()), "nps-auv2",
        loop.M0, steps=9)
    return out
