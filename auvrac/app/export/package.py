"""`auvrac export`: the verified law as a self-contained C99 package, written and checked.

The package (in ``DIR``):

- ``PREFIX_casadi.c``: the law and the reference filter as CasADi generates
  them from the declaration the verifier certifies (:mod:`auvrac.derive.exported_law`);
  no CasADi needed to build it, no malloc, no mutable globals;
- ``PREFIX.h``, ``PREFIX.c``: the API (:mod:`~auvrac.app.export.c_source`), with
  the gains as named fields with units (:mod:`~auvrac.app.export.c_structs`),
  double or float (``-DPREFIX_FLOAT``);
- ``PREFIX_params.c``, ``PREFIX_example.c``, ``CMakeLists.txt``, ``Makefile``,
  ``README.md`` (:mod:`~auvrac.app.export.files`);
- ``manifest.json``: provenance (the law declaration's hash, the generated
  code's hash, the vehicle file's hash), the structs for a ctypes mirror, and
  every other file's SHA-256, which :func:`check_package` compares.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

from auvrac import __version__
from auvrac.core.errors import BadInputError
from auvrac.core.exported import read_package, text_sha256
from auvrac.core.layout import Layout
from auvrac.runtime.build import atomic_write_many

if TYPE_CHECKING:
    from auvrac.derive.generate import GeneratedCode

from .c_source import header, source
from .c_structs import C_KEYWORDS, declarations, pack_source, package_structs, struct_specs
from .files import build_files, example_source, params_source, readme

__all__ = ["write_package", "check_package", "package_files", "check_prefix", "DISCRETISATION"]

_PRAGMA = ('/* CasADi-generated code: every function takes (arg, res, iw, w, mem), some unused. */\n'
           '#if defined(__GNUC__)\n#pragma GCC diagnostic ignored "-Wunused-parameter"\n#endif\n'
           '#ifdef {P}_FLOAT\n#define casadi_real float\n#endif\n')
#: How the estimates are integrated (the manifest and the README say it).
DISCRETISATION = ("forward Euler ({P}_EULER) or Adams-Bashforth 2 ({P}_AB2, params.update) on Theta_hat, "
                  "alpha_hat, beta_hat, the last two kept >= 0; RK4 for the reference filter")


def package_files(prefix: str) -> tuple[str, ...]:
    """The files a package of ``prefix`` consists of (manifest.json last).

    Parameters
    ----------
    prefix : str
    """
    return (f"{prefix}.h", f"{prefix}.c", f"{prefix}_casadi.c", f"{prefix}_params.c", f"{prefix}_example.c",
            "CMakeLists.txt", "Makefile", "README.md", "manifest.json")


def check_prefix(prefix: str) -> str:
    """``prefix`` if it can name the package's C symbols and files, else a BadInputError.

    A letter first, then letters, digits and '_', at most 40 characters, no C keyword; not a
    name whose files would collide with the package's own (``CMakeLists``, ``Makefile``).

    Parameters
    ----------
    prefix : str
    """
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,39}", prefix or "") or prefix in C_KEYWORDS \
            or prefix.lower() in ("cmakelists", "makefile", "readme", "manifest"):
        raise BadInputError(f"--name {prefix!r} cannot name the package's C functions and files",
                            "give a letter, then letters, digits or '_' (at most 40), not a C keyword, e.g. "
                            "--name nps_remark5")
    return prefix


def _sizes(code, prefix: str) -> dict:
    import casadi as ca

    functions = json.loads(code.serialized)
    law_f = ca.Function.deserialize(functions[f"{prefix}_law_eval"])
    ref_f = ca.Function.deserialize(functions[f"{prefix}_filter_eval"])
    return {"law_w": law_f.sz_w(), "law_iw": law_f.sz_iw(), "law_arg": law_f.sz_arg(), "law_res": law_f.sz_res(),
            "ref_w": ref_f.sz_w(), "ref_iw": ref_f.sz_iw(), "ref_arg": ref_f.sz_arg(), "ref_res": ref_f.sz_res()}


def _texts(prefix: str, code, values: dict, provenance: dict) -> dict[str, str]:
    P = prefix.upper()
    man = code.manifest
    law = man["metadata"]["law"]
    n = len(law["adapted"])
    p_layout, ref_layout = (Layout.from_json(man["layouts"][k]) for k in ("p", "p_ref"))
    if len(values["p"]) != p_layout.size or len(values["p_ref"]) != ref_layout.size:
        raise BadInputError(f"parameter vectors of {len(values['p'])} and {len(values['p_ref'])} numbers for a "
                            f"law that takes {p_layout.size} and {ref_layout.size}",
                            "export from a scenario of this vehicle and law")
    act = values["allocation"]
    structs = package_structs(p_layout, man["metadata"].get("model_units", {}), n, len(act["names"]), ref_layout)
    sizes = _sizes(code, prefix)
    entries = {e["name"]: e for e in man["functions"]}
    law_doc = {k: [port["name"] for port in entries[f"{prefix}_law_eval"][k]] for k in ("inputs", "outputs")}
    casadi_c = _PRAGMA.replace("{P}", P) + code.c_source
    manifest = {
        "package": prefix, "auvrac": __version__, "law": law, "code_sha256": man["hash"],
        "layouts": man["layouts"], "rate_hz": values["rate"], "scenario": values["scenario"],
        "vehicle": values["vehicle"], "sizes": sizes, **provenance,
        "actuators": {"names": list(act["names"]), "kind": act["kind"]},
        "structs": struct_specs(structs), "discretisation": DISCRETISATION.replace("{P}", P),
    }
    stack = sizes["law_w"] + sizes["ref_w"] + p_layout.size + 120
    texts = {
        f"{prefix}.h": header(prefix, n, p_layout.size, len(act["names"]), law, act, declarations(prefix, structs),
                              stack),
        f"{prefix}.c": source(prefix, law_doc, sizes, pack_source(p_layout, prefix)),
        f"{prefix}_casadi.c": casadi_c,
        f"{prefix}_params.c": params_source(prefix, p_layout, values),
        f"{prefix}_example.c": example_source(prefix, values),
        **build_files(prefix),
    }
    texts["README.md"] = readme(prefix, manifest, values)
    manifest["files_sha256"] = {name: text_sha256(text) for name, text in texts.items()}
    texts["manifest.json"] = json.dumps(manifest, indent=1, sort_keys=True) + "\n"
    return texts


def write_package(out: str | os.PathLike, prefix: str, code: GeneratedCode, values: dict,
                  provenance: dict) -> list[Path]:
    """Write the package into ``out`` (created): all files or none, the manifest renamed last.

    Parameters
    ----------
    out : path
    prefix : str
        C prefix (:func:`check_prefix`).
    code : GeneratedCode
        Of :func:`auvrac.derive.exported_law.law_bundle`.
    values : dict
        ``p``, ``p_ref``, ``theta_hat0``, ``alpha_hat0``, ``beta_hat0``, ``eta0``,
        ``setpoint``, ``rate`` (Hz), ``update`` (0 Euler, 1 AB2), ``scenario``, ``vehicle``,
        and ``allocation`` (``P``, ``forward``, ``reverse``, ``names``, ``kind``).
    provenance : dict
        Recorded in ``manifest.json`` (vehicle file hash, law, ...).

    Returns
    -------
    list of Path
    """
    texts = _texts(check_prefix(prefix), code, values, provenance)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # every file staged first, then renamed, manifest.json last: a full disk leaves an older
    # package whole, and a new one absent
    atomic_write_many({out / name: text.encode("utf-8") for name, text in texts.items()})
    return [out / name for name in texts]


def check_package(folder: str | os.PathLike) -> dict:
    """An exported package's manifest, its files compared with the hashes it records.

    The same check the runtime makes before it builds a package (:func:`auvrac.core.exported.read_package`).

    Parameters
    ----------
    folder : path

    Returns
    -------
    dict
        The manifest.
    """
    return read_package(folder)
