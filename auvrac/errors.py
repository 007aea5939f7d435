"""Exceptions shared by every stage (vehicle files, derivation, generated code, runtime).

Every error names the input that caused it and, where there is one, the fix.
They subclass builtins so that callers can catch ``ValueError`` without
importing auvrac.
"""

from __future__ import annotations

__all__ = ["VehicleFileError", "ModelStructureError"]


class VehicleFileError(ValueError):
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

    def __init__(self, path: str, key: str, problem: str, fix: str) -> None:
        self.path = path
        self.key = key
        self.problem = problem
        self.fix = fix
        where = f"{path}: [{key}]" if key else f"{path}"
        super().__init__(f"{where}: {problem}. Fix: {fix}")


class ModelStructureError(ValueError):
    """A model was asked for something its structure does not contain."""
