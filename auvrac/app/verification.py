"""`auvrac verify`: the symbolic verifier on registered laws and on a user's file.

Glue around :mod:`auvrac.derive.verifier` (the proof obligations): a user's
file loaded as theirs, registered laws verified in background processes with
their certificates cached by a hash of everything that defines the verdict.
The integrated inequalities along simulated runs are the study's
(:mod:`auvrac.app.study.inequalities`), printed by the command line.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from auvrac.core.cores import worker_count
from auvrac.core.errors import UserCodeError
from auvrac.core.laws import LAWS, law_info
from auvrac.core.user_code import call_user, load_user_module

if TYPE_CHECKING:
    from auvrac.derive.certificate import Certificate

__all__ = ["verify_file", "verify_laws", "write_certificates", "law_jobs", "start_certificates",
           "cached_certificates", "PendingCertificates", "certificate_job"]


def verify_file(path: str | os.PathLike, points: int = 10_000, seed: int = 0) -> Certificate:
    """Verify the law a user's file declares (``declare(sig) -> ControllerLaw``).

    Parameters
    ----------
    path : path
        A Python file defining ``declare(sig)`` (and optionally ``NAME``).
    points : int
        Random points of the counterexample search.
    seed : int

    Returns
    -------
    Certificate

    Raises
    ------
    UserCodeError
        If the file does not load, has no ``declare``, or ``declare`` fails or returns
        something other than a ControllerLaw (naming the user's line).
    """
    from auvrac.derive.controllers import ControllerLaw
    from auvrac.derive.verifier import verify_declaration

    module = load_user_module(path)
    declare = getattr(module, "declare", None)
    if not callable(declare):
        raise UserCodeError("defines no declare(sig) -> ControllerLaw",
                            "define it; see examples/sigma_modification.py", file=str(path))

    def declared(sig):
        law = call_user(declare, path, sig)
        if not isinstance(law, ControllerLaw):
            raise UserCodeError(f"declare(sig) returned {type(law).__name__}, not a ControllerLaw",
                                "return a ControllerLaw (e.g. dataclasses.replace(theorem2(sig), ...))",
                                file=str(path))
        if law.claim_extra is not None:        # the user's code too: its failures are theirs, and a rejection
            extra = law.claim_extra
            law = dataclasses.replace(law, claim_extra=lambda *args: call_user(extra, path, *args))
        return law

    return verify_declaration(declared, points=points, seed=seed, source=str(path), workers=worker_count(None))


def law_jobs(name: str | None, as_printed: bool) -> list[tuple[str, tuple[str, ...]]]:
    """(law, errata) pairs to verify: the corrected laws, and with ``as_printed`` each erratum.

    Parameters
    ----------
    name : str or None
        One registered law, or None for those verified by default.
    as_printed : bool
    """
    names = [law_info(name).name] if name else [n for n, info in LAWS.items() if info.verify_by_default]
    jobs = []
    for law in names:
        jobs.append((law, ()))
        if as_printed:
            jobs += [(law, (erratum,)) for erratum in law_info(law).errata]
    return jobs


def verify_laws(name: str | None = None, as_printed: bool = False, points: int = 10_000, seed: int = 0,
                printer: Callable | None = None, workers: int | None = None) -> tuple[list[Certificate], bool, str]:
    """Verify registered laws (and each printed erratum): certificates, verdict, summary line.

    Parameters
    ----------
    name : str, optional
        One law (default: those verified by default).
    as_printed : bool
        Also each printed erratum; then every erratum must be rejected.
    points, seed : int
        Counterexample search.
    printer : callable, optional
        ``printer(label, certificate)`` for each certificate as it is done.
    workers : int, optional
        Processes (default: the cores, at most 2).

    Returns
    -------
    certificates : list of Certificate
    ok : bool
        Every corrected law accepted and (with ``as_printed``) every erratum rejected.
    summary : str
    """
    jobs = law_jobs(name, as_printed)
    certificates = cached_certificates(jobs, points, seed, workers)
    for (law, errata), cert in zip(jobs, certificates, strict=True):
        if printer is not None:
            printer(law + (f" as printed ({', '.join(errata)})" if errata else " (corrected)"), cert)
    ok = all(c.passed == (not errata) for c, (_, errata) in zip(certificates, jobs, strict=True))
    summary = "summary: " + ", ".join(f"{c.law}{'/' + '+'.join(c.errata) if c.errata else ''}: "
                                      f"{'accepted' if c.passed else 'rejected'}" for c in certificates)
    if as_printed:
        summary += ("\nas printed, every erratum must be rejected and every corrected law accepted: "
                    + ("yes" if ok else "NO"))
    return certificates, ok, summary


class PendingCertificates:
    """Certificates being computed in background processes; see :func:`start_certificates`."""

    def __init__(self, futures, pool) -> None:
        self.futures, self.pool = futures, pool

    def result(self) -> list:
        """Wait for them and return them in the jobs' order (each stored in the cache by its process)."""
        try:
            return [future.result() for future in self.futures]
        finally:
            self.cancel()

    def cancel(self) -> None:
        """Stop the background processes (nothing is stored for unfinished jobs)."""
        if self.pool is not None:
            from auvrac.core.processes import kill_pool

            kill_pool(self.pool)
            self.pool = None


def certificate_job(job: tuple) -> Certificate:
    """One registered law's certificate, from the cache or verified now and then stored there.

    Runs in a worker process of :func:`start_certificates` (the law's digest, which names the
    cached file, costs a declaration at the main size, so it is computed here too, in parallel).

    Parameters
    ----------
    job : tuple
        ``(name, errata, points, seed, folder)``; ``folder`` is the cache's ``certificates``.
    """
    from auvrac.derive.verifier import certificate_from_dict, law_digest, verify_job
    from auvrac.runtime.build import atomic_write

    name, errata, points, seed, folder = job
    path = Path(folder) / f"{name}-{law_digest(name, errata)[:16]}-{points}-{seed}.json"
    try:
        return certificate_from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    cert = verify_job((name, tuple(errata), points, seed))
    atomic_write(path, json.dumps(cert.to_dict(), indent=1) + "\n")
    return cert


def start_certificates(jobs: list[tuple[str, tuple[str, ...]]], points: int, seed: int, workers: int | None = None,
                       cache: str | os.PathLike | None = None) -> PendingCertificates:
    """Start verifying registered laws in background processes, reusing cached certificates.

    A certificate is stored in ``<cache>/certificates`` under a hash of the law's
    declaration, the verifier's version, the sizes checked and the search's
    settings: nothing that could change the verdict is left out of the key. The
    work runs in up to ``workers`` processes (forked now, before the caller
    starts threads), so the caller can compile and simulate meanwhile.

    Parameters
    ----------
    jobs : list of (str, tuple of str)
    points, seed : int
    workers : int, optional
        Processes (default: the cores, at most 2).
    cache : path, optional

    Returns
    -------
    PendingCertificates
    """
    import concurrent.futures
    import multiprocessing

    from auvrac.runtime.cache import cache_dir

    folder = cache_dir(cache) / "certificates"
    folder.mkdir(parents=True, exist_ok=True)
    workers = worker_count(workers, len(jobs))
    from auvrac.core.processes import die_with_parent

    pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                                  initializer=die_with_parent, initargs=(os.getpid(),))
    futures = [pool.submit(certificate_job, (name, tuple(errata), points, seed, str(folder)))
               for name, errata in jobs]
    return PendingCertificates(futures, pool)


