"""Exceptions of the runtime: stale or foreign code, compiler problems."""

from __future__ import annotations

__all__ = ["StaleCodeError", "ForeignCodeError", "CompilerNotFoundError", "BuildError"]


class StaleCodeError(RuntimeError):
    """The generated code does not match the vehicle, controller or CasADi in use."""


class ForeignCodeError(RuntimeError):
    """A generated file differs from what its manifest says (edited by hand or corrupted)."""


class CompilerNotFoundError(RuntimeError):
    """No C compiler was found (``$CC``, ``cc``, ``gcc``, ``clang``)."""


class BuildError(RuntimeError):
    """The C compiler failed; the message carries its stderr."""
