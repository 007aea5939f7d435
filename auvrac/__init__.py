"""auvrac: robust adaptive motion control for underwater vehicles.

The floors of the package, bottom to top:

- :mod:`auvrac.core`: the contract both stages share (vehicle files, the laws'
  registry, layouts, names, errors);
- :mod:`auvrac.derive` (SymPy): vehicle file -> symbolic 6-DOF model,
  controllers, Lyapunov obligations, CasADi -> C source;
  :mod:`auvrac.generated`: the committed C sources and manifests;
  :mod:`auvrac.runtime` (CasADi, NumPy): load compiled code, simulate;
- :mod:`auvrac.app`: the command line and the glue that calls both stages.

The facade, imported on first use (``import auvrac`` loads neither SymPy nor CasADi)::

    import auvrac
    vehicle = auvrac.load_vehicle("nps-auv2")               # a Vehicle
    loop = auvrac.closed_loop("case2")                     # a ClosedLoop, compiled if stale
    result = auvrac.simulate(loop)                         # a Result
    again = auvrac.load_result("results/case2.nc")         # the Result a saved run holds
    cert = auvrac.verify("remark5")                        # a Certificate
    lin = auvrac.linearize(vehicle, [0, 0, 8, 0, 0, 0])    # a Linearization

Nouns: ``Vehicle``, ``Scenario``, ``ClosedLoop``, ``Result``, ``Certificate``,
``Linearization`` and the errors (``AuvracError`` and its subclasses). Verbs:
``load_vehicle``, ``load_scenario``, ``derive_model``, ``generate``,
``closed_loop``, ``simulate``, ``load_result``, ``linearize``, ``verify``, ``verify_as_printed``,
``reproduce``, ``run_campaign``, ``export``.
"""

__version__ = "0.3.0"

_ERRORS = ("AuvracError", "BadInputError", "VehicleFileError", "ScenarioError", "CampaignError", "UserCodeError",
           "ModelStructureError", "StaleCodeError", "ForeignCodeError", "CompilerNotFoundError", "BuildError",
           "OutputPathError", "RunFailedError")
#: Where each name of the facade lives (imported when first asked for).
_WHERE = {
    **{name: "auvrac.app.api" for name in ("load_vehicle", "load_scenario", "derive_model", "DerivedModel",
                                           "generate", "closed_loop", "simulate", "linearize", "Linearization",
                                           "verify", "verify_as_printed", "reproduce")},
    "run_campaign": "auvrac.app.campaign", "export": "auvrac.app.export",
    "load_result": "auvrac.runtime.result_files",
    "Vehicle": "auvrac.core.vehicle", "Scenario": "auvrac.runtime.scenario", "ClosedLoop": "auvrac.runtime.closed_loop",
    "Result": "auvrac.runtime.result", "Certificate": "auvrac.derive.certificate",
    **{name: "auvrac.core.errors" for name in _ERRORS},
}
__all__ = ["__version__", *_WHERE]


def __getattr__(name: str):
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'auvrac' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