def cached_certificates(jobs: list[tuple[str, tuple[str, ...]]], points: int, seed: int, workers: int | None = None,
                        cache: str | os.PathLike | None = None) -> list[Certificate]:
    """Certificates of registered laws, reusing those in the cache; see :func:`start_certificates`.

    Parameters
    ----------
    jobs : list of (str, tuple of str)
    points, seed : int
    workers : int, optional
    cache : path, optional
    """
    return start_certificates(jobs, points, seed, workers, cache).result()


def write_certificates(path: str | os.PathLike, certificates: list[Certificate]) -> None:
    """Write certificates as JSON, atomically.

    Parameters
    ----------
    path : path
    certificates : list of Certificate
    """
    from auvrac.runtime.build import atomic_write

    atomic_write(Path(path), json.dumps([c.to_dict() for c in certificates], indent=1) + "\n")


def check_certificate_target(path: str | os.PathLike, overwrite: bool, law_file: str | os.PathLike | None) -> None:
    """Refuse a ``--json`` target that is not free or an earlier certificate file, before any work.

    Parameters
    ----------
    path : path
        The certificate file to write.
    overwrite : bool
        Whether an earlier certificate file there may be replaced.
    law_file : path, optional
        The law file being verified (``--file``): never replaced, even with ``overwrite``.

    Raises
    ------
    OutputPathError
        If ``path`` is the law file, exists without ``overwrite``, or holds something
        other than certificates.
    """
    from auvrac.core.errors import OutputPathError
    from auvrac.core.output_paths import check_not_overwriting, check_output_file

    target = check_output_file(path, "certificate file")
    if law_file is not None and target.exists() and Path(law_file).exists() and target.samefile(law_file):
        raise OutputPathError(f"{path} is the law file being verified; nothing was overwritten",
                              "give the certificate another name, e.g. --json certificate.json")
    check_not_overwriting([target], overwrite, "the certificate file", "another --json")
    if not target.exists():
        return
    try:
        earlier = json.loads(target.read_text())
        ours = isinstance(earlier, list) and all(isinstance(c, dict) and {"law", "passed", "steps"} <= c.keys()
                                                 for c in earlier)
    except (OSError, ValueError):
        ours = False
    if not ours:
        raise OutputPathError(f"{path} holds something other than auvrac certificates; nothing was overwritten",
                              "give the certificate a file of its own (--json)")
