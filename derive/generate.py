"""Generation: a Bundle of SymPy function specs -> CasADi functions -> C source.

This stage returns text and data only; writing files and compiling are the
build stage's (:mod:`auvrac.runtime.build`). What it returns:

- the C source of every function plus ``jac_<name>`` / ``fwd1_<name>``
  where the spec asks for them (``casadi.external`` finds derivatives by
  those symbol names; CVODES fails with "Failed to create jacF" without the
  Jacobian);
- the same functions serialised by CasADi, for evaluation without a C
  compiler;
- a manifest: functions, inputs and outputs with shapes and units, parameter
  vector orders, the structure the code was generated from, versions, the
  compiler flags, and the content hash that names the files.

The C file holds several translation units (:data:`UNITS`), compiled at once:
a closed loop's right-hand side, its jacF (in two column blocks when it has
no allocation, derive/jacobian_blocks.py) and what is evaluated at output
times; a vehicle model's functions in two units of about equal size. Each unit
sits between ``#if defined(<its macro>)`` guards of the one file; the
manifest's ``units`` say how to compile and link them. An exported law
(``Bundle.single_file``) is one plain unit.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import casadi as ca
import sympy as sp

from auvrac import __version__

from .functions import Bundle
from .jacobian_blocks import BLOCKS, jacobian_blocks, wrapper_source
from .spec_to_casadi import casadi_function, integrator_jacobian, shared_function, translate
from .version import GENERATOR_VERSION

__all__ = ["GENERATOR_VERSION", "COMPILER_FLAGS", "UNITS", "MANIFEST_FORMAT", "GeneratedCode",
           "casadi_function", "integrator_jacobian", "generate"]

#: Version of the manifest's layout, checked by the runtime.
MANIFEST_FORMAT = 3
#: Flags of every translation unit: no -march=native or -ffast-math (portable, exact IEEE).
COMPILER_FLAGS = ("-fPIC",)
#: The translation units, by role: (macro that selects it in the C file, its flags). A
#: bundle without jacF (an exported law) is one unit without guards. What the integrator calls
#: (the right-hand side; jacF) and what is evaluated once per output time (outputs, diagnostics,
#: the Lyapunov function: ``FunctionSpec.at_outputs``) are separate units, compiled at once.
#: All at -Og, by measurement on 2026-12-22 (quiet machine, tests/benchmarks/bench_closed_loop.py
#: and gcc on the same C, user seconds): against -O1, the BlueROV2 thruster loop's jacF unit
#: compiles in 9.3 s against 13.4 s and its right-hand side in 3.2 s against 4.4 s; nps-auv2
#: Remark 5 in 3.0 s against 4.4 s; Case II's jacF costs 17.7 us a call against 19.8 us, its
#: right-hand side 4.6 against 4.3 us, its outputs at 2001 points 4.7 ms against 7.1 ms (-O0
#: there) and its whole simulate() 16.2 ms against 18.5 ms. -O0 compiles faster still but
#: costs 4x in jacF; -O2 compiled nps-auv2 Theorem 2 in 12.4 s for no faster run (2026-12-19).
#: jacF without an allocation is split by columns over "jacobian" and "jacobian1" (derive/jacobian_blocks.py).
#: A bundle without jacF (a vehicle's model) splits its functions over "functions" and "functions1".
UNITS = {"functions": ("AUVRAC_UNIT_FUNCTIONS", ("-Og",)), "functions1": ("AUVRAC_UNIT_FUNCTIONS1", ("-Og",)),
         "jacobian": ("AUVRAC_UNIT_JACOBIAN", ("-Og",)),
         "jacobian1": ("AUVRAC_UNIT_JACOBIAN1", ("-Og",)), "outputs": ("AUVRAC_UNIT_OUTPUTS", ("-Og",))}


@dataclass(frozen=True)
class GeneratedCode:
    """Generated artefacts of one bundle, in memory.

    Attributes
    ----------
    name : str
        Bundle name.
    hash : str
        SHA-256 over everything that defines the code; its first 16 hex
        digits name the files.
    c_source : str
    serialized : str
        JSON object: function name -> ``casadi.Function.serialize()``.
    manifest : dict
    """

    name: str
    hash: str
    c_source: str
    serialized: str
    manifest: dict

    @property
    def stem(self) -> str:
        """File stem ``{bundle}_{hash16}``."""
        return f"{self.name}_{self.hash[:16]}"


def _port_doc(port) -> dict:
    return {"name": port.name, "shape": list(port.shape), "unit": port.unit,
            "description": port.description}


def _join_units(units: list[dict], sources: list[str]) -> str:
    """One C file of the units' sources, each between the guards of its macro (none for one unit)."""
    if len(units) == 1:
        return sources[0]
    parts = ["/* Translation units of one file: compile it once per unit, with -D<macro> and the\n"
             "   unit's flags, and link the objects (the manifest's \"units\"). */\n"]
    for k, (unit, source) in enumerate(zip(units, sources, strict=True)):
        parts.append(f"{'#if' if k == 0 else '#elif'} defined({unit['define']})\n{source}")
    macros = ", ".join(f"-D{u['define']}" for u in units)
    parts.append(f"#else\n#error \"compile this file once per unit, with {macros} (see its manifest)\"\n#endif\n")
    return "".join(parts)


