"""Build named layouts together with the symbols they describe (see :mod:`auvrac.core.layout`)."""

from __future__ import annotations

import sympy as sp

from auvrac.core.layout import Block, Layout

__all__ = ["LayoutBuilder", "symmetric_symbols", "matrix_symbols"]


def symmetric_symbols(name: str, n: int, **assumptions) -> sp.Matrix:
    """A symmetric n x n matrix of real symbols ``name[i][j]`` (i <= j), shared across the diagonal.

    Parameters
    ----------
    name : str
        prefix of the symbol names
    n : int
        size
    """
    entries = {(i, j): sp.Symbol(f"{name}[{i}][{j}]", real=True, **assumptions)
               for i in range(n) for j in range(i, n)}
    return sp.Matrix(n, n, lambda i, j: entries[min(i, j), max(i, j)])


def matrix_symbols(name: str, rows: int, cols: int) -> sp.Matrix:
    """A rows x cols matrix of real symbols ``name[i][j]``.

    Parameters
    ----------
    name : str
        prefix of the symbol names
    rows, cols : int
        shape
    """
    return sp.Matrix(rows, cols, lambda i, j: sp.Symbol(f"{name}[{i}][{j}]", real=True))


class LayoutBuilder:
    """Accumulate named blocks of symbols into one flat vector and its :class:`~auvrac.core.layout.Layout`.

    Parameters
    ----------
    vector : str
        Name of the vector (``"x"``, ``"p"``, ...).
    """

    def __init__(self, vector: str) -> None:
        self.vector = vector
        self._blocks: list[Block] = []
        self._flat: list[sp.Expr] = []

    def add(self, name: str, symbols: sp.Matrix, unit: str = "", description: str = "",
            packing: str = "vector", elements: list[str] | None = None) -> sp.Matrix:
        """Append a block and return its symbols.

        Parameters
        ----------
        name : str
            Block name.
        symbols : Matrix
            A column (``packing="vector"``), a symmetric matrix of shared symbols
            (``"symmetric"``) or any matrix (``"matrix"``, row-major).
        unit, description : str
        packing : str
        elements : list of str, optional
            Names of the flat entries (default ``name[i]`` / ``name[i][j]``).
        """
        rows, cols = symbols.shape
        if packing == "symmetric":
            flat = [symbols[i, j] for i in range(rows) for j in range(i, cols)]
            default = [f"{name}[{i}][{j}]" for i in range(rows) for j in range(i, cols)]
            shape: tuple[int, ...] = (rows, cols)
        elif packing == "matrix":
            flat = [symbols[i, j] for i in range(rows) for j in range(cols)]
            default = [f"{name}[{i}][{j}]" for i in range(rows) for j in range(cols)]
            shape = (rows, cols)
        else:
            flat = list(symbols)
            default = [name] if len(flat) == 1 else [f"{name}[{i}]" for i in range(len(flat))]
            shape = (len(flat),) if len(flat) != 1 else ()
        if any(not s.is_Symbol for s in flat) or len(set(flat)) != len(flat):
            raise ValueError(f"block {name!r}: entries must be distinct symbols")
        if name in {b.name for b in self._blocks}:
            raise ValueError(f"block {name!r} added twice")
        names = list(elements) if elements is not None else default
        if len(names) != len(flat):
            raise ValueError(f"block {name!r}: {len(names)} element names for {len(flat)} entries")
        self._blocks.append(Block(name, len(self._flat), shape, packing, unit, description, tuple(names)))
        self._flat.extend(flat)
        return symbols

    def column(self) -> sp.Matrix:
        """All symbols, in order, as one column."""
        return sp.Matrix(self._flat) if self._flat else sp.zeros(0, 1)

    def layout(self) -> Layout:
        """The layout of :meth:`column`."""
        return Layout(self.vector, tuple(self._blocks))
