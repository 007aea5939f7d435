"""Build stage: write generated sources into place, compile them to the cache.

Every write goes to a temporary file in the destination folder followed by
``os.replace``, so a reader sees either the old or the new file, never half
of one, and two builds at once cannot clobber each other. New files get the
user's umask. A compiled library is trusted only with its record (size and
SHA-256, written after a successful build and a load check in a separate
process): a library that is missing its record, or no longer matches it
(truncated, overwritten, emptied), is rebuilt with a warning before anything
loads it, since loading a damaged shared library can kill the process.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from auvrac.core.errors import BuildError, CompilerNotFoundError, ForeignCodeError, OutputPathError, disk_full
from auvrac.core.file_identity import KeptWhileUnchanged

from .cache import bundle_lock, file_mode, library_dir

__all__ = ["atomic_write", "atomic_write_bytes", "write_bundle", "verify_file", "find_compiler",
           "compile_library", "library_path", "record_path", "library_is_intact", "RebuiltLibraryWarning",
           "remove_stale_temporaries"]

#: Temporary files older than this (s) are left-overs of killed processes.
STALE_AFTER = 3600.0


class RebuiltLibraryWarning(RuntimeWarning):
    """A damaged or unrecorded library in the cache was rebuilt."""


def _check_writable_folder(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{folder} is a file, not a folder", "choose a folder for the output")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(f"cannot create {folder}: {exc.strerror}", "choose a writable location") from exc


def _temporary(path: Path) -> tuple[int, str]:
    """A temporary file beside ``path`` (same file system, so ``os.replace`` is atomic)."""
    try:
        return tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        full = disk_full(exc, str(path))
        if full is not None:
            raise full from None
        raise OutputPathError(f"cannot write in {path.parent}: {exc.strerror}",
                              "choose a writable location") from exc


def _fill(fd: int, tmp: str, path: Path, data: bytes, executable: bool) -> None:
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(tmp, file_mode(executable))
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        full = disk_full(exc, str(path))
        if full is not None:
            raise full from None
        raise


def atomic_write_bytes(path: Path, data: bytes, executable: bool = False) -> None:
    """Write ``data`` to ``path`` atomically, with the user's umask.

    A full disk raises :class:`~auvrac.core.errors.DiskFullError` and leaves ``path`` as it
    was and no temporary behind.

    Parameters
    ----------
    path : Path
    data : bytes
    executable : bool
        Mode 0777 (masked) instead of 0666.
    """
    path = Path(path)
    _check_writable_folder(path.parent)
    fd, tmp = _temporary(path)
    _fill(fd, tmp, path, data, executable)
    try:
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_many(files: dict[Path, bytes]) -> None:
    """Write several files all or none: every one to a temporary first, then all renamed (in order).

    Renaming needs no space, so a full disk while the temporaries are written leaves every
    earlier file as it was (an older package whole) and no temporary behind.

    Parameters
    ----------
    files : dict of Path to bytes
        What to write where; renamed in this order (put a manifest last).
    """
    staged: list[tuple[str, Path]] = []
    try:
        for path, data in files.items():
            path = Path(path)
            _check_writable_folder(path.parent)
            fd, tmp = _temporary(path)
            staged.append((tmp, path))
            _fill(fd, tmp, path, data, False)
        for tmp, path in staged:
            os.replace(tmp, path)
    except BaseException:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file + ``os.replace``), UTF-8.

    Parameters
    ----------
    path : Path
    text : str
    """
    atomic_write_bytes(path, text.encode("utf-8"))


def remove_stale_temporaries(folder: Path, older_than: float = STALE_AFTER) -> int:
    """Remove ``.*.tmp`` files left in ``folder`` by killed processes; returns how many.

    Parameters
    ----------
    folder : Path
    older_than : float
        Age in seconds from which a temporary counts as abandoned.
    """
    removed = 0
    now = time.time()
    try:
        candidates = list(folder.glob(".*.tmp"))
    except OSError:
        return 0
    for path in candidates:
        try:
            if now - path.stat().st_mtime > older_than:
                path.unlink()
                removed += 1
        except OSError:
            pass
    return removed