def _check_bundle(bundle: Bundle) -> None:
    for vector, table in bundle.parameter_vectors.items():
        names = [entry["name"] for entry in table]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"{bundle.name}: parameter vector {vector!r} names {duplicates} twice; "
                             "the runtime fills vectors by name, so every name must be unique")
    if sum(1 for spec in bundle.functions if spec.integrator_jacobian) > 1:
        raise ValueError(f"{bundle.name}: only one function per library can provide jacF")


def _balanced_roles(bundle: Bundle, functions: list) -> dict[str, str]:
    """Function name -> "functions" or "functions1": two units of about as many instructions each.

    The largest first, each to the unit with fewer so far (derivatives count twice).
    """
    load = {"functions": 0, "functions1": 0}
    roles = {}
    weight = {spec.name: f.n_instructions() * (1 + spec.jacobian + spec.forward)
              for spec, f in zip(bundle.functions, functions, strict=True)}
    for name in sorted(weight, key=lambda n: -weight[n]):
        role = min(load, key=lambda r: (load[r], r))
        roles[name], load[role] = role, load[role] + weight[name]
    return roles


def _code(bundle: Bundle, functions: list, translated: list) -> tuple[str, list, list]:
    """(C source, units, manifest entries) of the bundle's CasADi functions and their derivatives."""
    # jacF, CVODES's Jacobian, is about half of a closed loop's code: its own unit, compiled beside the rest
    has_jacF = any(spec.integrator_jacobian for spec in bundle.functions)
    split = not bundle.single_file and (len(bundle.functions) > 1 or has_jacF)
    # without jacF (a vehicle's model), the functions are shared between two units
    home = _balanced_roles(bundle, functions) if split and not has_jacF else {}
    generators = {"functions": ca.CodeGenerator(f"{bundle.name}.c", {"with_header": False})}
    if split and not home:
        # their own names: the generator prefixes the symbols it exports with them
        generators["jacobian"] = ca.CodeGenerator(f"{bundle.name}_jacobian.c", {"with_header": False})
        if any(spec.at_outputs for spec in bundle.functions):
            generators["outputs"] = ca.CodeGenerator(f"{bundle.name}_outputs.c", {"with_header": False})
    members: dict[str, list[str]] = {role: [] for role in generators}
    appended: dict[str, str] = {}

    def add(role: str, f: ca.Function) -> None:
        if role not in generators:
            generators[role] = ca.CodeGenerator(f"{bundle.name}_{role}.c", {"with_header": False})
            members[role] = []
        generators[role].add(f)
        members[role].append(f.name())

    entries = []
    for spec, f, tr in zip(bundle.functions, functions, translated, strict=True):
        role = "outputs" if spec.at_outputs and "outputs" in generators else home.get(spec.name, "functions")
        add(role, f)
        derivatives = []
        if spec.jacobian:
            add(role, f.jacobian())
            derivatives.append(f"jac_{spec.name}")
        if spec.forward:
            add(role, f.forward(1))
            derivatives.append(f"fwd1_{spec.name}")
        if spec.integrator_jacobian and tr.allocations:     # three functions called from MX: one unit
            add("jacobian", integrator_jacobian(spec, tr))
            derivatives.append("jacF")
        elif spec.integrator_jacobian:                      # column blocks in units of their own
            blocks = jacobian_blocks(ca.cse(tr.outputs)[0], tr.inputs, BLOCKS)
            for k, block in enumerate(blocks):
                add("jacobian" if k == 0 else f"jacobian{k}", block)
            appended["jacobian"] = wrapper_source(blocks)
            members["jacobian"].append("jacF")
            derivatives.append("jacF")
        entries.append({
            "name": spec.name, "description": spec.description, "dae": spec.dae,
            "inputs": [_port_doc(p) for p in spec.inputs],
            "outputs": [_port_doc(p) for p in spec.outputs],
            "derivatives": derivatives, "n_instructions": int(f.n_instructions()),
        })
    units = [{"role": role, "define": UNITS[role][0] if split else None, "flags": list(UNITS[role][1]),
              "functions": members[role]} for role in generators]
    sources = [generators[u["role"]].dump() + appended.get(u["role"], "") for u in units]
    return _join_units(units, sources), units, entries


