"""Decide that a symmetric matrix of expressions is positive (semi-)definite, from its structure.

A gain is shown positive definite when it is (recognised from its entries):

- a matrix declared positive definite (:func:`~auvrac.derive.matrices.positive_definite_matrix`);
- a combination sum_k c_k P_k of declared matrices with every c_k decided
  >= 0 and at least one c_k > 0 on a positive definite P_k, plus a positive
  semi-definite remainder (``3 K``, ``K + K2``, ``K + diag(k)``);
- a matrix whose symbolic Cholesky pivots are all decided > 0 (Sylvester's
  criterion: diagonal matrices of positive symbols, L L^T with L lower
  triangular and a positive diagonal, numeric positive definite matrices);
- the inverse of a matrix shown positive definite (P^-1: x^T P^-1 x = y^T P y
  with y = P^-1 x);
- a congruence Q N Q of a matrix N shown positive definite by a declared
  positive definite Q (invertible, so x^T Q N Q x = (Q x)^T N (Q x) > 0), which
  covers P^2 and P Q P.

A matrix that is not symmetric is definite in the sense a quadratic form
needs (x^T A x > 0) when its symmetric part (A + A^T)/2 is: that part is what
is decided. A product P Q of two definite matrices is not symmetric, and its
symmetric part can be indefinite; it is decided like any other matrix.

A matrix of plain symbols with positive diagonal is not enough: nothing then
bounds its off-diagonal entries, and the verifier refuses it.
"""

from __future__ import annotations

import functools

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


def _cholesky(A: sp.Matrix, facts: Facts, semi: bool, timeout_ms: int = 4000) -> Decision:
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
        d = decide(pivot, "> 0", facts, timeout_ms=timeout_ms)
        if not d.proved:
            return Decision(False, d.refuted, d.engine, f"pivot {k} of its Cholesky factorisation "
                            f"({sp.sstr(pivot)[:100]}) is not shown > 0" + (f": {d.detail}" if d.detail else ""))
        engines.add(d.engine)
        if M.shape[0] == 1:
            break
        row = M[0, 1:]
        M = (M[1:, 1:] - row.T * row / pivot).applyfunc(sp.cancel)
    return Decision(True, False, ", ".join(sorted(engines)), "all Cholesky pivots positive (Sylvester)")


#: Largest size at which inverses and congruences are formed symbolically.
_INVERT_UP_TO = 4


def _inverse(A: sp.Matrix) -> sp.Matrix | None:
    """A^-1 with cancelled entries, or None (too large, singular).

    Through polynomials: A = N / d with d the entries' common denominator, so
    A^-1 = d adj(N) / det(N), each entry one polynomial fraction to cancel (cancelling
    the entries of an elimination's result instead takes minutes at 3 x 3).
    """
    if A.shape[0] > _INVERT_UP_TO or not A.free_symbols:
        return None
    parts = [sp.fraction(sp.cancel(e)) for e in A]
    den = functools.reduce(sp.lcm, [d for _, d in parts], sp.S.One)
    N = A.applyfunc(lambda e: sp.cancel(e * den))
    det = N.det(method="berkowitz")
    if det == 0:
        return None
    return (N.adjugate(method="berkowitz") * den).applyfunc(lambda e: sp.cancel(e / det))


def _by_inverse(A: sp.Matrix, facts: Facts, depth: int) -> Decision | None:
    inverse = _inverse(A)
    if inverse is None:
        return None
    d = prove_definite(inverse, facts, depth=depth - 1)
    return Decision(True, False, d.engine, f"its inverse is positive definite ({d.detail})") if d.proved else None


def _by_congruence(A: sp.Matrix, facts: Facts, depth: int) -> Decision | None:
    for Q, kind in declared_matrices(A.free_symbols):
        if kind != "positive definite" or Q.shape != A.shape:
            continue
        if Q.shape[0] > _INVERT_UP_TO:
            continue
        adj, det = Q.adjugate(method="berkowitz"), Q.det(method="berkowitz")
        N = (adj * A * adj).applyfunc(lambda e, det=det: sp.cancel(e / det**2))    # Q^-1 A Q^-1
        d = prove_definite(N, facts, depth=depth - 1)
        if d.proved:
            name = Q[0, 0].name.rsplit("_", 2)[0]
            return Decision(True, False, d.engine, f"a congruence Q N Q with Q the declared {name} > 0 and N "
                            f"positive definite ({d.detail})")
    return None


def prove_definite(A: sp.Matrix, facts: Facts | None = None, semi: bool = False, depth: int = 1) -> Decision:
    """Decide that a matrix is positive definite (or semi-definite) as a quadratic form's weight.

    Parameters
    ----------
    A : Matrix
        Square, of expressions; a matrix that is not symmetric is judged by its symmetric part.
    facts : Facts, optional
    semi : bool
        Positive semi-definite instead.
    depth : int
        How many inverses and congruences may be nested.

    Returns
    -------
    Decision
        ``detail`` says how (or why not).
    """
    facts = facts or Facts()
    if A.shape[0] != A.shape[1]:
        return Decision(False, True, "", f"it is {A.shape[0]} x {A.shape[1]}, not square")
    if not _symmetric(A):
        d = prove_definite(((A + A.T) / 2).applyfunc(sp.cancel), facts, semi, depth)
        return Decision(d.proved, d.refuted, d.engine, f"it is not symmetric; its symmetric part (A + A^T)/2: "
                        f"{d.detail}")
    declared = declared_definite(A)
    if declared == "positive definite" or (declared and semi):
        return Decision(True, False, "declaration", f"declared {declared}")
    combination = _combination(A, facts, semi)
    if combination is not None and combination.proved:
        return combination
    # Before the pivots (whose signs z3 may spend seconds on): an inverse where the entries are
    # fractions, a congruence where a declared matrix enters non-linearly.
    if depth > 0 and not semi:
        fractions = any(sp.fraction(sp.together(e))[1].free_symbols for e in A)
        attempts = ((_by_inverse,) if fractions else ()) + ((_by_congruence,) if combination is not None else ())
        for attempt in attempts:
            d = attempt(A, facts, depth)
            if d is not None:
                return d
    # Nested inside an inverse or a congruence, pivots of declared matrices' entries are left to a
    # short z3 budget: they are what the structural rules above exist to avoid.
    nested = depth < 1 and combination is not None
    cholesky = _cholesky(A, facts, semi, timeout_ms=300 if nested else 4000)
    if cholesky.proved:
        return cholesky
    return combination if combination is not None else cholesky
