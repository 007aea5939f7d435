"""The one exception tree of auvrac, shared by every stage.

Every error carries what a user needs to act on it: the file (if any), the
key or item, the problem and the fix. Each also subclasses the builtin that
describes its kind, so callers can catch ``ValueError`` or ``RuntimeError``
without importing auvrac, and the command line catches :class:`AuvracError`
alone: anything else is a bug and shows its traceback.

======================  ==============  =====================================
class                   builtin         raised for
======================  ==============  =====================================
BadInputError           ValueError      malformed or inconsistent input
VehicleFileError        ValueError      a vehicle file
ScenarioError           ValueError      a scenario file
CampaignError           ValueError      a campaign file
UserCodeError           ValueError      a user's law file (``verify --file``)
ModelStructureError     ValueError      a model asked for what it lacks
StaleCodeError          RuntimeError    generated code that does not fit
ForeignCodeError        RuntimeError    generated files edited or damaged
CompilerNotFoundError   RuntimeError    no C compiler
BuildError              RuntimeError    the C compiler failed
OutputPathError         RuntimeError    an output location that cannot be used
DiskFullError           RuntimeError    no space or quota left (ENOSPC, EDQUOT, EFBIG)
OutputLockedError       RuntimeError    an output folder another process is writing
ClusterError            RuntimeError    a Dask scheduler unreachable, without workers, or lost
RunFailedError          RuntimeError    a run that ended without a result
======================  ==============  =====================================

Every error pickles with its fields (a Dask worker's error reaches the client whole).
"""

from __future__ import annotations

__all__ = ["AuvracError", "BadInputError", "VehicleFileError", "ScenarioError", "CampaignError",
           "UserCodeError", "ModelStructureError", "StaleCodeError", "ForeignCodeError",
           "CompilerNotFoundError", "BuildError", "OutputPathError", "DiskFullError", "OutputLockedError",
           "ClusterError", "RunFailedError", "EXIT_CODES", "DISK_FULL_ERRNOS", "disk_full"]


class AuvracError(Exception):
    """Base of every auvrac error.

    Parameters
    ----------
    problem : str
        What is wrong.
    fix : str, optional
        What the user should do about it.
    file : str, optional
        The file the problem is in.
    key : str, optional
        The dotted key, item or line within it.
    """

    #: Exit status of the command line for this kind of error.
    exit_code = 2

    def __init__(self, problem: str, fix: str = "", *, file: str = "", key: str = "") -> None:
        self.problem = problem
        self.fix = fix
        self.file = file
        self.key = key
        where = ""
        if file and key:
            where = f"{file}: [{key}]: "
        elif file:
            where = f"{file}: "
        elif key:
            where = f"[{key}]: "
        super().__init__(f"{where}{problem}" + (f". Fix: {fix}" if fix else ""))

    @property
    def path(self) -> str:
        """The file (alias of :attr:`file`)."""
        return self.file

    def __reduce__(self):
        """Pickle by the fields, whatever the subclass's constructor takes."""
        return _rebuild, (type(self), self.problem, self.fix, self.file, self.key)


def _rebuild(cls: type, problem: str, fix: str, file: str, key: str) -> AuvracError:
    """An error of class ``cls`` with these fields (what :meth:`AuvracError.__reduce__` pickles)."""
    error = cls.__new__(cls)
    AuvracError.__init__(error, problem, fix, file=file, key=key)
    return error


class BadInputError(AuvracError, ValueError):
    """Input that auvrac cannot use: exit status 2."""


class _FileError(BadInputError):
    """A file's key is wrong: ``(path, key, problem, fix)``, the strict TOML reader's signature."""

    def __init__(self, path: str, key: str, problem: str, fix: str) -> None:
        super().__init__(problem, fix, file=path, key=key)


class VehicleFileError(_FileError):
    """A vehicle file is malformed or physically inconsistent.

    Parameters
    ----------
    path : str
        The vehicle file (or ``"<string>"`` for text given directly).
    key : str
        Dotted TOML key that is wrong, e.g. ``"hydrodynamics.added_mass.X_udot"``.
    problem : str
        What is wrong.
    fix : str
        What the user should do about it.
    """


class ScenarioError(_FileError):
    """A scenario file is malformed; names the file, the key and the fix.

    Parameters are those of :class:`VehicleFileError`.
    """


class CampaignError(_FileError):
    """A campaign file is malformed; names the file, the key and the fix.

    Parameters are those of :class:`VehicleFileError`.
    """


class UserCodeError(BadInputError):
    """A user's Python file (``auvrac verify --file``) failed to load or declare a law."""


class ModelStructureError(BadInputError):
    """A model was asked for something its structure does not contain."""


class StaleCodeError(AuvracError, RuntimeError):
    """The generated code does not match the vehicle, controller or CasADi in use."""


class ForeignCodeError(StaleCodeError):
    """A generated file differs from what its manifest says (edited by hand or damaged)."""


class CompilerNotFoundError(AuvracError, RuntimeError):
    """No C compiler was found (``$CC``, ``cc``, ``gcc``, ``clang``)."""


class BuildError(AuvracError, RuntimeError):
    """The C compiler failed; the message carries its stderr."""


class OutputPathError(AuvracError, RuntimeError):
    """An output location is not usable (a file where a folder is needed, read-only, taken)."""


class DiskFullError(OutputPathError):
    """The disk or the quota is full (or a file-size limit reached): a bad environment, exit status 2."""


class OutputLockedError(OutputPathError):
    """Another process is writing into the same output folder; names it."""


class ClusterError(AuvracError, RuntimeError):
    """A Dask scheduler cannot be reached, has no workers, or was lost during a campaign."""


#: The errno values of a full disk, a full quota and a file-size limit.
DISK_FULL_ERRNOS = (28, 122, 27)        # ENOSPC, EDQUOT (Linux), EFBIG


def disk_full(exc: BaseException, what: str) -> DiskFullError | None:
    """``exc`` as a :class:`DiskFullError` if it is one of :data:`DISK_FULL_ERRNOS`, else None.

    Parameters
    ----------
    exc : BaseException
        What a write raised.
    what : str
        What was being written, for the message.
    """
    import errno

    codes = {errno.ENOSPC, errno.EFBIG, getattr(errno, "EDQUOT", 122)}
    if isinstance(exc, OSError) and exc.errno in codes:
        where = f" ({exc.filename})" if exc.filename else ""
        return DiskFullError(f"no space left writing {what}{where}: {exc.strerror}",
                             "free space (or raise the quota or the file-size limit), or write elsewhere; "
                             "nothing incomplete was left behind")
    return None


class RunFailedError(AuvracError, RuntimeError):
    """A run ended without producing a result: exit status 1."""

    exit_code = 1


#: Exit statuses of the command line.
EXIT_CODES = {"ok": 0, "failed": 1, "bad input": 2, "interrupted": 130}
