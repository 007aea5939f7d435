"""`auvrac export --fmu`: the verified law and the vehicle as FMI 2.0 Functional Mock-up Units.

- :func:`export_law_fmu`: the exported C99 package (:mod:`auvrac.app.export`) wrapped as a
  Co-Simulation FMU (:mod:`~auvrac.app.fmu.law_fmu`): measurements and reference in, the
  command out, the gains and nominal model as tunable parameters, the estimates as local
  variables; one ``fmi2DoStep`` is one ``PREFIX_step``;
- :func:`export_plant_fmu`: the vehicle's forward dynamics as a Model Exchange FMU
  (:mod:`~auvrac.app.fmu.plant_fmu`), with its exact Jacobian;
- :func:`check_fmu`: whether an FMU is intact and still matches its vehicle file and law.

Both carry their provenance in ``resources/auvrac.json`` (:mod:`~auvrac.app.fmu.archive`).
The FMI headers come from fmpy (the ``fmu`` extra), which also checks the FMUs in the tests.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from auvrac import __version__
from auvrac.core.errors import BadInputError
from auvrac.core.exported import changed_vehicle_file, file_sha256

from .archive import build_fmu, guid_of, read_fmu
from .fmi2_c import fmi2_source
from .variables import model_description

__all__ = ["export_law_fmu", "export_plant_fmu", "check_fmu"]

_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


def _named_by_content(xml: str, c: str, others: list[str | bytes]) -> tuple[str, str, str]:
    """The GUID from the content, put into the description and the C."""
    guid = guid_of([xml, c, *others])
    return guid, xml.replace(_PLACEHOLDER, guid), c.replace(_PLACEHOLDER, guid)


def _package_numbers(folder: Path) -> dict:
    """The start values, read from the compiled package's ``PREFIX_params_default``."""
    import numpy as np

    from auvrac.runtime.controller import Controller

    ctl = Controller(folder)
    q = ctl.params
    return {"p": ctl.parameter_vector(), "tau_max": np.array(q.limits.tau_max[:]),
            "tau_rate_max": np.array(q.limits.tau_rate_max[:]), "theta_hat0": np.array(q.theta_hat0[:]),
            "alpha_hat0": float(q.alpha_hat0), "beta_hat0": float(q.beta_hat0), "update": int(q.update),
            "allocation": np.array(q.allocation[:]), "forward": np.array(q.forward[:]),
            "reverse": np.array(q.reverse[:])}


def export_law_fmu(vehicle: str | os.PathLike, law: str, out: str | os.PathLike, rate: float = 100.0,
                   scenario: str | os.PathLike | None = None, cache: str | os.PathLike | None = None,
                   overwrite: bool = False, update: str = "ab2", log: Callable[[str], None] | None = None) -> Path:
    """The law of ``vehicle`` as a Co-Simulation FMU ``out`` (FMI 2.0, linux64 binary and sources).

    Parameters
    ----------
    vehicle : str or path
    law : str
    out : path
        ``NAME.fmu``.
    rate : float
        Sampling rate, Hz: the default communication step is 1 / rate, and the rate the
        sampled-gain bound is checked at (as :func:`~auvrac.app.export.export_law`).
    scenario : str or path, optional
        Whose gains are the parameters' start values.
    cache : path, optional
    overwrite : bool
    update : str
        ``ab2`` or ``euler`` (the start value of the parameter ``update``).
    log : callable, optional

    Returns
    -------
    Path

    Raises
    ------
    BadInputError, OutputPathError, CompilerNotFoundError, BuildError
        As :func:`~auvrac.app.export.export_law`, and for a name not ending in .fmu or fmpy missing.
    """
    from auvrac.app.export import export_law
    from auvrac.core.exported import read_package
    from auvrac.core.layout import Layout

    from .archive import fmi_headers
    from .law_fmu import law_hooks, law_table

    fmi_headers()                                        # fmpy first: before any work
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "package"
        export_law(vehicle, law, folder, rate=rate, scenario=scenario, cache=cache, update=update, log=log)
        man = read_package(folder)
        numbers = _package_numbers(folder)
        sources = {f.name: f.read_bytes() for f in folder.iterdir() if f.suffix != ".so"}
    prefix = man["package"]
    table = law_table(Layout.from_json(man["layouts"]["p"]), numbers, len(man["law"]["adapted"]),
                      list(man["actuators"]["names"]))
    compiled = [f"{prefix}.c", f"{prefix}_casadi.c", f"{prefix}_params.c", "fmu_law.c"]
    c = fmi2_source(table, "CoSimulation", _PLACEHOLDER, *law_hooks(prefix))
    header = {"modelName": prefix, "guid": _PLACEHOLDER, "generationTool": f"auvrac {__version__}",
              "description": f"auvrac: {man['law']['name']} for {man['vehicle']}, sampled at {rate:g} Hz "
                             f"(scenario {man['scenario']}); one step is one {prefix}_step"}
    interface = ("CoSimulation", {"modelIdentifier": prefix, "canHandleVariableCommunicationStepSize": "true",
                                  "canGetAndSetFMUstate": "false", "canSerializeFMUstate": "false",
                                  "providesDirectionalDerivative": "false"})
    xml = model_description(table, header, interface, {"startTime": 0.0, "stepSize": 1.0 / rate}, compiled)
    guid, xml, c = _named_by_content(xml, c, list(sources.values()))
    provenance = {"kind": "law", "auvrac": __version__, "guid": guid, "vehicle": man["vehicle"],
                  "vehicle_file": man["vehicle_file"], "vehicle_file_sha256": man["vehicle_file_sha256"],
                  "law": man["law"]["name"], "scenario": man["scenario"], "rate_hz": rate, "package": prefix,
                  "code_sha256": man["code_sha256"]}
    return build_fmu(out, prefix, xml, {**sources, "fmu_law.c": c}, compiled, provenance, overwrite)


