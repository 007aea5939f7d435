"""Matrices of symbols with a declared definiteness (K > 0, Gamma > 0, ...).

A controller's gains are matrices of symbols; what the Lyapunov argument
needs of them (K = K^T > 0, Gamma = Gamma^T > 0) is an assumption of the
problem, declared once here and recorded, so that the verifier can tell a
gain built from declared positive-definite matrices (``3 K``, ``K + K2``)
from one that is not (a matrix of symbols with negative diagonal). The
record is keyed by the matrix's symbols, which SymPy identifies by name and
assumptions.
"""

from __future__ import annotations

import sympy as sp

__all__ = ["positive_definite_matrix", "symmetric_matrix", "declared_definite", "declared_matrices"]

#: Upper-triangle symbols -> (matrix, "positive definite" or "positive semi-definite").
_DECLARED: dict[tuple[sp.Symbol, ...], tuple[sp.Matrix, str]] = {}


def symmetric_matrix(name: str, n: int, positive_diagonal: bool = False) -> sp.Matrix:
    """A symmetric n x n matrix of real symbols ``name_i_j`` (i <= j), with no definiteness declared.

    Parameters
    ----------
    name : str
        prefix of the symbol names
    n : int
        size
    positive_diagonal : bool
        declare the diagonal symbols positive (this alone does not make the matrix definite)
    """
    entries = {}
    for i in range(n):
        for j in range(i, n):
            entries[i, j] = sp.Symbol(f"{name}_{i}_{j}", real=True,
                                      positive=True if (i == j and positive_diagonal) else None)
    return sp.Matrix(n, n, lambda i, j: entries[min(i, j), max(i, j)])


def _key(M: sp.Matrix) -> tuple[sp.Symbol, ...]:
    n = M.shape[0]
    return tuple(M[i, j] for i in range(n) for j in range(i, n))


def positive_definite_matrix(name: str, n: int, semi: bool = False) -> sp.Matrix:
    """A symmetric matrix of symbols declared positive (semi-)definite: an assumption of the problem.

    Parameters
    ----------
    name : str
        prefix of the symbol names (``K`` gives ``K_0_0``, ``K_0_1``, ...)
    n : int
        size
    semi : bool
        declare it positive semi-definite instead

    Returns
    -------
    Matrix
        Its diagonal symbols are positive (nonnegative when ``semi``), as a
        positive (semi-)definite matrix's must be.
    """
    entries = {}
    for i in range(n):
        for j in range(i, n):
            if i == j:
                entries[i, j] = sp.Symbol(f"{name}_{i}_{j}", real=True, nonnegative=True) if semi else \
                    sp.Symbol(f"{name}_{i}_{j}", real=True, positive=True)
            else:
                entries[i, j] = sp.Symbol(f"{name}_{i}_{j}", real=True)
    M = sp.Matrix(n, n, lambda i, j: entries[min(i, j), max(i, j)])
    _DECLARED[_key(M)] = (M, "positive semi-definite" if semi else "positive definite")
    return M


def declared_definite(M: sp.Matrix) -> str | None:
    """The declared definiteness of ``M`` if it is exactly a declared matrix, else None."""
    if not isinstance(M, sp.MatrixBase) or M.shape[0] != M.shape[1]:
        return None
    hit = _DECLARED.get(_key(M))
    if hit is None or hit[0] != M:
        return None
    return hit[1]


def declared_matrices(symbols: set) -> list[tuple[sp.Matrix, str]]:
    """The declared matrices whose symbols all occur in ``symbols``, largest first.

    A declared matrix that is a leading block of another one found (``K`` at n = 2 inside
    ``K`` at n = 6: the same symbols by name) is left out.
    """
    found = [(set(key), M, kind) for key, (M, kind) in _DECLARED.items() if set(key) <= symbols]
    found.sort(key=lambda f: -len(f[0]))
    out = []
    for keys, M, kind in found:
        if any(keys < other for other, _, _ in found):
            continue
        out.append((M, kind))
    return out
