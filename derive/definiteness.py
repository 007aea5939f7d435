"""Decide that a symmetric matrix of expressions is positive (semi-)definite, from its structure.

A gain is shown positive definite when it is (recognised from its entries):

- a matrix declared positive definite (:func:`~auvrac.derive.matrices.positive_definite_matrix`);
- a combination sum_k c_k P_k of declared matrices with every c_k decided
  >= 0 and at least one c_k > 0 on a positive definite P_k, plus a positive
  semi-definite remainder (``3 K``, ``K + K2``, ``K + diag(k)``);
- a matrix whose symbolic Cholesky pivots are all decided > 0 (Sylvester's
  criterion: diagonal matrices of positive symbols, L L^T with L lower
  triangular and a positive diagonal, numeric positive definite matrices).

A matrix of plain symbols with positive diagonal is not enough: nothing then
bounds its off-diagonal entries, and the verifier refuses it.
"""

from __future__ import annotations

import sympy as sp

from .matrices import declared_definite, declared_matrices
from .signs import Decision, Facts, decide

__all__ = ["prove_definite"]


def _is_zero(e: sp.Expr) -> bool:
    return sp.expand(e) == 0


def _symmetric(A: sp.Matrix) -> bool:
    n = A.shape[0]
    return all(_is_zero(A[i, j] - A[j, i]) for i in range(n) for j in range(i + 1, n))


def _combination(A: sp.Matrix, facts: Facts, semi: bool) -> Decision | None:
    """A = sum c_k P_k + R with declared P_k; None when A involves no declared matrix."""
    used = declared_matrices(A.free_symbols)
    if not used:
        return None
    n = A.shape[0]
    R = A
    terms = []
    for P, kind in used:
        if P.shape != A.shape:
            continue
        c = sp.diff(R[0, 0], P[0, 0])
        if c.free_symbols & set(P):
            return Decision(False, False, "", f"it is not linear in the declared matrix {P[0, 0]}...")
        R2 = (R - c * P).applyfunc(sp.expand)
        if any(s in set(P) for e in R2 for s in e.free_symbols):
            return Decision(False, False, "", f"its entries are not one multiple of the declared matrix with "
                            f"entries {P[0, 0]}, ...")
        R = R2
        terms.append((c, P, kind))
    if not terms:
        return None
    definite_part = False
    engines = set()
    described = []
    for c, P, kind in terms:
        if _is_zero(c):
            continue
        d = decide(c, "> 0" if (kind == "positive definite" and not semi) else ">= 0", facts)
        if not d.proved:
            d_neg = decide(c, "< 0", facts, smt=False)
            extra = " (it is negative: the matrix is then negative definite)" if d_neg.proved else ""
            return Decision(False, d_neg.proved, d.engine, f"the coefficient {sp.sstr(c)} of the declared "
                            f"{kind} matrix {P[0, 0]}... is not shown > 0{extra}")
        engines.add(d.engine)
        if kind == "positive definite":
            definite_part = True
        described.append(f"{sp.sstr(c)} x {P[0, 0].name.rsplit('_', 2)[0]}")
    if all(_is_zero(e) for e in R):
        remainder_ok = Decision(True, False, "sympy")
    else:
        remainder_ok = prove_definite(R, facts, semi=True)
    if not remainder_ok.proved:
        return Decision(False, False, "", f"after the declared part ({' + '.join(described)}) the remainder "
                        f"{sp.sstr(R)[:120]} is not shown positive semi-definite")
    if not (definite_part or semi):
        rem_pd = prove_definite(R, facts, semi=False) if not all(_is_zero(e) for e in R) else Decision(False)
        if not rem_pd.proved:
            return Decision(False, False, "", "it is a combination of positive semi-definite matrices only")
    _ = n
    return Decision(True, False, ", ".join(sorted(e for e in engines if e)) or "sympy",
                    " + ".join(described) + (" + a positive semi-definite remainder" if not all(
                        _is_zero(e) for e in R) else ""))


def _cholesky(A: sp.Matrix, facts: Facts, semi: bool) -> Decision:
    """Sylvester's criterion through symbolic pivots (positive definite only)."""
    n = A.shape[0]
    if semi:
        diagonal = all(_is_zero(A[i, j]) for i in range(n) for j in range(n) if i != j)
        if diagonal:
            for i in range(n):
                d = decide(A[i, i], ">= 0", facts)
                if not d.proved:
                    return Decision(False, d.refuted, d.engine, f"diagonal entry {i} ({sp.sstr(A[i, i])}) is "
                                    "not shown >= 0")
            return Decision(True, False, "sympy", "diagonal with non-negative entries")
        if not A.free_symbols:
            eig = [complex(v) for v in A.evalf().eigenvals()]
            ok = all(v.real >= -1e-12 for v in eig)
            return Decision(ok, not ok, "numeric", "eigenvalues of a numeric matrix")
    M = A
    engines = set()
    for k in range(n):
        pivot = sp.cancel(M[0, 0])
        d = decide(pivot, "> 0", facts)
        if not d.proved:
            return Decision(False, d.refuted, d.engine, f"pivot {k} of its Cholesky factorisation "
                            f"({sp.sstr(pivot)[:100]}) is not shown > 0" + (f": {d.detail}" if d.detail else ""))
        engines.add(d.engine)
        if M.shape[0] == 1:
            break
        row = M[0, 1:]
        M = (M[1:, 1:] - row.T * row / pivot).applyfunc(sp.cancel)
    return Decision(True, False, ", ".join(sorted(engines)), "all Cholesky pivots positive (Sylvester)")


def prove_definite(A: sp.Matrix, facts: Facts | None = None, semi: bool = False) -> Decision:
    """Decide that a symmetric matrix is positive definite (or semi-definite).

    Parameters
    ----------
    A : Matrix
        Square, of expressions.
    facts : Facts, optional
    semi : bool
        Positive semi-definite instead.

    Returns
    -------
    Decision
        ``detail`` says how (or why not).
    """
    facts = facts or Facts()
    if A.shape[0] != A.shape[1]:
        return Decision(False, True, "", f"it is {A.shape[0]} x {A.shape[1]}, not square")
    if not _symmetric(A):
        return Decision(False, True, "sympy", "it is not symmetric")
    declared = declared_definite(A)
    if declared == "positive definite" or (declared and semi):
        return Decision(True, False, "declaration", f"declared {declared}")
    combination = _combination(A, facts, semi)
    if combination is not None and combination.proved:
        return combination
    cholesky = _cholesky(A, facts, semi)
    if cholesky.proved:
        return cholesky
    return combination if combination is not None else cholesky