def export_plant_fmu(vehicle: str | os.PathLike, out: str | os.PathLike, cache: str | os.PathLike | None = None,
                     overwrite: bool = False, actuators: bool | None = None) -> Path:
    """The vehicle's plant as a Model Exchange FMU ``out`` (FMI 2.0, linux64 binary and sources).

    Parameters
    ----------
    vehicle : str or path
    out : path
        ``NAME.fmu``.
    cache : path, optional
    overwrite : bool
    actuators : bool, optional
        Actuator commands as the inputs, through the ``[actuators]`` limits, deadband and lag
        (default: when the vehicle has the block); False: the body force tau.

    Returns
    -------
    Path
    """
    from auvrac.app.pipeline import ensure_model
    from auvrac.core.bundle_names import c_name
    from auvrac.core.vehicle import load_vehicle
    from auvrac.runtime.loader import load_model

    from .archive import fmi_headers
    from .plant_fmu import plant_casadi, plant_hooks, plant_table

    fmi_headers()
    v = load_vehicle(vehicle)
    ensure_model(v, cache=cache, compile=False)
    model = load_model(v, cache, compiled=False)
    values = model.parameter_vector("p", v.nominal_values())
    if actuators and v.actuators is None:
        raise BadInputError(f"{v.name} has no [actuators] block, so its plant takes tau",
                            "export it without actuators, or add the block (docs/formats.md)")
    act = v.actuators if (actuators is None or actuators) else None
    name = f"{c_name(v.name)}_plant"
    with tempfile.TemporaryDirectory() as tmp:
        files, sz_w, sz_iw = plant_casadi(model.symbolic("forward_dynamics"), values.size, name, Path(tmp), act,
                                          v.actuator_matrix() if act is not None else None)
        sources = {f.name: f.read_bytes() for f in files}
    table = plant_table(model.layout("p"), values, act)
    includes, fields, hooks, defines = plant_hooks(name, sz_w, sz_iw, table)
    c = fmi2_source(table, "ModelExchange", _PLACEHOLDER, includes, fields, hooks, defines)
    compiled = [f"{name}_casadi.c", "fmu_plant.c"]
    header = {"modelName": name, "guid": _PLACEHOLDER, "generationTool": f"auvrac {__version__}",
              "description": f"auvrac: the plant of {v.name}, M nu_dot + C nu + D nu + g = tau, eta_dot = J nu"
                             + (f", tau = B f + tau_ext, {act.kind} actuators with their limits"
                                + (f" and a {act.time_constant:g} s lag" if act.time_constant else "")
                                if act is not None else " (no disturbance or current: add them to tau)"),
              "numberOfEventIndicators": "0"}
    interface = ("ModelExchange", {"modelIdentifier": name, "providesDirectionalDerivative": "true",
                                   "completedIntegratorStepNotNeeded": "true", "canGetAndSetFMUstate": "false",
                                   "canSerializeFMUstate": "false"})
    xml = model_description(table, header, interface, {"startTime": 0.0, "stopTime": 10.0}, compiled)
    guid, xml, c = _named_by_content(xml, c, list(sources.values()))
    provenance = {"kind": "plant", "auvrac": __version__, "guid": guid, "vehicle": v.name,
                  "vehicle_file": str(v.path), "vehicle_file_sha256": file_sha256(v.path),
                  "model_code_sha256": model.manifest["hash"], "actuators": act is not None}
    return build_fmu(out, name, xml, {**sources, "fmu_plant.c": c}, compiled, provenance, overwrite)


def check_fmu(path: str | os.PathLike) -> tuple[bool, list[str]]:
    """Whether an FMU of auvrac's is intact and matches today's vehicle file (and law).

    Parameters
    ----------
    path : path

    Returns
    -------
    (bool, list of str)
        True when it does; the reasons when it does not.

    Raises
    ------
    BadInputError
        For a file that is not an FMU of auvrac's.
    """
    from auvrac.core.errors import ForeignCodeError

    try:
        provenance, entries = read_fmu(path)
    except ForeignCodeError as exc:
        return False, [exc.problem]
    if provenance.get("kind") == "law":
        from auvrac.app.export import check_export

        with tempfile.TemporaryDirectory() as tmp:
            for name, data in entries.items():
                if name.startswith("sources/") and not name.startswith("sources/fmi2"):
                    (Path(tmp) / name.split("/", 1)[1]).write_bytes(data)
            return check_export(tmp)
    reasons = []
    changed = changed_vehicle_file(provenance.get("vehicle_file", ""), provenance.get("vehicle_file_sha256"))
    if changed:
        reasons.append(changed)
    else:
        from auvrac.core.vehicle import load_vehicle
        from auvrac.derive.generate import generate
        from auvrac.derive.model_functions import model_bundle

        if generate(model_bundle(load_vehicle(provenance["vehicle_file"]))).manifest["hash"] != \
                provenance.get("model_code_sha256"):
            reasons.append("the vehicle's generated model differs from the FMU's (the model changed)")
    return not reasons, reasons