def write_bundle(directory: Path, manifest: dict, c_source: str, serialized: str,
                 cache: str | os.PathLike | None = None) -> Path:
    """Install a generated bundle's files into ``directory/{bundle}``.

    Sources first, the manifest last (a reader that sees the new manifest
    finds its files), then files of other hashes are removed, all under the
    bundle's exclusive lock (in the cache).

    Parameters
    ----------
    directory : Path
        ``auvrac/generated`` or ``<cache>/sources``.
    manifest : dict
        As produced by :func:`auvrac.derive.generate.generate`.
    c_source, serialized : str
    cache : path, optional
        Where the lock lives.

    Returns
    -------
    Path
        The bundle folder.
    """
    folder = Path(directory) / manifest["bundle"]
    with bundle_lock(manifest["bundle"], exclusive=True, cache=cache):
        atomic_write(folder / manifest["c_source"], c_source)
        atomic_write(folder / manifest["serialized"], serialized)
        atomic_write(folder / "manifest.json", json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        keep = {manifest["c_source"], manifest["serialized"], "manifest.json"}
        for old in folder.iterdir():
            if old.name not in keep and not old.name.startswith("."):
                old.unlink(missing_ok=True)
        (folder / ".lock").unlink(missing_ok=True)  # left by auvrac 0.1
        remove_stale_temporaries(folder)
    return folder


#: SHA-256 of files already read, kept while the file keeps its identity (:mod:`auvrac.core.file_identity`:
#: a write, a truncation, a replacement or a touch gives another one, so the file is read again);
#: a campaign's runs check the same sources without reading 9 MB each.
_DIGESTS = KeptWhileUnchanged(256)


def _sha256(path: Path) -> str:
    known = _DIGESTS.get(str(path))
    if known is not None:
        return known
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    value = digest.hexdigest()
    _DIGESTS.put(str(path), [path], value)
    return value


def verify_file(folder: Path, name: str, digest: str, hint: str = "auvrac generate VEHICLE") -> None:
    """Check that a generated file exists and has the SHA-256 its manifest records.

    Parameters
    ----------
    folder : Path
        Bundle folder.
    name : str
        File name from the manifest.
    digest : str
        Expected SHA-256, hex.
    hint : str
        The command that regenerates it, for the message.

    Raises
    ------
    ForeignCodeError
        If the file is missing, or was edited or corrupted.
    """
    path = folder / name
    if not path.is_file():
        raise ForeignCodeError(f"{path} is missing although its manifest lists it",
                               f"regenerate it with `{hint}`")
    actual = _sha256(path)
    if actual != digest:
        raise ForeignCodeError(f"{path} does not match its manifest (sha256 {actual[:12]}... != "
                               f"{digest[:12]}...): generated files are never edited by hand",
                               f"regenerate it with `{hint}`")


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
        f"no C compiler found ({'CC=' + configured if configured else 'cc, gcc, clang'} not on PATH)",
        "install one (e.g. `apt-get install gcc`) or set CC to its path")


def library_path(manifest: dict, cache: str | os.PathLike | None = None) -> Path:
    """Where the compiled library of ``manifest`` lives in the cache.

    Parameters
    ----------
    manifest : dict
    cache : path, optional
    """
    return library_dir(cache) / manifest["library"]


def record_path(library: Path) -> Path:
    """The record of a compiled library (size, SHA-256, source hash, flags): beside it, ``.json`` added.

    Parameters
    ----------
    library : Path
    """
    return library.with_name(library.name + ".json")


