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

import contextlib
from collections.abc import Iterator

import numpy as np
import sympy as sp

__all__ = ["positive_definite_matrix", "symmetric_matrix", "declared_definite", "declared_matrices",
           "numeric_declarations", "principal_minors", "declared_blocks"]

#: Upper-triangle symbols -> (matrix, "positive definite" or "positive semi-definite").
_DECLARED: dict[tuple[sp.Symbol, ...], tuple[sp.Matrix, str]] = {}
#: While a declaration is evaluated at numbers (derive/genericity.py): the generator and the digits.
_NUMERIC: list[tuple[np.random.Generator, int]] = []


@contextlib.contextmanager
def numeric_declarations(rng: np.random.Generator, digits: int) -> Iterator[None]:
    """Within: the matrices a law declares are random numbers under their declaration.

    A positive (semi-)definite matrix is then A A^T / n + I/2, a symmetric one has random
    entries (its diagonal positive where declared so): what
    :mod:`~auvrac.derive.genericity` needs to evaluate a declaration at every size without
    multiplying matrices of symbols the law builds for itself (P Q P at p = 12).

    Parameters
    ----------
    rng : numpy.random.Generator
    digits : int
        Precision of the numbers (SymPy Floats).
    """
    _NUMERIC.append((rng, digits))
    try:
        yield
    finally:
        _NUMERIC.pop()


def _numeric(n: int, definite: bool, positive_diagonal: bool) -> sp.Matrix:
    rng, digits = _NUMERIC[-1]
    A = rng.standard_normal((n, n))
    P = A @ A.T / max(n, 1) + 0.5 * np.eye(n) if definite else (A + A.T) / 2
    if positive_diagonal and not definite:
        np.fill_diagonal(P, np.abs(np.diag(P)) + 0.1)
    return sp.Matrix(n, n, lambda i, j: sp.Float(float(P[min(i, j), max(i, j)]), digits))


def principal_minors(M: sp.Matrix, up_to: int = 3) -> list[sp.Expr]:
    """The principal minors of M of order <= ``up_to`` on the indices its entries use (Sylvester: all > 0
    for a positive definite M). For the sign engine, which does not know a declared matrix is definite.

    Parameters
    ----------
    M : Matrix
    up_to : int
    """
    import itertools

    n = M.shape[0]
    out = []
    for k in range(1, min(up_to, n) + 1):
        for idx in itertools.combinations(range(n), k):
            out.append(M.extract(list(idx), list(idx)).det(method="berkowitz"))
    return out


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
    if _NUMERIC:
        return _numeric(n, False, positive_diagonal)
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
    if _NUMERIC:
        return _numeric(n, True, True)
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
    """The declared definiteness of ``M`` if it is exactly a declared matrix, else None.

    Parameters
    ----------
    M : sp.Matrix
    """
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

    Parameters
    ----------
    symbols : set
    """
    found = [(set(key), M, kind) for key, (M, kind) in _DECLARED.items() if set(key) <= symbols]
    found.sort(key=lambda f: -len(f[0]))
    out = []
    for keys, M, kind in found:
        if any(keys < other for other, _, _ in found):
            continue
        out.append((M, kind))
    return out


def declared_blocks(symbols: set) -> list[tuple[sp.Matrix, str]]:
    """The principal blocks of declared matrices on the indices whose off-diagonal entries occur in ``symbols``.

    Each block once (a declared matrix and its leading blocks share their symbols' names), with its
    declared kind; what :meth:`~auvrac.derive.signs.Z3Problem.add_definiteness` constrains.

    Parameters
    ----------
    symbols : set
    """
    out, seen = [], set()
    for M, kind in _DECLARED.values():
        n = M.shape[0]
        idx = sorted({k for i in range(n) for j in range(i + 1, n) if M[i, j] in symbols for k in (i, j)})
        if not idx:
            continue
        block = M.extract(idx, idx)
        marker = tuple(block)
        if marker not in seen:
            seen.add(marker)
            out.append((block, kind))
    return out
