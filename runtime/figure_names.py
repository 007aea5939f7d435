"""The names of a run's figures, importable without matplotlib (the command line's help lists them).

:data:`auvrac.runtime.run_figures.FIGURES` maps each to what draws it.
"""

from __future__ import annotations

__all__ = ["FIGURE_NAMES", "CONDITIONAL_FIGURES"]

#: The figure set of a run, in the order they are drawn: ``NAME-<name>.png``.
FIGURE_NAMES = ("pose", "errors", "forces", "estimates", "lyapunov", "path3d", "guidance", "sea")
#: The figures drawn by default only for the runs they are about (a guided run; a run in waves).
CONDITIONAL_FIGURES = ("guidance", "sea")