def generate(bundle: Bundle) -> GeneratedCode:
    """Generate C source, serialised functions and the manifest of ``bundle``.

    Parameters
    ----------
    bundle : Bundle

    Returns
    -------
    GeneratedCode
        Nothing is written to disk.
    """
    _check_bundle(bundle)
    layouts = {k: v.to_json() for k, v in bundle.all_layouts().items()}
    # What is evaluated at output times shares one compiled allocation per unit; the rest inlines it
    translated = [translate(spec) for spec in bundle.functions]
    functions = [(shared_function if spec.at_outputs else casadi_function)(spec, tr)
                 for spec, tr in zip(bundle.functions, translated, strict=True)]
    c_source, units, entries = _code(bundle, functions, translated)
    serialized = json.dumps({f.name(): f.serialize() for f in functions}, sort_keys=True)
    defining = json.dumps({
        "generator": GENERATOR_VERSION, "casadi": ca.__version__, "flags": list(COMPILER_FLAGS), "units": units,
        "source_sha256": hashlib.sha256(c_source.encode()).hexdigest(),
        "structure": bundle.structure, "layouts": layouts, "metadata": bundle.metadata,
    }, sort_keys=True)
    digest = hashlib.sha256(defining.encode()).hexdigest()
    stem = f"{bundle.name}_{digest[:16]}"
    manifest = {
        "manifest_format": MANIFEST_FORMAT, "bundle": bundle.name, "hash": digest,
        "c_source": f"{stem}.c", "c_sha256": hashlib.sha256(c_source.encode()).hexdigest(),
        "serialized": f"{stem}.casadi.json", "serialized_sha256": hashlib.sha256(serialized.encode()).hexdigest(),
        "library": f"lib{stem}.so",
        "versions": {"auvrac": __version__, "generator": GENERATOR_VERSION, "casadi": ca.__version__,
                     "sympy": sp.__version__},
        "compiler_flags": list(COMPILER_FLAGS), "units": units, "structure": bundle.structure, "layouts": layouts,
        "metadata": bundle.metadata, "functions": entries,
        "note": "Generated by `auvrac generate`; never edit by hand (the runtime checks the hashes).",
    }
    return GeneratedCode(bundle.name, digest, c_source, serialized, manifest)
