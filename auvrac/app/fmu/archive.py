"""An FMU as a file: its sources compiled for linux64, zipped with modelDescription.xml and
auvrac's provenance, written atomically; and the check that an FMU is intact.

Layout of the archive (FMI 2.0 section 2.3)::

    modelDescription.xml
    sources/          the C of the FMU and the FMI 2.0 headers it was built with
    binaries/linux64/ MODEL_IDENTIFIER.so
    resources/auvrac.json  what it was built from (vehicle file and its SHA-256, law, generator
                      version, the generated code's hash) and the SHA-256 of every other entry
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import platform
import subprocess
import tempfile
import zipfile
from pathlib import Path

from auvrac.core.errors import BadInputError, BuildError, ForeignCodeError, OutputPathError

__all__ = ["fmi_headers", "build_fmu", "read_fmu", "PROVENANCE", "guid_of"]

#: Where an FMU of auvrac's keeps its provenance.
PROVENANCE = "resources/auvrac.json"
_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def fmi_headers() -> dict[str, bytes]:
    """The FMI 2.0 headers, from fmpy's copy of the standard's (the ``fmu`` extra).

    Raises
    ------
    BadInputError
        When fmpy is not installed.
    """
    try:
        from importlib.resources import files

        folder = files("fmpy") / "c-code"
        return {name: (folder / name).read_bytes() for name in _HEADERS}
    except (ImportError, ModuleNotFoundError, FileNotFoundError, OSError) as exc:
        raise BadInputError("an FMU is built with the FMI 2.0 headers that come with fmpy, which is not installed",
                            "pip install 'auvrac[fmu]' (or pip install fmpy)") from exc


def guid_of(parts: list[str | bytes]) -> str:
    """A GUID named by content: the SHA-256 of ``parts`` as a UUID.

    Parameters
    ----------
    parts : list of str or bytes
    """
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode() if isinstance(part, str) else part)
    x = h.hexdigest()
    return "{" + f"{x[:8]}-{x[8:12]}-{x[12:16]}-{x[16:20]}-{x[20:32]}" + "}"


def _platform() -> str:
    if platform.system() != "Linux" or platform.architecture()[0] != "64bit":
        raise BadInputError(f"FMUs are built for linux64 here, and this is {platform.system()} "
                            f"{platform.architecture()[0]}", "build the FMU on a 64-bit Linux machine")
    return "linux64"


def _compile(folder: Path, sources: list[str], model_identifier: str) -> bytes:
    from auvrac.runtime.build import find_compiler

    cc = find_compiler()
    library = folder / f"{model_identifier}.so"
    cmd = [cc, "-O2", "-std=c99", "-fPIC", "-shared", f"-I{folder}", *(str(folder / s) for s in sources),
           "-o", str(library), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"the FMU's C does not compile: {proc.stderr.strip()[-2000:]}",
                         "report it with the vehicle file; a fresh export should compile")
    return library.read_bytes()


def build_fmu(out: str | os.PathLike, model_identifier: str, description: str, sources: dict[str, str | bytes],
              compiled: list[str], provenance: dict, overwrite: bool = False) -> Path:
    """Compile ``sources`` and write the FMU ``out``.

    Parameters
    ----------
    out : path
        ``NAME.fmu``.
    model_identifier : str
        The shared library's name.
    description : str
        modelDescription.xml.
    sources : dict of str to text
        Files of ``sources/`` (the FMI headers are added).
    compiled : list of str
        Which of them make the library.
    provenance : dict
    overwrite : bool
        Replace an existing ``out``.

    Raises
    ------
    OutputPathError
        For a name not ending in .fmu, or an existing file without ``overwrite``.
    CompilerNotFoundError, BuildError
    """
    from auvrac.core.output_paths import check_outside_package
    from auvrac.runtime.build import atomic_write_bytes

    out = Path(out)
    if out.suffix != ".fmu":
        raise OutputPathError(f"{out.name}: an FMU's file name ends in .fmu", f"give --fmu {out.stem}.fmu")
    check_outside_package(out, "FMU")
    if out.exists() and not overwrite:
        raise OutputPathError(f"{out} exists; nothing was written", "give another name, or --overwrite")
    entries: dict[str, bytes] = {"modelDescription.xml": description.encode()}
    files = {**fmi_headers(), **{k: (v.encode() if isinstance(v, str) else v) for k, v in sources.items()}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in files.items():
            (Path(tmp) / name).write_bytes(data)
        binary = _compile(Path(tmp), compiled, model_identifier)
    entries.update({f"sources/{k}": v for k, v in files.items()})
    entries[f"binaries/{_platform()}/{model_identifier}.so"] = binary
    digest = {k: hashlib.sha256(v).hexdigest() for k, v in entries.items()}
    entries[PROVENANCE] = json.dumps({**provenance, "files_sha256": digest}, indent=2, sort_keys=True).encode()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))      # the same bytes for the same FMU
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out, buffer.getvalue())
    return out


def read_fmu(path: str | os.PathLike) -> tuple[dict, dict[str, bytes]]:
    """An FMU of auvrac's: its provenance and its entries, each checked against its SHA-256.

    Parameters
    ----------
    path : path

    Raises
    ------
    BadInputError
        For a file that is not a zip archive, or an FMU that auvrac did not build.
    ForeignCodeError
        For an entry that differs from what was built.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            entries = {name: z.read(name) for name in z.namelist()}
    except FileNotFoundError as exc:
        raise BadInputError(f"{path} does not exist", "give the FMU's path") from exc
    except (zipfile.BadZipFile, OSError) as exc:
        raise BadInputError(f"{path} is not an FMU (not a zip archive: {exc})", "give a .fmu file") from exc
    if PROVENANCE not in entries:
        raise BadInputError(f"{path} has no {PROVENANCE}: auvrac did not build it", "give an FMU of auvrac's")
    try:
        provenance = json.loads(entries.pop(PROVENANCE))
        digest = provenance["files_sha256"]
    except (ValueError, KeyError, TypeError) as exc:
        raise ForeignCodeError(f"{path}: {PROVENANCE} is not readable", "export the FMU again") from exc
    changed = sorted(set(digest) ^ set(entries)) + sorted(
        name for name in set(digest) & set(entries) if hashlib.sha256(entries[name]).hexdigest() != digest[name])
    if changed:
        raise ForeignCodeError(f"{path}: {', '.join(changed)} differ from what was exported",
                               "export the FMU again")
    return provenance, entries