def library_is_intact(library: Path, manifest: dict) -> tuple[bool, str]:
    """Whether a cached library matches its record; and why not.

    Parameters
    ----------
    library : Path
    manifest : dict
        The bundle's manifest (the record must name its C source's hash).
    """
    if not library.exists():
        return False, "not built yet"
    record_file = record_path(library)
    try:
        record = json.loads(record_file.read_text())
        size, digest, source = int(record["size"]), record["sha256"], record["c_sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        return False, f"it has no valid record ({record_file.name})"
    if source != manifest["c_sha256"]:
        return False, "its record names another source"
    try:
        actual_size = library.stat().st_size
    except OSError as exc:
        return False, f"it cannot be read ({exc.strerror})"
    if actual_size != size:
        return False, f"it has {actual_size} bytes, its record says {size} (truncated or overwritten)"
    if _sha256(library) != digest:
        return False, "its content no longer matches its record (damaged)"
    return True, ""


def _load_check(library: Path, manifest: dict) -> str:
    """Open the library in a separate process; '' if it loads, else what went wrong."""
    name = manifest["functions"][0]["name"]
    code = ("import sys, casadi; f = casadi.external(sys.argv[1], sys.argv[2]); "
            "assert f.n_in() > 0")
    proc = subprocess.run([sys.executable, "-c", code, name, str(library)], capture_output=True, text=True,
                          timeout=120)
    if proc.returncode != 0:
        lines = [s for s in (proc.stderr or "").splitlines() if s.strip()]
        return lines[-1] if lines else f"exit status {proc.returncode}"
    return ""


def compile_library(source_folder: Path, manifest: dict, cache: str | os.PathLike | None = None,
                    compiler: str | None = None, force: bool = False) -> tuple[Path, bool]:
    """Compile a bundle's C source into the cache, unless an intact build is already there.

    Parameters
    ----------
    source_folder : Path
        Folder with the manifest's C file.
    manifest : dict
    cache : path, optional
    compiler : str, optional
        Defaults to :func:`find_compiler`.
    force : bool
        Rebuild even when the cached library is intact.

    Returns
    -------
    path : Path
        The shared library.
    compiled : bool
        False when an intact library was already in the cache.

    Raises
    ------
    ForeignCodeError
        If the C file's SHA-256 differs from the manifest's.
    CompilerNotFoundError, BuildError

    Warns
    -----
    RebuiltLibraryWarning
        When a cached library was damaged or unrecorded and is rebuilt.
    """
    target = library_path(manifest, cache)
    with bundle_lock(manifest["bundle"], exclusive=True, cache=cache):
        remove_stale_temporaries(target.parent)
        intact, why = library_is_intact(target, manifest)
        if intact and not force:
            return target, False
        if target.exists() and not force:
            warnings.warn(f"the cached library {target} is not usable ({why}); rebuilding it",
                          RebuiltLibraryWarning, stacklevel=2)
        verify_file(source_folder, manifest["c_source"], manifest["c_sha256"])
        source = source_folder / manifest["c_source"]
        cc = compiler or find_compiler()
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        os.close(fd)
        # the objects are temporaries too (".*.tmp": removed when a killed build left them)
        objects = [f"{tmp[:-len('.tmp')]}.unit{k}.tmp" for k in range(len(manifest["units"]))]
        try:
            _compile_units(cc, source, manifest, objects)
            _link(cc, manifest, objects, tmp, source)
            os.chmod(tmp, file_mode(executable=True))
            problem = _load_check(Path(tmp), manifest)
            if problem:
                raise BuildError(f"the library compiled from {source.name} does not load: {problem}",
                                 "check the compiler (CC) and report this")
            record = {"size": Path(tmp).stat().st_size, "sha256": _sha256(Path(tmp)),
                      "c_sha256": manifest["c_sha256"], "compiler": cc, "flags": manifest["compiler_flags"],
                      "units": [{"define": u["define"], "flags": u["flags"]} for u in manifest["units"]]}
            record_path(target).unlink(missing_ok=True)
            os.replace(tmp, target)
            atomic_write(record_path(target), json.dumps(record, indent=1) + "\n")
        finally:
            for path in (tmp, *objects):
                Path(path).unlink(missing_ok=True)
    return target, True


def _unit_command(cc: str, source: Path, manifest: dict, unit: dict, obj: str) -> list[str]:
    define = [f"-D{unit['define']}"] if unit["define"] else []
    return [cc, "-c", *manifest["compiler_flags"], *unit["flags"], *define, str(source), "-o", obj]


def _compile_units(cc: str, source: Path, manifest: dict, objects: list[str]) -> None:
    """Compile the manifest's translation units of ``source`` to ``objects``, all at once."""
    procs = [subprocess.Popen(_unit_command(cc, source, manifest, unit, obj), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
             for unit, obj in zip(manifest["units"], objects, strict=True)]
    failures = []
    try:
        for proc in procs:
            _, err = proc.communicate()
            if proc.returncode != 0:
                failures.append((proc.returncode, err.strip()))
    finally:  # interrupted: no compiler is left writing into the cache
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    if failures:
        code, err = failures[0]
        raise BuildError(f"compiling {source.name} with {cc} failed (exit {code}):\n{err}",
                         "report this with the compiler's message")


def _link(cc: str, manifest: dict, objects: list[str], library: str, source: Path) -> None:
    """Link the compiled units of ``source`` into the shared library ``library``."""
    proc = subprocess.run([cc, "-shared", *manifest["compiler_flags"], *objects, "-o", library, "-lm"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"linking {source.name} with {cc} failed (exit {proc.returncode}):\n"
                         f"{proc.stderr.strip()}", "report this with the compiler's message")
