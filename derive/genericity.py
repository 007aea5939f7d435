"""A declaration checked at every size up to the largest shipped vehicle's, at numeric points.

The symbolic obligations are decided at a few sizes (n, p) (:data:`~auvrac.derive.verifier.SIZES`):
the identity exactly, the signs and definiteness from the declared structure.
A declaration is Python, though, and may treat some sizes or some parameters
differently (adapt only the first three parameters, a term that appears for
n = 4 only). :func:`check_every_size` therefore declares the law at every
n = 1..6 and p = 1..12 (nps-auv2 adapts 12) over *numbers*: every signal,
gain and plant quantity a random value under the assumptions (positive
definite matrices A A^T + I/2, positive gains log-normal), the law's own
symbols likewise, and evaluates at that point, to :data:`DIGITS` digits,

- V_dot along the closed loop with the plant (the matrix form, Gamma^-1 of
  the numbers), minus the claimed bound and the remainders of the lemmas:
  zero where the symbolic sizes found an exact identity (a relative residual
  below 10^(10 - DIGITS)), and <= 0 where they found a non-positive slack;
- each remainder <= 0, and the symmetric parts of K and Gamma positive definite;
- that the law reads no plant quantity there (a symbol of the plant's names).

A declaration that fails on numbers (it differentiates by a signal, say) is
declared over symbols at that size instead and evaluated by substitution.
This is a test at one random point per size, not a proof: the proof is the
symbolic sizes'; it is what catches a declaration that is right at those
sizes only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import mpmath
import numpy as np
import sympy as sp

from .binding import bind_to_plant
from .claims import PlantSymbols, claimed_bound
from .controllers import ControllerLaw, Signals, signals
from .decomposition import standard_remainders
from .matrices import declared_matrices, numeric_declarations
from .obligations import plant_like
from .vdot import vdot_matrix_form

__all__ = ["GENERIC_SIZES", "DIGITS", "check_every_size", "numeric_signals", "numeric_plant"]

#: Every (n, p) up to six degrees of freedom and twelve adapted parameters.
GENERIC_SIZES = tuple((n, p) for n in range(1, 7) for p in range(1, 13))
#: Working precision of the evaluation, in decimal digits.
DIGITS = 40


def _f(x: float) -> sp.Float:
    return sp.Float(float(x), DIGITS)


def _column(rng: np.random.Generator, k: int) -> sp.Matrix:
    return sp.Matrix([_f(v) for v in rng.standard_normal(k)]) if k else sp.zeros(0, 1)


def _pd(rng: np.random.Generator, k: int) -> sp.Matrix:
    A = rng.standard_normal((k, k))
    P = A @ A.T / k + 0.5 * np.eye(k)
    return sp.Matrix(k, k, lambda i, j: _f(P[min(i, j), max(i, j)]))


def _positive(rng: np.random.Generator) -> sp.Float:
    return _f(rng.lognormal(0, 0.5))


def _diagonal(rng: np.random.Generator, k: int) -> sp.Matrix:
    """A positive diagonal matrix: Gamma at the numeric sizes (its structure is the symbolic sizes' business,
    and a diagonal one makes p = 12 three times cheaper to evaluate)."""
    return sp.diag(*[_positive(rng) for _ in range(k)]) if k else sp.zeros(0, 0)


def numeric_signals(n: int, p: int, rng: np.random.Generator) -> Signals:
    """The signals of :func:`~auvrac.derive.controllers.signals` as random numbers under the assumptions.

    Parameters
    ----------
    n, p : int
    rng : numpy.random.Generator
    """
    base = signals(n, p)
    gains = {name: _positive(rng) for name in ("gamma_a", "gamma_b", "rho", "delta", "sigma", "c_min", "epsilon",
                                               "width", "proj_eps")}
    return dataclasses.replace(
        base, t=_f(rng.uniform(0.1, 20)), e=_column(rng, n), e_dot=_column(rng, n), eta_des_dot=_column(rng, n),
        eta_des_ddot=_column(rng, n), zeta=sp.Matrix(n, p, lambda i, j: _f(rng.standard_normal())),
        H0=_column(rng, n), g_eta=_column(rng, n), Theta_hat=_column(rng, p), alpha_hat=_positive(rng),
        beta_hat=_positive(rng), sat=_f(rng.uniform(0, 1)), K=_pd(rng, n), M0=_pd(rng, n), Gamma=_diagonal(rng, p),
        K_lin=sp.Matrix(n, 2 * n, lambda i, j: _f(rng.standard_normal())), theta_c=_column(rng, p),
        theta_r=sp.Matrix([_positive(rng) for _ in range(p)]) if p else sp.zeros(0, 1), **gains)


def numeric_plant(n: int, p: int, rng: np.random.Generator, law: ControllerLaw) -> PlantSymbols:
    """Plant quantities as random numbers (Theta_p inside the law's projection box, if it has one).

    Parameters
    ----------
    n, p : int
    rng : numpy.random.Generator
    law : ControllerLaw
        Bound to the numeric signals.
    """
    def sym(k):
        A = rng.standard_normal((k, k)) * 0.1
        A = (A + A.T) / 2
        # the bound on its norm: the Frobenius norm (>= the spectral one), times 1 to 2
        return sp.Matrix(k, k, lambda i, j: _f(A[i, j])), _f(np.linalg.norm(A) * rng.uniform(1, 2))

    Theta = _column(rng, p)
    if law.projection is not None:
        Theta = sp.Matrix([law.sig.theta_c[i] + law.sig.theta_r[i] * _f(rng.uniform(-1, 1)) for i in range(p)])
    (MD, a1), (MDdot, a2) = sym(n), sym(n)
    Delta = rng.standard_normal(n)
    return PlantSymbols(M_Delta=MD, M_Delta_dot=MDdot, Theta=Theta, d=_column(rng, n),
                        Delta=sp.Matrix([_f(v) for v in Delta]), eta_dd=sp.zeros(n, 1), alpha1=a1, alpha2=a2,
                        alpha=max(a1, a2), beta=_f(np.linalg.norm(Delta) * rng.uniform(1, 2)))


def _own_values(law: ControllerLaw, numeric: Signals, rng: np.random.Generator) -> dict:
    """Values for the symbols left in the law: the verifier's own by name, the law's own at random."""
    canonical = signals(numeric.n, numeric.p)
    by_symbol = {}
    for f in dataclasses.fields(Signals):
        a, b = getattr(canonical, f.name), getattr(numeric, f.name)
        if isinstance(a, sp.MatrixBase):
            by_symbol |= {x: y for x, y in zip(a, b, strict=True) if isinstance(x, sp.Symbol)}
        elif isinstance(a, sp.Symbol):
            by_symbol[a] = b
    left = set()
    for e in (*law.expressions(), law.c, *law.sig.K, *law.sig.Gamma, *law.sig.gains(), *law.sig.theta_c,
              *law.sig.theta_r):
        left |= sp.sympify(e).free_symbols
    values = {}
    for M, _ in declared_matrices(left - set(by_symbol)):    # the law's own declared matrices: definite
        P = _pd(rng, M.shape[0])
        values |= {M[i, j]: P[i, j] for i in range(M.shape[0]) for j in range(M.shape[0])}
    for s in sorted(left - set(values), key=lambda s: s.name):
        if s in by_symbol:
            values[s] = by_symbol[s]
        elif s.is_positive or s.is_nonnegative:
            values[s] = _positive(rng)
        elif s.is_negative or s.is_nonpositive:
            values[s] = -_positive(rng)
        else:
            values[s] = _f(rng.standard_normal())
    return values


def _substituted(law: ControllerLaw, values: dict) -> ControllerLaw:
    if not values:
        return law
    sub = lambda e: sp.sympify(e).xreplace(values) if e is not None else None  # noqa: E731
    mat = lambda m: m.xreplace(values)  # noqa: E731
    sig = law.sig
    gains = {name: sub(getattr(sig, name)) for name in ("gamma_a", "gamma_b", "rho", "delta", "sigma", "c_min",
                                                         "epsilon", "width", "proj_eps")}
    sig = dataclasses.replace(sig, K=mat(sig.K), Gamma=mat(sig.Gamma), K_lin=mat(sig.K_lin),
                              theta_c=mat(sig.theta_c), theta_r=mat(sig.theta_r), **gains)
    return dataclasses.replace(law, sig=sig, tau_eta=mat(law.tau_eta), Theta_hat_dot=mat(law.Theta_hat_dot),
                               alpha_hat_dot=sub(law.alpha_hat_dot), beta_hat_dot=sub(law.beta_hat_dot),
                               c=sub(law.c), c_floor=sub(law.c_floor), dead_zone_alpha=sub(law.dead_zone_alpha),
                               dead_zone_beta=sub(law.dead_zone_beta), claim_extra=law.claim_extra)


def _declared_at(declared: Callable, n: int, p: int, numeric: Signals, rng: np.random.Generator) -> ControllerLaw:
    """The law over the numbers (its own declared matrices numbers too); over symbols, substituted,
    if the declaration cannot take numbers."""
    try:
        with numeric_declarations(rng, DIGITS):
            return declared(numeric)
    except Exception:                                         # noqa: BLE001 - numbers it cannot take
        return declared(signals(n, p))


def _value(e, values: dict) -> sp.Float:
    """A number: the law's own symbols (in claim_extra's lemmas, say) given their values first."""
    return sp.N(sp.sympify(e).xreplace(values), DIGITS)


def _inverse(G: sp.Matrix) -> sp.Matrix:
    """G^-1 of a matrix of numbers, in DIGITS digits (mpmath: SymPy's elimination on Floats is 50 times slower)."""
    if G.shape[0] == 0:
        return sp.zeros(0, 0)
    if G.is_diagonal():
        return sp.diag(*[1 / G[i, i] for i in range(G.shape[0])])
    with mpmath.workdps(DIGITS):
        inv = mpmath.inverse(mpmath.matrix([[mpmath.mpf(sp.Float(x, DIGITS)) for x in row] for row in G.tolist()]))
        return sp.Matrix(G.shape[0], G.shape[1], lambda i, j: sp.Float(inv[i, j], DIGITS))


def _definite(M: sp.Matrix) -> bool:
    A = np.array(M.evalf(17).tolist(), dtype=float)
    return A.size == 0 or bool(np.linalg.eigvalsh((A + A.T) / 2).min() > 0)


def check_at(declared: Callable, n: int, p: int, rng: np.random.Generator, slack: bool) -> str:
    """'' if the law passes at (n, p) at one random point, else what fails there.

    Parameters
    ----------
    declared : callable
        ``declared(sig) -> ControllerLaw``.
    n, p : int
    rng : numpy.random.Generator
    slack : bool
        Whether the symbolic sizes found a non-positive slack (then V_dot - bound - remainders <= 0
        is what must hold, not = 0).
    """
    numeric = numeric_signals(n, p, rng)
    raw = _declared_at(declared, n, p, numeric, rng)
    if not isinstance(raw, ControllerLaw) or raw.tau_eta.shape != (n, 1) or raw.Theta_hat_dot.shape != (p, 1):
        return "the declaration does not return a law of that size"
    values = _own_values(raw, numeric, rng)
    plant_read = sorted(s.name for s in values if plant_like(s))
    if plant_read:
        return f"the law reads {', '.join(plant_read)}, the plant's"
    law = bind_to_plant(_substituted(raw, values), numeric)
    if not (_definite(law.sig.K) and _definite(law.sig.Gamma)):
        return "K or Gamma is not positive definite at the point"
    plant = numeric_plant(n, p, rng, law)
    G_inv = _inverse(law.sig.Gamma)
    remainders = standard_remainders(law, plant)
    if law.claim_extra is not None:
        remainders += list(law.claim_extra(law, plant)[1])
    Vdot = _value(vdot_matrix_form(law, plant, Gamma_inv=G_inv), values)
    bound = _value(claimed_bound(law, plant).bound, values)
    rems = [_value(r.remainder, values) for r in remainders]
    scale = abs(Vdot) + abs(bound) + sum(abs(r) for r in rems) + sp.Float(1e-30, DIGITS)
    tol = scale * sp.Float(10, DIGITS) ** (10 - DIGITS)
    worst = max(rems, default=sp.S.Zero)
    if worst > tol:
        return f"a lemma's remainder is {float(worst):.3g} > 0 there"
    residual = Vdot - bound - sum(rems, sp.S.Zero)
    if abs(residual) <= tol or (slack and residual <= tol):
        return ""
    return (f"V_dot - bound - remainders = {float(residual):.3g} (V_dot - bound = {float(Vdot - bound):.3g}), "
            f"not {'<= ' if slack else ''}0, at a point where it is {'<= ' if slack else ''}0 at the symbolic sizes")


#: The declaration, for the forked processes of :func:`check_every_size` (a closure need not pickle).
_FORKED: list = []


def _check_sizes(job: tuple) -> tuple[str, tuple]:
    """('' or the problem, the size it is at) over a list of sizes, with its own generator."""
    sizes, slack, seed = job
    declared = _FORKED[-1]
    rng = np.random.default_rng(seed)
    for n, p in sizes:
        problem = check_at(declared, n, p, rng, slack)
        if problem:
            return problem, (n, p)
    return "", ()


def check_every_size(declared: Callable, slack: bool, seed: int = 0, sizes: tuple = GENERIC_SIZES,
                     workers: int = 1) -> tuple[bool, str]:
    """The declaration at every size of ``sizes``, one numeric point each; (passed, detail).

    Parameters
    ----------
    declared : callable
        ``declared(sig) -> ControllerLaw``.
    slack : bool
        See :func:`check_at`.
    seed : int
    sizes : tuple of (int, int)
    workers : int
        Processes (forked; each takes every ``workers``-th size, with a generator of its own).
    """
    chunks = [(tuple(sizes[k::workers]), slack, seed * 1000 + k) for k in range(max(1, workers))]
    _FORKED.append(declared)
    try:
        if workers > 1:
            import multiprocessing
            import os

            from auvrac.core.processes import die_with_parent

            with multiprocessing.get_context("fork").Pool(workers, die_with_parent, (os.getpid(),)) as pool:
                results = pool.map(_check_sizes, chunks)
        else:
            results = [_check_sizes(chunks[0])]
    finally:
        _FORKED.pop()
    failed = sorted((size, problem) for problem, size in results if problem)
    if failed:
        (n, p), problem = failed[0]
        return False, f"at n={n}, p={p}: {problem}"
    return True, (f"declared at every n = 1..{max(n for n, _ in sizes)}, p = 1..{max(p for _, p in sizes)} over "
                  f"random numbers: V_dot = bound + remainders{' + a slack <= 0' if slack else ''} to "
                  f"{DIGITS - 10} digits, every remainder <= 0, K and Gamma definite, no plant quantity read, at each")
