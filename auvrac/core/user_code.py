"""Load a user's Python file that declares a law (``auvrac verify --file``).

Errors in the user's code are reported as :class:`~auvrac.core.errors.UserCodeError`
with the user's own frames only (file, line, the line's text), never a
traceback through auvrac.
"""

from __future__ import annotations

import importlib.util
import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from .errors import UserCodeError

__all__ = ["load_user_module", "call_user"]


def _user_frames(exc: BaseException, path: Path) -> str:
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename).resolve() == path.resolve()]
    if isinstance(exc, SyntaxError) and exc.filename and Path(exc.filename).resolve() == path.resolve():
        text = (exc.text or "").rstrip()
        return f"line {exc.lineno}: {text}" if text else f"line {exc.lineno}"
    if not frames:
        return ""
    last = frames[-1]
    return f"line {last.lineno} in {last.name}: {(last.line or '').strip()}"


def load_user_module(path: str | Path, what: str = "a Python file that defines declare(sig)") -> ModuleType:
    """Import a user's Python file as a module.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file should be, for the messages.

    Raises
    ------
    UserCodeError
        If the file is missing or raises while it is imported (naming the line).
    """
    from auvrac.core.names import check_path_text, shown

    problem = check_path_text(str(path), "Python")
    if problem is not None:
        raise UserCodeError(problem, f"give {what}", file=shown(path))
    file = Path(path)
    try:
        found = file.is_file()
    except OSError as exc:
        raise UserCodeError(f"cannot be read ({exc.strerror})", f"give {what}", file=shown(path)) from None
    if not found:
        raise UserCodeError("no such file", f"give {what}", file=str(path))
    spec = importlib.util.spec_from_file_location(f"auvrac_user_{abs(hash(str(file.resolve())))}", file)
    if spec is None or spec.loader is None:
        raise UserCodeError("cannot be imported as Python", f"give {what} (a .py file)", file=str(path))
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # the user's code: anything can happen (sys.exit too); report it as theirs
        raise _as_user_error(exc, file, "importing it") from None
    return module


def _as_user_error(exc: BaseException, path: Path, doing: str) -> UserCodeError:
    where = _user_frames(exc, path)
    if isinstance(exc, SystemExit):
        what = f"it called sys.exit({exc.code!r}) while {doing}: a law file must not end the program"
    else:
        what = f"{type(exc).__name__} while {doing}: {exc}"
    return UserCodeError(what + (f" ({where})" if where else ""),
                         "correct the file; the error is in its code, not in auvrac", file=str(path))


def call_user(function: Callable, path: str | Path, *args: Any) -> Any:
    """Call a function of the user's file, reporting its errors as the user's.

    Parameters
    ----------
    function : callable
    path : str or Path
        The user's file.
    *args
        Passed to ``function``.
    """
    try:
        return function(*args)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # the user's code: SystemExit and GeneratorExit too are theirs
        raise _as_user_error(exc, Path(path), f"calling {getattr(function, '__name__', 'the function')}") from None
