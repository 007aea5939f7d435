"""The runtime's exceptions: those of :mod:`auvrac.errors`, under their old import path."""

from auvrac.errors import BuildError, CompilerNotFoundError, ForeignCodeError, StaleCodeError

__all__ = ["StaleCodeError", "ForeignCodeError", "CompilerNotFoundError", "BuildError"]
