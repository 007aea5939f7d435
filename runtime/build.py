"""Build stage: write generated sources into place, compile them to the cache.

Every write goes to a temporary file in the destination folder followed by
``os.replace``, so a reader sees either the old or the new file, never half
of one, and two builds at once cannot clobber each other.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from .cache import bundle_lock, library_dir
from .errors import BuildError, CompilerNotFoundError, ForeignCodeError

__all__ = ["atomic_write", "write_bundle", "verify_file", "find_compiler", "compile_library", "library_path"]


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file + ``os.replace``).

    Parameters
    ----------
    path : Path
    text : str
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bundle(directory: Path, manifest: dict, c_source: str, serialized: str) -> Path:
    """Install a generated bundle's files into ``directory/{bundle}``.

    Sources first, the manifest last (a reader that sees the new manifest
    finds its files), then files of other hashes are removed, all under the
    bundle's exclusive lock.

    Parameters
    ----------
    directory : Path
        ``auvrac/generated`` or ``<cache>/sources``.
    manifest : dict
        As produced by :func:`auvrac.derive.generate.generate`.
    c_source, serialized : str

    Returns
    -------
    Path
        The bundle folder.
    """
    folder = directory / manifest["bundle"]
    with bundle_lock(folder, exclusive=True):
        atomic_write(folder / manifest["c_source"], c_source)
        atomic_write(folder / manifest["serialized"], serialized)
        atomic_write(folder / "manifest.json", json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        keep = {manifest["c_source"], manifest["serialized"], "manifest.json", ".lock"}
        for old in folder.iterdir():
            if old.name not in keep and not old.name.startswith("."):
                old.unlink(missing_ok=True)
    return folder


def verify_file(folder: Path, name: str, digest: str) -> None:
    """Check that a generated file exists and has the SHA-256 its manifest records.

    Parameters
    ----------
    folder : Path
        Bundle folder.
    name : str
        File name from the manifest.
    digest : str
        Expected SHA-256, hex.

    Raises
    ------
    ForeignCodeError
        If the file is missing, or was edited or corrupted.
    """
    path = folder / name
    if not path.is_file():
        raise ForeignCodeError(f"{path} is missing although its manifest lists it; "
                               "regenerate with `auvrac generate VEHICLE`")
    actual = hashlib.sha256(path.read_bytes()).hexdigest()
    if actual != digest:
        raise ForeignCodeError(f"{path} does not match its manifest (sha256 {actual[:12]}... != "
                               f"{digest[:12]}...): generated files are never edited by hand; "
                               "regenerate with `auvrac generate VEHICLE`")


def find_compiler() -> str:
    """The C compiler: ``$CC`` if set, else the first of cc, gcc, clang on PATH.

    Returns
    -------
    str
        Path of the compiler.

    Raises
    ------
    CompilerNotFoundError
    """
    configured = os.environ.get("CC")
    candidates = [configured] if configured else ["cc", "gcc", "clang"]
    for name in candidates:
        found = shutil.which(name)
        if found:
            return found
    raise CompilerNotFoundError(
        f"no C compiler found ({'CC=' + configured if configured else 'cc, gcc, clang'} not on PATH); "
        "install one (e.g. `apt-get install gcc`) or set CC to its path")


def library_path(manifest: dict, cache: str | os.PathLike | None = None) -> Path:
    """Where the compiled library of ``manifest`` lives in the cache.

    Parameters
    ----------
    manifest : dict
    cache : path, optional
    """
    return library_dir(cache) / manifest["library"]


def compile_library(source_folder: Path, manifest: dict, cache: str | os.PathLike | None = None,
                    compiler: str | None = None) -> tuple[Path, bool]:
    """Compile a bundle's C source into the cache, unless already there.

    Parameters
    ----------
    source_folder : Path
        Folder with the manifest's C file.
    manifest : dict
    cache : path, optional
    compiler : str, optional
        Defaults to :func:`find_compiler`.

    Returns
    -------
    path : Path
        The shared library.
    compiled : bool
        False when the library was already in the cache.

    Raises
    ------
    ForeignCodeError
        If the C file's SHA-256 differs from the manifest's.
    CompilerNotFoundError, BuildError
    """
    target = library_path(manifest, cache)
    if target.exists():
        return target, False
    verify_file(source_folder, manifest["c_source"], manifest["c_sha256"])
    source = source_folder / manifest["c_source"]
    cc = compiler or find_compiler()
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        proc = subprocess.run([cc, *manifest["compiler_flags"], str(source), "-o", tmp, "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError(f"compiling {source.name} with {cc} failed (exit {proc.returncode}):\n"
                             f"{proc.stderr.strip()}")
        os.replace(tmp, target)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return target, True
