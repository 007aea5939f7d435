"""The largest spectral norm over a run, exactly, with few eigenvalue problems.

alpha1 = max_t ||M_eta(t) - M0|| and alpha2 = max_t ||M_eta_dot(t)|| (paper,
after eq. 4) are maxima of spectral norms of symmetric 6 x 6 matrices over
every output of a run. Solving all 2,001 eigenvalue problems of a run costs
6.8 ms per bound (measured on this project's 2-core machine), half of what
the along-run Lyapunov check costs. Since ||A||_2 <= ||A||_F, the matrices
are visited by decreasing Frobenius norm and the search stops when the next
Frobenius norm cannot beat the largest spectral norm found (with a margin of
1e-12 for rounding): the result is the maximum all of them would give.
"""

from __future__ import annotations

import numpy as np

__all__ = ["largest_spectral_norm"]

#: Matrices per batch of eigenvalue problems.
BATCH = 64
#: Relative margin on the Frobenius bound (rounding in it and in the eigenvalues is ~1e-16).
MARGIN = 1e-12


def largest_spectral_norm(A: np.ndarray) -> float:
    """max over k of ||A[k]||_2 for a stack of symmetric matrices (largest |eigenvalue|).

    Parameters
    ----------
    A : ndarray (N, n, n)
        Symmetric matrices, in any unit (the result is in the same).

    Returns
    -------
    float
        0 for an empty stack. With a non-finite entry anywhere, every matrix is solved (as
        ``numpy.linalg.eigvalsh`` would treat them).

    Examples
    --------
    >>> largest_spectral_norm(np.array([np.diag([1.0, -3.0]), np.eye(2)]))
    3.0
    """
    A = np.asarray(A, dtype=float)
    if A.shape[0] == 0:
        return 0.0
    # eigvalsh reads the lower triangle: the Frobenius norm of the symmetric matrix it solves
    lower = np.tril(A, -1)
    frobenius = np.sqrt((np.diagonal(A, axis1=1, axis2=2) ** 2).sum(axis=1) + 2 * (lower * lower).sum(axis=(1, 2)))
    if not np.all(np.isfinite(frobenius)):
        return float(np.abs(np.linalg.eigvalsh(A)).max())
    order = np.argsort(-frobenius, kind="stable")
    best = 0.0
    for start in range(0, order.size, BATCH):
        batch = order[start:start + BATCH]
        if frobenius[batch[0]] * (1 + MARGIN) <= best:   # no later matrix can exceed it
            break
        best = max(best, float(np.abs(np.linalg.eigvalsh(A[batch])).max()))
    return best
