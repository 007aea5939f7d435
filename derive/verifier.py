"""Symbolic verification of a controller's Lyapunov bound (paper Theorems 1, 2, Remark 5).

For a declared :class:`~auvrac.derive.controllers.ControllerLaw` the verifier

1. forms V (paper eq. 11, or U = V + beta_tilde^2/(2 gamma_b), eq. 24) and
   checks that it is positive definite in the errors;
2. derives V_dot along the closed loop by the chain rule (e -> e_dot,
   e_dot -> eta_des_ddot - eta_dd, M_Delta -> M_Delta_dot, the hats -> their
   declared update laws) and eliminates eta_dd with the plant, eq. (5)/(20),
   M_eta eta_dd = tau_eta + d - H0 - zeta Theta_p - H_Delta, using a
   multiplier it finds and checks exactly (eta_dd must vanish identically);
3. decomposes V_dot = claimed bound + remainders, each remainder an instance
   of a named lemma (:mod:`auvrac.derive.lemmas`), and checks the identity
   exactly with SymPy;
4. searches for counterexamples to V_dot <= bound: seeded random points
   satisfying the assumptions, then a local maximisation of V_dot - bound.

The plant is written with explicit symbols: 6-vectors and 6x6 matrices for
M0, M_Delta, M_Delta_dot, d, H_Delta, K; zeta is 6 x p and Gamma p x p with a
small p (the argument does not depend on p; Gamma^-1 is then explicit).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from .controllers import ControllerLaw, norm, symbol_column
from .lemmas import LemmaInstance, cauchy_schwarz, fraction_bound, rayleigh

__all__ = ["PlantSymbols", "Certificate", "StepResult", "plant_symbols", "verify", "VERIFY_P"]

#: Number of adapted parameters in the verification (the proof is the same for any p).
VERIFY_P = 2
#: Residuals larger than this (operations) are not brought to a common denominator: they
#: are reported as failing, and the counterexample search shows the failure concretely.
TOGETHER_LIMIT = 3000


def _sym_matrix(name: str, n: int) -> sp.Matrix:
    s = {}
    for i in range(n):
        for j in range(i, n):
            s[i, j] = sp.Symbol(f"{name}_{i}{j}", real=True)
    return sp.Matrix(n, n, lambda i, j: s[min(i, j), max(i, j)])


@dataclass(frozen=True)
class PlantSymbols:
    """Symbols of the perturbed plant, eq. (4), (5), (20), (21).

    Attributes
    ----------
    M_Delta, M_Delta_dot : Matrix (n, n)
        Symmetric, ||M_Delta|| <= alpha1, ||M_Delta_dot|| <= alpha2.
    Theta : Matrix (p, 1)
    d : Matrix (n, 1)
        Equivalent disturbance d = d_eta - g_eta (Theorem 1).
    Delta : Matrix (n, 1)
        Lumped uncertainty H_Delta - d, ||Delta|| <= beta (Theorem 2).
    eta_dd : Matrix (n, 1)
    alpha1, alpha2, beta : Symbol
        Bounds; alpha = max(alpha1, alpha2) is the symbol ``alpha``.
    alpha : Symbol
    """

    M_Delta: sp.Matrix
    M_Delta_dot: sp.Matrix
    Theta: sp.Matrix
    d: sp.Matrix
    Delta: sp.Matrix
    eta_dd: sp.Matrix
    alpha1: sp.Symbol
    alpha2: sp.Symbol
    alpha: sp.Symbol
    beta: sp.Symbol


def plant_symbols(n: int = 6, p: int = VERIFY_P) -> PlantSymbols:
    """Fresh plant symbols.

    Parameters
    ----------
    n : int
        degrees of freedom
    p : int
        number of adapted parameters
    """
    col = symbol_column
    return PlantSymbols(M_Delta=_sym_matrix("MD", n), M_Delta_dot=_sym_matrix("MDdot", n),
                        Theta=col("Theta", p), d=col("d", n), Delta=col("Delta", n), eta_dd=col("eta_dd", n),
                        alpha1=sp.Symbol("alpha1", nonnegative=True),
                        alpha2=sp.Symbol("alpha2", nonnegative=True),
                        alpha=sp.Symbol("alpha", nonnegative=True), beta=sp.Symbol("beta", nonnegative=True))


@dataclass
class StepResult:
    """One step of a certificate."""

    step: str
    passed: bool
    detail: str
    lemma: str = ""


@dataclass
class Certificate:
    """Outcome of :func:`verify` for one law.

    Attributes
    ----------
    law : str
    errata : tuple of str
    claim : str
        The claimed bound, as text.
    steps : list of StepResult
    counterexample : dict or None
        A concrete point (name -> value) where V_dot exceeds the bound.
    margin : float
        Largest V_dot - bound found by the search (<= round-off when the claim holds).
    seconds : float
    """

    law: str
    errata: tuple[str, ...]
    claim: str
    steps: list[StepResult] = field(default_factory=list)
    counterexample: dict | None = None
    margin: float = float("nan")
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        """True when every step passed and no counterexample was found."""
        return all(s.passed for s in self.steps) and self.counterexample is None

    def to_dict(self) -> dict:
        """JSON-able form."""
        return {"law": self.law, "errata": list(self.errata), "claim": self.claim, "passed": self.passed,
                "steps": [vars(s) for s in self.steps], "counterexample": self.counterexample,
                "margin": self.margin, "seconds": self.seconds}


def _dot(a, b):
    return (a.T * b)[0]


def _inverse_2x2_or_general(G: sp.Matrix) -> sp.Matrix:
    return G.adjugate() / G.det()


@dataclass
class _Problem:
    law: ControllerLaw
    plant: PlantSymbols
    V: sp.Expr
    weights: list
    Vdot: sp.Expr
    bound: sp.Expr
    claim: str
    remainders: list[LemmaInstance]
    S_r_true: sp.Matrix


def _build(law: ControllerLaw, plant: PlantSymbols) -> tuple[_Problem, list[StepResult]]:
    sig = law.sig
    steps: list[StepResult] = []
    S = law.S
    S_r_true = sig.eta_des_ddot + sig.e_dot            # from the dynamics: M_eta S_dot = M_eta S_r - M_eta eta_dd
    M_eta = sig.M0 + plant.M_Delta
    printed_gamma = "gamma_update" in law.errata
    Gamma_V = sig.Gamma  # printed: the law's own Gamma is negative definite
    Gi = _inverse_2x2_or_general(Gamma_V)
    th_t = plant.Theta - sig.Theta_hat
    a_t = plant.alpha - sig.alpha_hat
    b_t = plant.beta - sig.beta_hat
    weights = [("e", "K"), ("S", "M_eta"), ("alpha_tilde", "1/(2 gamma_a)"),
               ("Theta_tilde", "Gamma^-1 (printed: Gamma < 0)" if printed_gamma else "Gamma^-1")]
    V = (_dot(sig.e, sig.K * sig.e) + sp.Rational(1, 2) * _dot(S, M_eta * S) + a_t**2 / (2 * sig.gamma_a)
         + sp.Rational(1, 2) * _dot(th_t, Gi * th_t))
    if law.uses_beta:
        V += b_t**2 / (2 * sig.gamma_b)
        weights.append(("beta_tilde", "1/(2 gamma_b)"))

    # --- step 1: V positive definite (each block's weight) ---
    rng = np.random.default_rng(0)
    p = sig.p
    A = rng.standard_normal((p, p))
    Gn = A @ A.T + 0.1 * np.eye(p)
    W = -np.linalg.inv(Gn) if printed_gamma else np.linalg.inv(Gn)
    eig = np.linalg.eigvalsh(W)
    if eig.min() <= 0:
        v = np.linalg.eigh(W)[1][:, 0]
        steps.append(StepResult("V positive definite", False,
                                "the weight of Theta_tilde^T W Theta_tilde is W = Gamma^-1 with Gamma < 0 as "
                                f"printed: at Gamma = {np.array2string(-Gn, precision=3)} (negative definite) and "
                                f"Theta_tilde = {np.array2string(v, precision=3)}, V = {eig.min() / 2:.3g} < 0 with "
                                "every other error zero; V is not a Lyapunov function",
                                "definiteness of a quadratic form"))
    else:
        steps.append(StepResult("V positive definite", True,
                                "V = e^T K e + 1/2 S^T M_eta S + alpha_tilde^2/(2 gamma_a) + 1/2 Theta_tilde^T "
                                "Gamma^-1 Theta_tilde" + (" + beta_tilde^2/(2 gamma_b)" if law.uses_beta else "")
                                + ": K, M_eta, Gamma > 0 and gamma_a, gamma_b > 0 by assumption",
                                "definiteness of a quadratic form"))

    # --- step 2: V_dot by the chain rule, eta_dd eliminated with the plant ---
    rates = {}
    for i in range(sig.n):
        rates[sig.e[i]] = sig.e_dot[i]
        rates[sig.e_dot[i]] = sig.eta_des_ddot[i] - plant.eta_dd[i]
    for i in range(sig.n):
        for j in range(i, sig.n):
            rates[plant.M_Delta[i, j]] = plant.M_Delta_dot[i, j]
    rates[sig.alpha_hat] = law.alpha_hat_dot
    rates[sig.beta_hat] = law.beta_hat_dot if law.uses_beta else sp.S.Zero
    free = V.free_symbols
    unknown_time = [s for s in free if s not in rates and s not in _constants(law, plant)
                    and s not in set(sig.Theta_hat)]
    if unknown_time:
        raise ValueError(f"V depends on {unknown_time}, whose time derivative is not declared")
    Vdot = sum((sp.diff(V, x) * xdot for x, xdot in rates.items() if x in free), sp.S.Zero)
    # Theta_hat terms: r . Theta_hat_dot = (r Gamma)(Gamma^-1 Theta_hat_dot), each factor cancelled
    # exactly, so that Gamma^-1 Gamma leaves no rational remainder (p x p, explicit inverse).
    r = sp.Matrix([[sp.diff(V, th) for th in sig.Theta_hat]])
    left = (r * Gamma_V).applyfunc(sp.cancel)
    right = (Gi * law.Theta_hat_dot).applyfunc(sp.cancel)
    Vdot += (left * right)[0]
    if law.uses_beta:
        F = law.tau_eta - plant.Delta - sig.H0 - sig.zeta * plant.Theta      # eq. 20-21
    else:
        F = law.tau_eta + plant.d - sig.H0 - sig.zeta * plant.Theta         # eq. 5
    coeff = sp.Matrix([sp.diff(Vdot, a) for a in plant.eta_dd])             # row of eta_dd coefficients
    at_identity = {**{sig.M0[i, j]: (1 if i == j else 0) for i in range(sig.n) for j in range(sig.n)},
                   **{plant.M_Delta[i, j]: 0 for i in range(sig.n) for j in range(sig.n)}}
    lam = -coeff.subs(at_identity)
    residual = sp.expand(coeff.T + lam.T * M_eta)
    if any(r != 0 for r in residual):
        raise ValueError("V_dot is not of the form lambda^T M_eta eta_dd: the plant cannot be substituted")
    Vdot = sp.expand(Vdot + (lam.T * (M_eta * plant.eta_dd - F))[0])
    if any(sp.diff(Vdot, a) != 0 for a in plant.eta_dd):
        raise ValueError("eta_dd did not vanish from V_dot")
    same = all(sp.expand(lam[i] - S[i]) == 0 for i in range(sig.n))
    steps.append(StepResult("V_dot along the closed loop", True,
                            "chain rule over e, e_dot, M_Delta and the declared update laws; eta_dd eliminated "
                            "with the plant M_eta eta_dd = " + ("tau_eta - Delta - H0 - zeta Theta_p (eq. 20, 21)"
                                                                if law.uses_beta else
                                                                "tau_eta + d - H0 - zeta Theta_p (eq. 5)")
                            + f"; multiplier found: lambda {'= S' if same else '(not S)'}, checked exactly",
                            "chain rule"))

    # --- the claim and the lemma instances ---
    c_true = sig.delta * sp.exp(-sig.sigma * sig.t)
    nS, nSr = norm(S), norm(S_r_true)
    base = -_dot(sig.e, sig.K * sig.e) - _dot(sig.e_dot, sig.K * sig.e_dot)
    if law.uses_beta:
        bound = base + 2 * c_true
        claim = "U_dot <= -e^T K e - e_dot^T K e_dot + 2 c(t), c(t) = delta exp(-sigma t)   (eq. 28)"
    else:
        rho = sig.rho
        sq = S + rho * plant.d
        bound = base - _dot(sq, sq) / (2 * rho) + rho * _dot(plant.d, plant.d) / 2 + c_true
        claim = ("V_dot <= -e^T K e - e_dot^T K e_dot - (S + rho d)^T (S + rho d)/(2 rho) + rho ||d||^2/2 + c(t), "
                 "c(t) = delta exp(-sigma t)   (eq. 16)")
    remainders = [
        cauchy_schwarz(S, plant.M_Delta, S_r_true, plant.alpha, nS, nSr,
                       "||M_Delta|| <= alpha1 <= alpha"),
        rayleigh(S, plant.M_Delta_dot, plant.alpha, nS, sp.Rational(1, 2), "||M_Delta_dot|| <= alpha2 <= alpha"),
        fraction_bound(sig.alpha_hat * nS * nSr, law.c),
    ]
    if law.uses_beta:
        remainders += [cauchy_schwarz(S, None, plant.Delta, plant.beta, nS, None, "||Delta|| <= beta"),
                       fraction_bound(sig.beta_hat * nS, law.c)]
    if law.dead_zone_beta is not None:
        w = law.dead_zone_beta
        bound = bound + (1 - w) * b_t * nS
        claim += "; with the dead zone: + (1 - w(||e||)) beta_tilde ||S||, which is 0 outside it (w = 1)"
    if law.claim_extra is not None:
        extra_bound, extra_remainders = law.claim_extra(law, plant)
        bound = bound + extra_bound
        remainders += list(extra_remainders)
        claim += f"; declared with the law: + {sp.sstr(extra_bound)}"
    if law.dead_zone_alpha is not None:
        w = law.dead_zone_alpha
        bound = bound + (1 - w) * a_t * ((S.T * S)[0] / 2 + nS * nSr)
        claim += "; alpha dead zone: + (1 - w) alpha_tilde (||S||^2/2 + ||S|| ||S_r||)"
    return _Problem(law, plant, V, weights, Vdot, bound, claim, remainders, S_r_true), steps


def _constants(law: ControllerLaw, plant: PlantSymbols) -> set:
    sig = law.sig
    out = set(sig.K) | set(sig.M0) | set(sig.Gamma) | set(sig.gains()) | {plant.alpha, plant.beta}
    out |= set(plant.Theta)
    return out


def _identity(prob: _Problem) -> tuple[bool, str]:
    total = prob.bound + sum((r.remainder for r in prob.remainders), sp.S.Zero)
    residual = sp.expand(prob.Vdot - total)
    if residual != 0 and sp.count_ops(residual) < TOGETHER_LIMIT:
        # Equal fractions cancel under expand; only what is left needs a common denominator.
        residual = sp.expand(sp.together(residual).as_numer_denom()[0])
    if residual == 0:
        return True, "V_dot - bound - sum(remainders) = 0 identically"
    sig = prob.law.sig
    S_sym = sp.Matrix(sp.symbols(f"S0:{sig.n}", real=True))
    in_S = sp.expand(sp.expand(prob.Vdot - total).xreplace(
        {sig.e_dot[i]: S_sym[i] - sig.e[i] for i in range(sig.n)}))
    text = sp.sstr(in_S if sp.count_ops(in_S) < 400 else sp.factor_terms(in_S))
    return False, (f"V_dot - bound - sum(remainders) is not 0; with e_dot = S - e it is {text[:500]}"
                   + (" ..." if len(text) > 500 else ""))


# ----------------------------------------------------------------------------- counterexamples

def _sample(prob: _Problem, rng: np.random.Generator, N: int) -> dict:
    """N random points satisfying the assumptions, as arrays per symbol."""
    plant, sig = prob.plant, prob.law.sig
    n, p = sig.n, sig.p
    vals: dict = {}

    def spd(k, shift):
        A = rng.standard_normal((N, k, k))
        return np.einsum("nij,nkj->nik", A, A) + shift * np.eye(k)

    def put_matrix(Msym, arr):
        for i in range(Msym.shape[0]):
            for j in range(i, Msym.shape[1]):
                vals[Msym[i, j]] = arr[:, i, j]

    put_matrix(sig.K, spd(n, 0.1))
    put_matrix(sig.M0, spd(n, 1.0))
    put_matrix(sig.Gamma, spd(p, 0.1))
    a1 = np.abs(rng.lognormal(0, 1, N))
    a2 = np.abs(rng.lognormal(0, 1, N))

    def sym_with_norm(bound):
        A = rng.standard_normal((N, n, n))
        A = (A + A.transpose(0, 2, 1)) / 2
        spectral = np.abs(np.linalg.eigvalsh(A)).max(axis=1)
        return A * (bound * rng.uniform(0, 1, N) / spectral)[:, None, None]

    put_matrix(plant.M_Delta, sym_with_norm(a1))
    put_matrix(plant.M_Delta_dot, sym_with_norm(a2))
    vals[plant.alpha1], vals[plant.alpha2] = a1, a2
    vals[plant.alpha] = np.maximum(a1, a2)
    beta = np.abs(rng.lognormal(0, 1, N))
    vals[plant.beta] = beta
    Delta = rng.standard_normal((N, n))
    Delta *= (beta * rng.uniform(0, 1, N) / np.linalg.norm(Delta, axis=1))[:, None]
    for i in range(n):
        vals[plant.Delta[i]] = Delta[:, i]
    for vec in (sig.e, sig.e_dot, sig.eta_des_dot, sig.eta_des_ddot, sig.H0, plant.d):
        scale = rng.lognormal(0, 1, N)
        for s in vec:
            vals[s] = rng.standard_normal(N) * scale
    for s in list(sig.zeta) + list(sig.Theta_hat) + list(plant.Theta):
        vals[s] = rng.standard_normal(N) * 2
    vals[sig.alpha_hat] = np.abs(rng.lognormal(0, 1.5, N))
    vals[sig.beta_hat] = np.abs(rng.lognormal(0, 1.5, N))
    for g in (sig.gamma_a, sig.gamma_b, sig.rho, sig.delta, sig.sigma, sig.epsilon, sig.width):
        vals[g] = rng.lognormal(0, 1, N)
    vals[sig.t] = rng.uniform(0, 20, N)
    for s in plant.eta_dd:
        vals[s] = np.zeros(N)
    return vals


def _search(prob: _Problem, points: int, seed: int, climb: int) -> tuple[float, dict | None]:
    f_expr = prob.Vdot - prob.bound
    scale_expr = sum((abs(r.remainder) for r in prob.remainders), sp.S.Zero) + abs(prob.bound)
    symbols = sorted(f_expr.free_symbols | scale_expr.free_symbols | set(prob.plant.eta_dd),
                     key=lambda s: s.name)
    f = sp.lambdify(symbols, f_expr, "numpy", cse=True)
    g = sp.lambdify(symbols, scale_expr, "numpy", cse=True)
    rng = np.random.default_rng(seed)
    vals = _sample(prob, rng, points)
    for s in symbols:  # symbols a user's law brings: sampled by their assumptions
        if s not in vals:
            if s.is_positive:
                vals[s] = rng.lognormal(0, 1, points)
            elif s.is_nonnegative:
                vals[s] = np.abs(rng.lognormal(0, 1, points))
            else:
                vals[s] = rng.standard_normal(points)
    state = list(vals)  # everything sampled, including bounds that f does not contain

    def evaluate(v):
        with np.errstate(all="ignore"):
            val = np.asarray(f(*[v[s] for s in symbols]), dtype=float) * np.ones(points)
            sc = np.asarray(g(*[v[s] for s in symbols]), dtype=float) * np.ones(points)
        return val, sc

    val, sc = evaluate(vals)
    rel = val / (sc + 1e-300)
    # Local maximisation: keep the best points and climb by resampling the free vectors nearby,
    # re-imposing the assumptions (norm bounds, positivity) by construction.
    for it in range(climb):
        trial_all = _sample(prob, np.random.default_rng(seed + 1 + it), points)
        mix = {}
        keep = rel >= np.quantile(rel, 0.9)
        for s in state:
            base = vals[s]
            new = trial_all.get(s, base)
            choose = rng.uniform(size=points) < 0.3
            mix[s] = np.where(keep & ~choose, base, np.where(keep, 0.7 * base + 0.3 * new, new))
        _impose(prob, mix)
        v2, s2 = evaluate(mix)
        r2 = v2 / (s2 + 1e-300)
        better = r2 > rel
        for s in state:
            vals[s] = np.where(better, mix[s], vals[s])
        rel = np.where(better, r2, rel)
        val = np.where(better, v2, val)
    k = int(np.nanargmax(rel))
    margin = float(rel[k])
    if margin > 1e-9:
        point = {s.name: float(vals[s][k]) for s in symbols}
        point["V_dot - bound"] = float(val[k])
        return margin, point
    return margin, None


def _impose(prob: _Problem, v: dict) -> None:  # noqa: C901
    """Re-impose the assumptions after mixing two samples (norm bounds, alpha = max)."""
    plant, n = prob.plant, prob.law.sig.n
    for M, bound_sym in ((plant.M_Delta, plant.alpha1), (plant.M_Delta_dot, plant.alpha2)):
        A = np.stack([np.stack([v[M[i, j]] for j in range(n)], -1) for i in range(n)], -2)
        norms = np.abs(np.linalg.eigvalsh(A)).max(axis=1)  # spectral norm of a symmetric matrix
        factor = np.minimum(1.0, v[bound_sym] / np.maximum(norms, 1e-300))
        for i in range(n):
            for j in range(i, n):
                v[M[i, j]] = v[M[i, j]] * factor
    v[plant.alpha] = np.maximum(v[plant.alpha1], v[plant.alpha2])
    D = np.stack([v[s] for s in plant.Delta], -1)
    factor = np.minimum(1.0, v[plant.beta] / np.maximum(np.linalg.norm(D, axis=1), 1e-300))
    for s in plant.Delta:
        v[s] = v[s] * factor


def _with_nonnegative_estimates(law: ControllerLaw) -> ControllerLaw:
    import dataclasses

    sig = law.sig
    a, b = sp.Symbol("alpha_hat", nonnegative=True), sp.Symbol("beta_hat", nonnegative=True)
    rep = {sig.alpha_hat: a, sig.beta_hat: b}
    fix = lambda e: e.xreplace(rep) if e is not None else None  # noqa: E731
    sig2 = dataclasses.replace(sig, alpha_hat=a, beta_hat=b)
    return dataclasses.replace(law, sig=sig2, S=fix(law.S), S_r=fix(law.S_r), c=fix(law.c), tau_a=fix(law.tau_a),
                               tau_s=fix(law.tau_s), tau_eta=fix(law.tau_eta), Theta_hat_dot=fix(law.Theta_hat_dot),
                               alpha_hat_dot=fix(law.alpha_hat_dot), beta_hat_dot=fix(law.beta_hat_dot),
                               dead_zone_beta=fix(law.dead_zone_beta), dead_zone_alpha=fix(law.dead_zone_alpha))


def verify_declaration(declared, points: int = 10_000, seed: int = 0, source: str = "") -> Certificate:
    """Verify the law ``declared(sig)`` returns."""
    from .controllers import signals
    return verify(declared(signals(6, VERIFY_P)), points=points, seed=seed)


def verify_registered(jobs, points: int = 10_000, seed: int = 0, workers: int | None = None) -> list:
    """Verify registered laws: jobs of (name, errata)."""
    from .controllers import declare, signals
    return [verify(declare(name, signals(6, VERIFY_P), errata), points=points, seed=seed) for name, errata in jobs]


def verify(law: ControllerLaw, points: int = 10_000, seed: int = 0, climb: int = 20,
           plant: PlantSymbols | None = None) -> Certificate:
    """Verify a declared law's Lyapunov claim; see the module docstring.

    Parameters
    ----------
    law : ControllerLaw
        Declared over ``signals(6, VERIFY_P)`` (or any p with an explicit Gamma^-1).
    points : int
        Random points of the counterexample search (at least 1e4 by default).
    seed : int
    climb : int
        Rounds of local maximisation.
    plant : PlantSymbols, optional

    Returns
    -------
    Certificate
    """
    t0 = time.perf_counter()
    law = _with_nonnegative_estimates(law)
    plant = plant or plant_symbols(law.sig.n, law.sig.p)
    prob, steps = _build(law, plant)
    cert = Certificate(law.name, law.errata, prob.claim, steps)
    ok, detail = _identity(prob)
    cert.steps.append(StepResult("decomposition V_dot = bound + remainders", ok, detail, "exact identity (SymPy)"))
    for r in prob.remainders:
        passed, why = r.check()
        cert.steps.append(StepResult(f"remainder <= 0 ({r.assumption})", passed, f"{r.statement}: {why}",
                                     r.lemma))
    margin, point = _search(prob, points, seed, climb)
    cert.margin = margin
    cert.counterexample = point
    cert.steps.append(StepResult(
        "counterexample search", point is None,
        (f"{points} seeded random points and {climb} rounds of local maximisation: largest "
         f"(V_dot - bound)/scale = {margin:.2e}") + ("" if point is None else
                                                   f"; violated at the point reported (V_dot - bound = "
                                                   f"{point['V_dot - bound']:.4g})"),
        "sampling under the assumptions"))
    cert.seconds = time.perf_counter() - t0
    return cert

