"""auvrac: robust adaptive motion control for underwater vehicles.

Stages, each importable alone and depending only on the one before it:

- :mod:`auvrac.derive` (SymPy): vehicle file -> symbolic 6-DOF model,
  controllers, Lyapunov obligations, CasADi -> C source.
- :mod:`auvrac.generated`: the committed C sources and manifests.
- :mod:`auvrac.runtime` (CasADi, NumPy): load compiled code, simulate.

The command line (:mod:`auvrac.app.cli`) and the facade below are the glue that
calls both stages::

    from auvrac import load_vehicle, load_scenario, derive_model, generate, simulate, verify, reproduce

The facade's functions are imported on first use, so ``import auvrac`` stays
light (no SymPy, no CasADi).
"""

__version__ = "0.2.0"

_FACADE = ("load_vehicle", "load_scenario", "derive_model", "generate", "simulate", "linearize", "verify",
           "reproduce", "run_campaign", "export")
__all__ = ["__version__", *_FACADE]


def __getattr__(name: str):
    if name in ("run_campaign",):
        from auvrac.app.campaign import run_campaign

        return run_campaign
    if name in ("export",):
        from auvrac.app.export import export

        return export
    if name in _FACADE:
        from auvrac.app import api

        return getattr(api, name)
    raise AttributeError(f"module 'auvrac' has no attribute {name!r}")
