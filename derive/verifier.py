"""Symbolic verification of a controller's Lyapunov bound (paper Theorems 1, 2, Remark 5).

For a declared :class:`~auvrac.derive.controllers.ControllerLaw` every
obligation of the proof is checked, none asserted:

1. the law is implementable: it reads only e, e_dot, the reference, zeta,
   H0, the estimates, its gains and t (never Theta_p, d, Delta, M_Delta or
   the bounds alpha, beta), and its gains are constants;
2. its gains are positive definite, shown from their declared structure
   (:mod:`~auvrac.derive.definiteness`): K, Gamma, gamma_a (and gamma_b,
   rho where the claim needs them);
3. its dead-zone switches w satisfy 0 <= w <= 1 everywhere and w = 1
   wherever ||e|| >= epsilon + width, where the claim says its term vanishes;
4. alpha_hat >= 0 and beta_hat >= 0 follow by forward invariance from their
   update laws (each rate >= 0 on its face of the orthant) and alpha_hat(0),
   beta_hat(0) >= 0;
5. every denominator of the law is non-zero (decided > 0 or < 0) and every
   square root's argument >= 0, wherever the law is evaluated;
6. V (eq. 11, 24) is positive definite: a sum of quadratic forms in
   independent errors whose weights are shown positive definite in 2, with
   M_eta > 0 assumed (the plant's inertia);
7. V_dot by the chain rule along the closed loop, eta_dd eliminated with the
   plant through a multiplier found and checked (:mod:`~auvrac.derive.vdot`);
8. V_dot = claimed bound + remainders [+ slack], each remainder an instance
   of a lemma whose hypotheses are checked (:mod:`~auvrac.derive.lemmas`),
   a slack only if it is a non-positive quadratic form
   (:mod:`~auvrac.derive.slack`); the identity is decided by a normal form
   (:mod:`~auvrac.derive.identity`);
9. a search for counterexamples strictly inside the assumptions, each one
   re-checked exactly (:mod:`~auvrac.derive.counterexamples`).

A declaration ``declare(sig) -> ControllerLaw`` is checked at several sizes
(:data:`SIZES`: n = 1, 2, 6 degrees of freedom with p = 1, 2, 3 adapted
parameters), so that a law right at one size only is caught; the identity
is decided symbolically at n <= 2 and by exact evaluation at random points
at n = 6. Sign obligations are decided by SymPy and replayed with z3 where
they are in its fragment; the certificate lists which engine decided what.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from auvrac.cores import worker_count

from .claims import PlantSymbols, claimed_bound, plant_symbols, switch_region, true_S_r
from .controllers import IMPLEMENTABLE, ControllerLaw, declare, norm, signals
from .counterexamples import search
from .definiteness import prove_definite
from .identity import is_zero_by_evaluation, normal_form
from .lemmas import LemmaContext, LemmaInstance, cauchy_schwarz, fraction_bound, projection, rayleigh
from .signs import Facts, decide, z3_available
from .slack import SlackTemplate, recognize_slack
from .vdot import time_varying, vdot_chain_rule, vdot_matrix_form

__all__ = ["Certificate", "StepResult", "verify", "verify_declaration", "verify_registered", "SIZES", "VERIFY_P",
           "PlantSymbols", "plant_symbols", "VERIFIER_VERSION", "law_digest", "certificate_from_dict", "verify_job"]

#: (n, p) at which a declaration is checked; the last is the size of the search.
SIZES = ((1, 1), (2, 2), (6, 3))
#: Adapted parameters at the main size (the laws declared over signals(6, VERIFY_P) by callers).
VERIFY_P = 3
#: Sizes up to which the identity is decided symbolically (normal form); beyond, by exact evaluation.
SYMBOLIC_UP_TO = 1
#: Sizes up to which V_dot is also derived by the generic chain rule and compared with the matrix form.
CHAIN_RULE_UP_TO = 2
#: Bumped when the verifier's verdicts may change; part of a certificate's cache key.
VERIFIER_VERSION = "4"
#: Operations up to which a non-zero residual is cancelled for its description (theorem 1's
#: erratum S_r has 565 at n = 1, its other errata fewer than 130).
CANCEL_TEXT_UP_TO = 300


@dataclass
class StepResult:
    """One step of a certificate.

    Attributes
    ----------
    step : str
    passed : bool
    detail : str
    lemma : str
        The lemma or method it relies on.
    engine : str
        Who decided it (sympy, z3, exact evaluation, ...).
    size : str
        ``"n=6, p=3"``, or ``""`` when it holds for every size.
    """

    step: str
    passed: bool
    detail: str
    lemma: str = ""
    engine: str = ""
    size: str = ""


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
        A re-checked point (name -> value) where V_dot exceeds the bound.
    contributions : list of (str, float)
        At the counterexample: the entries that change V_dot - bound the most.
    margin : float
        Largest (V_dot - bound)/scale found by the search (<= 0 when the claim holds).
    seconds : float
    assumptions : list of str
        What the certificate assumes (the problem's hypotheses).
    constants : list of str
        Symbols of the law's own, treated as constants.
    """

    law: str
    errata: tuple[str, ...]
    claim: str
    steps: list[StepResult] = field(default_factory=list)
    counterexample: dict | None = None
    contributions: list = field(default_factory=list)
    margin: float = float("nan")
    seconds: float = 0.0
    assumptions: list = field(default_factory=list)
    constants: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """True when every step passed and no counterexample was found."""
        return bool(self.steps) and all(s.passed for s in self.steps) and self.counterexample is None

    def failed_steps(self) -> list[StepResult]:
        """The steps that failed."""
        return [s for s in self.steps if not s.passed]

    def engines(self) -> dict[str, str]:
        """Which engine decided each step."""
        return {f"{s.step}{' [' + s.size + ']' if s.size else ''}": s.engine for s in self.steps if s.engine}

    def counterexample_summary(self) -> dict:
        """The counterexample's entries that matter most (by their effect), with t and rho."""
        if not self.counterexample:
            return {}
        names = [name for name, _ in self.contributions]
        for extra in ("t", "rho", "delta", "sigma"):
            if extra in self.counterexample and extra not in names:
                names.append(extra)
        out = {n: round(self.counterexample[n], 6) for n in names if n in self.counterexample}
        out["V_dot - bound"] = self.counterexample["V_dot - bound"]
        return out

    def to_dict(self) -> dict:
        """JSON-able form."""
        return {"law": self.law, "errata": list(self.errata), "claim": self.claim, "passed": self.passed,
                "steps": [vars(s) for s in self.steps], "counterexample": self.counterexample,
                "contributions": self.contributions, "margin": self.margin, "seconds": self.seconds,
                "assumptions": self.assumptions, "constants": self.constants, "engines": self.engines()}


ASSUMPTIONS = [
    "M_eta = M0 + M_Delta is symmetric positive definite (the plant's inertia)",
    "||M_Delta|| <= alpha1, ||M_Delta_dot|| <= alpha2, alpha = max(alpha1, alpha2) (eq. 4)",
    "||Delta|| <= beta (eq. 21), for the laws with beta_hat; d unrestricted (Theorem 1)",
    "alpha_hat(0) >= 0 and beta_hat(0) >= 0",
    "K, M0, Gamma and every matrix declared with positive_definite_matrix are symmetric positive definite",
    "symbols declared positive (gains, rho, delta, sigma, epsilon, width) are > 0; time t >= 0",
    "the gains and the law's own symbols are constant",
]


def _size(law: ControllerLaw) -> str:
    return f"n={law.sig.n}, p={law.sig.p}"


# ----------------------------------------------------------------------------- obligations

_PLANT_NAMES = ("Theta", "d", "Delta", "MD", "MDdot", "eta_dd", "alpha", "alpha1", "alpha2", "beta")


def _plant_like(s: sp.Symbol) -> bool:
    import re
    return bool(re.fullmatch(r"(Theta|d|Delta|eta_dd)\d+|MD(dot)?_\d+_\d+|alpha[12]?|beta", s.name))


def _well_formed(law: ControllerLaw, n: int, p: int) -> StepResult:
    problems = []
    if law.sig.n != n or law.sig.p != p:
        problems.append(f"it is declared for n={law.sig.n}, p={law.sig.p}, asked for n={n}, p={p}")
    shapes = {"tau_eta": (law.tau_eta, (n, 1)), "Theta_hat_dot": (law.Theta_hat_dot, (p, 1)),
              "S": (law.S, (n, 1))}
    for name, (m, shape) in shapes.items():
        if not isinstance(m, sp.MatrixBase) or m.shape != shape:
            problems.append(f"{name} has shape {getattr(m, 'shape', type(m).__name__)}, expected {shape}")
    return StepResult("law well formed", not problems, "; ".join(problems) or "shapes of tau_eta, "
                      "Theta_hat_dot and S match n and p", "structure", "", _size(law))


def _implementable(law: ControllerLaw, plant: PlantSymbols) -> tuple[StepResult, list[str]]:
    sig = law.sig
    allowed = set()
    for name in IMPLEMENTABLE:
        value = getattr(signals(sig.n, sig.p), name)
        allowed |= set(value) if isinstance(value, sp.MatrixBase) else {value}
    for name in IMPLEMENTABLE:
        value = getattr(sig, name)
        for e in (value if isinstance(value, sp.MatrixBase) else [value]):
            allowed |= sp.sympify(e).free_symbols
    used = set()
    for e in law.expressions():
        used |= sp.sympify(e).free_symbols
    true_values = sorted((s for s in used if s in plant.symbols() or _plant_like(s)), key=lambda s: s.name)
    constants = sorted(s.name for s in used - allowed if s not in true_values)
    if true_values:
        names = ", ".join(s.name for s in true_values)
        return StepResult("law reads only implementable signals", False,
                          f"it uses {names}: the plant's true values (Theta_p, d, Delta, M_Delta, alpha, beta) "
                          "are not available to a controller", "implementability", "structure"), constants
    detail = "reads e, e_dot, the reference, zeta, H0, the estimates, its gains and t"
    if constants:
        detail += f"; its own symbols {', '.join(constants)} are treated as constants"
    return StepResult("law reads only implementable signals", True, detail, "implementability", "structure"), \
        constants


def _constant_gains(law: ControllerLaw, plant: PlantSymbols) -> StepResult:
    sig = law.sig
    varying = time_varying(law, plant)
    bad = []
    for name in ("K", "M0", "Gamma", "gamma_a", "gamma_b", "rho", "delta", "sigma", "epsilon", "width"):
        value = getattr(sig, name)
        symbols = set()
        for e in (value if isinstance(value, sp.MatrixBase) else [value]):
            symbols |= sp.sympify(e).free_symbols
        hits = sorted(s.name for s in symbols & varying)
        if hits:
            bad.append(f"{name} depends on {', '.join(hits)}")
    return StepResult("gains constant", not bad, "; ".join(bad) + (": V_dot would miss their rates" if bad else "")
                      or "K, M0, Gamma and the scalar gains contain no time-varying signal", "structure",
                      "structure")


def _gains_definite(law: ControllerLaw) -> list[StepResult]:
    sig = law.sig
    out = []
    for name, M in (("K", sig.K), ("Gamma", sig.Gamma)):
        d = prove_definite(M)
        out.append(StepResult(f"{name} positive definite", d.proved, d.detail or ("shown" if d.proved else
                              "not shown"), "definiteness from the declared structure", d.engine, _size(law)))
    scalars = [("gamma_a", sig.gamma_a)]
    if law.uses_beta:
        scalars.append(("gamma_b", sig.gamma_b))
    else:
        scalars.append(("rho", sig.rho))
    for name, value in scalars:
        d = decide(value, "> 0")
        out.append(StepResult(f"{name} > 0", d.proved, f"{sp.sstr(value)} " + ("> 0" if d.proved else
                              f"is not shown > 0 {d.detail}"), "sign", d.engine))
    return out


def _norm_e_symbol(law: ControllerLaw) -> tuple[sp.Symbol, dict]:
    r = sp.Symbol("norm_e", nonnegative=True)
    return r, {norm(law.sig.e): r}


def _dead_zones(law: ControllerLaw, facts: Facts) -> tuple[list[StepResult], Facts]:
    out = []
    sig = law.sig
    r, rep = _norm_e_symbol(law)
    for name, w in (("beta_hat", law.dead_zone_beta), ("alpha_hat", law.dead_zone_alpha)):
        if w is None:
            continue
        w_r = sp.sympify(w).xreplace(rep)
        lo = decide(w_r, ">= 0", facts)
        hi = decide(1 - w_r, ">= 0", facts)
        # Where the claim says the term vanishes: outside the dead zone and, for a
        # saturation-aware law, with no actuator saturated.
        w_one = w_r.xreplace({sig.sat: 0}) if law.saturation_aware else w_r
        outside = decide(sp.expand(w_one - 1), ">= 0", facts,
                         assumptions=[sp.GreaterThan(r, sig.epsilon + sig.width)])
        ok = lo.proved and hi.proved and outside.proved
        problems = []
        if not lo.proved:
            problems.append("w < 0 somewhere" + (f" ({lo.detail})" if lo.detail else ""))
        if not hi.proved:
            problems.append("w > 1 somewhere" + (f" ({hi.detail})" if hi.detail else ""))
        if not outside.proved:
            problems.append(f"w is not 1 wherever {switch_region(law, w)}, where the claim says its term vanishes"
                            + (f" ({outside.detail})" if outside.detail else ""))
        symbols = sp.sympify(w).free_symbols
        kind = "saturation switch" if sig.sat in symbols and not symbols & set(sig.e) else "dead-zone switch"
        out.append(StepResult(f"{kind} on {name}", ok, "; ".join(problems) or
                              f"0 <= w <= 1 everywhere, w = 1 wherever {switch_region(law, w)}",
                              "range of a piecewise switch", ", ".join(sorted({lo.engine, hi.engine,
                                                                               outside.engine} - {""}))))
        if lo.proved and hi.proved:
            facts = facts.with_unit_interval(w)
    return out, facts


def _invariance(law: ControllerLaw, facts: Facts) -> tuple[StepResult, Facts]:
    sig = law.sig
    rates = {sig.alpha_hat: sp.sympify(law.alpha_hat_dot)}
    if law.uses_beta:
        rates[sig.beta_hat] = sp.sympify(law.beta_hat_dot)
    proven = set(rates)
    changed = True
    details = {}
    while changed:
        changed = False
        for x in list(proven):
            others = facts.with_nonnegative(*(proven - {x}))
            d = decide(rates[x].xreplace({x: 0}), ">= 0", others)
            details[x] = d
            if not d.proved:
                proven.discard(x)
                changed = True
    ok = proven == set(rates)
    failed = [f"{x}_dot at {x} = 0 is not shown >= 0 ({sp.sstr(rates[x].xreplace({x: 0}))[:100]}"
              + (f"; {details[x].detail}" if details[x].detail else "") + ")" for x in rates if x not in proven]
    detail = ("; ".join(failed) + ": the estimate can leave [0, inf), and what needs it >= 0 fails") if failed else \
        f"{', '.join(s.name for s in rates)} >= 0 for all t: each rate >= 0 on its face, initial values >= 0"
    engine = ", ".join(sorted({d.engine for d in details.values()} - {""}))
    return StepResult("estimates non-negative (forward invariance)", ok, detail, "forward invariance of the "
                      "orthant", engine, _size(law)), facts.with_nonnegative(*proven)


def _denominators(expr: sp.Expr, conditions: tuple = ()):
    """(denominator or sqrt argument, kind, path conditions) of an expression, walking Piecewise branches."""
    expr = sp.sympify(expr)
    if isinstance(expr, sp.Piecewise):
        previous = []
        for value, cond in expr.args:
            here = tuple(conditions) + tuple(sp.Not(c) for c in previous) + ((cond,) if cond is not sp.true else ())
            yield from _denominators(value, here)
            previous.append(cond)
        return
    if expr.is_Pow and expr.exp.is_Rational:
        if expr.exp < 0:
            yield expr.base, "denominator", conditions
        if expr.exp.q != 1:
            yield expr.base, "square root", conditions
    for a in expr.args:
        if isinstance(a, sp.Basic) and not a.is_Atom:
            yield from _denominators(a, conditions)


def _defined_everywhere(law: ControllerLaw, facts: Facts) -> StepResult:
    seen = {}
    for e in law.expressions():
        for base, kind, conds in _denominators(e):
            seen.setdefault((base, kind), conds)
    problems = []
    engines = set()
    r, rep = _norm_e_symbol(law)
    for (base, kind), conds in seen.items():
        assumptions = [c.xreplace(rep) for c in conds]
        if kind == "denominator":
            pos = decide(base, "> 0", facts, assumptions=assumptions)
            ok = pos.proved or decide(base, "< 0", facts, assumptions=assumptions).proved
            engines.add(pos.engine)
            if not ok:
                problems.append(f"it divides by {sp.sstr(base)[:90]}, which is not shown non-zero"
                                + (" (" + pos.detail + ")" if pos.detail else ""))
        else:
            d = decide(base, ">= 0", facts, assumptions=assumptions)
            engines.add(d.engine)
            if not d.proved:
                problems.append(f"it takes the square root of {sp.sstr(base)[:90]}, not shown >= 0")
    return StepResult("law defined everywhere", not problems, "; ".join(problems) or
                      f"{sum(1 for k in seen if k[1] == 'denominator')} denominators decided non-zero, "
                      f"{sum(1 for k in seen if k[1] != 'denominator')} square-root arguments >= 0",
                      "signs of denominators", ", ".join(sorted(engines - {""})), _size(law))


def _lyapunov_positive(law: ControllerLaw, gain_steps: list[StepResult]) -> StepResult:
    failed = [s.step for s in gain_steps if not s.passed]
    terms = "e^T K e + 1/2 S^T M_eta S + alpha_tilde^2/(2 gamma_a) + 1/2 Theta_tilde^T Gamma^-1 Theta_tilde"
    if law.uses_beta:
        terms += " + beta_tilde^2/(2 gamma_b)"
    if failed:
        witness = _indefinite_witness(law)
        return StepResult("V positive definite", False, f"V = {terms} needs {', '.join(failed)}, which "
                          f"{'is' if len(failed) == 1 else 'are'} not shown" + (f"; {witness}" if witness else ""),
                          "definiteness of a quadratic form", "structure")
    return StepResult("V positive definite", True, f"V = {terms}: a sum of quadratic forms in independent errors "
                      "(e, S = e_dot + e, alpha_tilde, Theta_tilde[, beta_tilde]) with weights shown positive "
                      "definite above and M_eta > 0 assumed", "definiteness of a quadratic form", "structure")


def _indefinite_witness(law: ControllerLaw) -> str:
    """A concrete point where a weight of V is indefinite (for the report), if one is found."""
    from .matrices import declared_matrices

    rng = np.random.default_rng(0)
    sig = law.sig
    for name, M, inverse in (("Gamma", sig.Gamma, True), ("K", sig.K, False)):
        values = {}
        for P, _ in declared_matrices(set(M.free_symbols)):
            k = P.shape[0]
            A = rng.standard_normal((k, k))
            PD = A @ A.T + 0.1 * np.eye(k)
            values |= {P[i, j]: PD[i, j] for i in range(k) for j in range(k)}
        for s in M.free_symbols - set(values):
            values[s] = 1.0 if (s.is_positive or s.is_nonnegative) else -1.0
        try:
            A = np.array(M.xreplace(values).evalf(), dtype=float)
        except (TypeError, ValueError):
            continue
        W = np.linalg.inv(A) if inverse else A
        w, v = np.linalg.eigh((W + W.T) / 2)
        if w[0] < 0:
            which = "Theta_tilde" if inverse else "e"
            value = w[0] / (2 if inverse else 1)
            return (f"at {name} = {np.array2string(A, precision=3)} and {which} = "
                    f"{np.array2string(v[:, 0], precision=3)} (every other error 0), V = {value:.3g} < 0")
    return ""


# ----------------------------------------------------------------------------- the decomposition

def _standard_remainders(law: ControllerLaw, plant: PlantSymbols) -> list[LemmaInstance]:
    sig = law.sig
    S = law.S
    S_r = true_S_r(law)
    nS, nSr = norm(S), norm(S_r)
    out = [cauchy_schwarz(S, plant.M_Delta, S_r, plant.alpha, nS, nSr, "||M_Delta|| <= alpha1 <= alpha"),
           rayleigh(S, plant.M_Delta_dot, plant.alpha, nS, sp.Rational(1, 2), "||M_Delta_dot|| <= alpha2 <= alpha"),
           fraction_bound(sig.alpha_hat * nS * nSr, law.c)]
    if law.uses_beta:
        out += [cauchy_schwarz(S, None, plant.Delta, plant.beta, nS, None, "||Delta|| <= beta"),
                fraction_bound(sig.beta_hat * nS, law.c)]
    if law.projection is not None:
        pr = law.projection
        out.append(projection(plant.Theta, sig.Theta_hat, sig.theta_c, sig.theta_r, sig.proj_eps, pr.z,
                              pr.chi_hi, pr.chi_lo, pr.a, pr.b))
    return out


def _context(plant: PlantSymbols, facts: Facts, law: ControllerLaw | None = None) -> LemmaContext:
    boxes = ()
    if law is not None and law.projection is not None:    # the projection law's assumption on the plant
        boxes = ((plant.Theta, law.sig.theta_c, law.sig.theta_r, "|Theta_i - theta_c_i| <= theta_r_i assumed"),)
    return LemmaContext(bounds=((plant.M_Delta, (plant.alpha1, plant.alpha), "||M_Delta|| <= alpha1 <= alpha"),
                                (plant.M_Delta_dot, (plant.alpha2, plant.alpha), "||M_Delta_dot|| <= alpha2 <= alpha"),
                                (plant.Delta, (plant.beta,), "||Delta|| <= beta")), facts=facts, boxes=boxes)


@dataclass
class _Size:
    """Everything checked at one size."""

    law: ControllerLaw
    plant: PlantSymbols
    steps: list
    facts: Facts
    Vdot: sp.Expr | None = None
    bound: sp.Expr | None = None
    remainders: list = field(default_factory=list)
    residual: sp.Expr | None = None
    claim: str = ""
    constants: list = field(default_factory=list)


def _check_size(law: ControllerLaw, n: int, p: int) -> _Size:  # noqa: C901 - the proof's steps in order
    plant = plant_symbols(n, p)
    steps = [_well_formed(law, n, p)]
    size = _Size(law, plant, steps, Facts())
    if not steps[0].passed:
        return size
    step, size.constants = _implementable(law, plant)
    steps.append(step)
    steps.append(_constant_gains(law, plant))
    gain_steps = _gains_definite(law)
    steps += gain_steps
    zone_steps, facts = _dead_zones(law, Facts().with_unit_interval(law.sig.sat))
    steps += zone_steps
    step, facts = _invariance(law, facts)
    steps.append(step)
    steps.append(_defined_everywhere(law, facts))
    steps.append(_lyapunov_positive(law, gain_steps))
    size.facts = facts
    if not all(s.passed for s in steps[:3]):
        return size
    # V_dot, two ways at small sizes.
    matrix_form = vdot_matrix_form(law, plant)
    if n <= CHAIN_RULE_UP_TO:
        try:
            chain, _, note = vdot_chain_rule(law, plant)
        except ValueError as exc:
            steps.append(StepResult("V_dot along the closed loop", False, str(exc), "chain rule", "sympy",
                                    _size(law)))
            return size
        agree = (normal_form(chain - matrix_form)[0] if n <= SYMBOLIC_UP_TO else
                 is_zero_by_evaluation(chain - matrix_form, points=2, seed=7)[0])
        steps.append(StepResult("V_dot along the closed loop", agree,
                                f"chain rule over e, e_dot, M_Delta and the update laws; eta_dd eliminated with the "
                                f"plant ({'eq. 20-21' if law.uses_beta else 'eq. 5'}), multiplier {note}; "
                                + ("agrees with the matrix form" if agree else "DISAGREES with the matrix form"),
                                "chain rule", "sympy", _size(law)))
    else:
        steps.append(StepResult("V_dot along the closed loop", True,
                                f"matrix form of the chain rule with constant symmetric gains (shown at n <= "
                                f"{CHAIN_RULE_UP_TO} to equal the generic chain rule); eta_dd eliminated with the "
                                f"plant ({'eq. 20-21' if law.uses_beta else 'eq. 5'})", "chain rule", "structure",
                                _size(law)))
    size.Vdot = matrix_form
    claim = claimed_bound(law, plant)
    size.claim, size.bound = claim.text, claim.bound
    remainders = _standard_remainders(law, plant)
    if law.claim_extra is not None:
        _, extra = law.claim_extra(law, plant)
        remainders += list(extra)
    size.remainders = remainders
    total = sum((r.remainder for r in remainders if isinstance(r, LemmaInstance)), sp.S.Zero)
    size.residual = matrix_form - claim.bound - total
    context = _context(plant, facts, law)
    for r in remainders:
        if not isinstance(r, LemmaInstance):
            steps.append(StepResult("remainder <= 0", False, f"{type(r).__name__} is not a LemmaInstance",
                                    "lemma", ""))
            continue
        ok, why, engine = r.check_with_engines(context)
        steps.append(StepResult(f"remainder <= 0 ({r.assumption})", ok, f"{r.statement}: {why}", r.lemma, engine,
                                _size(law)))
    return size


def _identity_step(size: _Size, slack: SlackTemplate | None, seed: int, known: tuple | None = None,
                   describe: bool = True) -> StepResult:
    """The identity at one size; ``known`` is its normal form if already computed (no slack), and
    ``describe`` whether to spell out a non-zero residual (the smallest failing size's is enough)."""
    law = size.law
    residual = size.residual
    extra_text = ""
    if slack is not None:
        template = slack.instantiate(law, size.plant)
        if template is None:
            return StepResult("decomposition V_dot = bound + remainders", False, "the slack found at a smaller size "
                              f"({slack.text()}) has no counterpart here", "normal form", "", _size(law))
        residual = residual - template
        extra_text = f" + slack {slack.text()} (<= 0: declared positive (semi-)definite matrices, coefficients " \
                     f">= 0)"
    if law.sig.n <= SYMBOLIC_UP_TO:
        zero, rest = known if (known is not None and slack is None) else normal_form(residual)
        detail = "V_dot - bound - sum(remainders)" + (" - slack" if slack else "") + " = 0: normal form, exact"
        if not zero:
            detail = _residual_text(rest, law) if describe else (
                "V_dot - bound - sum(remainders) is not 0 (its leading terms: see the smallest size)")
        return StepResult("decomposition V_dot = bound + remainders" + extra_text, zero, detail,
                          "exact identity (normal form)", "sympy", _size(law))
    zero, detail = is_zero_by_evaluation(residual, points=3, seed=seed)
    return StepResult("decomposition V_dot = bound + remainders" + extra_text, zero,
                      ("V_dot - bound - sum(remainders) = 0: " if zero else "V_dot - bound - sum(remainders) is ")
                      + detail, "exact identity (evaluation)", "exact rational evaluation", _size(law))


def _residual_text(rest: sp.Expr, law: ControllerLaw) -> str:
    sig = law.sig
    S_sym = sp.Matrix(sp.symbols(f"S0:{sig.n}", real=True))
    in_S = rest.xreplace({sig.e_dot[i]: S_sym[i] - sig.e[i] for i in range(sig.n)})
    # A small residual is cancelled (its shortest form); a large one is shown as its numerator's
    # terms over the common denominator (cancelling it costs up to 1 s, for the text alone).
    if sp.count_ops(in_S) < CANCEL_TEXT_UP_TO:
        num, den = sp.expand(sp.cancel(in_S)), sp.S.One
    else:
        num, den = sp.fraction(sp.together(in_S))
    terms = sp.Add.make_args(sp.expand(num))
    over = "" if den == 1 else f", over the common denominator {sp.sstr(den)[:200]}"
    rng = np.random.default_rng(1)
    values = {s: (rng.lognormal(0, 1) if (s.is_positive or s.is_nonnegative) else rng.standard_normal())
              for s in in_S.free_symbols}
    sizes = []
    for term in terms:
        try:
            sizes.append(abs(float(term.xreplace(values).evalf())))
        except (TypeError, ValueError):
            sizes.append(0.0)
    ordered = [t for _, t in sorted(zip(sizes, terms, strict=True), key=lambda x: -x[0])]
    text = " + ".join(sp.sstr(t) for t in ordered[:8]).replace("+ -", "- ")
    more = f" (+ {len(ordered) - 8} more terms)" if len(ordered) > 8 else ""
    return (f"V_dot - bound - sum(remainders) is not 0; with e_dot = S - e it is {text[:500]}{more}{over}, the "
            "largest term first")


def _merge(name: str, errata, sizes: list[_Size], extra_steps: list[StepResult]) -> Certificate:
    """One step per obligation: a failing size's if any, else the first, with the sizes it held at."""
    main = sizes[-1]
    cert = Certificate(name, tuple(errata), main.claim, assumptions=list(ASSUMPTIONS), constants=main.constants)
    order: list[str] = []
    by_key: dict[str, list[StepResult]] = {}
    for size in sizes:
        for step in size.steps:
            if step.step not in by_key:
                order.append(step.step)
                by_key[step.step] = []
            by_key[step.step].append(step)
    for key in order:
        steps = by_key[key]
        failed = [s for s in steps if not s.passed]
        chosen = StepResult(**vars(failed[0] if failed else steps[0]))
        if not failed:
            chosen.size = "; ".join(s.size for s in steps if s.size)
        cert.steps.append(chosen)
    cert.steps += extra_steps
    return cert


def _law_digest(law: ControllerLaw) -> str:
    parts = [law.name, ",".join(law.errata), str(law.uses_beta)]
    for e in (*law.tau_eta, *law.Theta_hat_dot, law.alpha_hat_dot, law.beta_hat_dot, law.dead_zone_alpha,
              law.dead_zone_beta, *law.sig.K, *law.sig.Gamma, *law.sig.M0, *law.sig.gains()):
        parts.append(sp.srepr(e))
    if law.claim_extra is not None:
        b, rems = law.claim_extra(law, plant_symbols(law.sig.n, law.sig.p))
        parts.append(sp.srepr(b))
        parts += [r.kind + sp.srepr(r.args) if isinstance(r, LemmaInstance) else repr(r) for r in rems]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def _verify_sizes(laws: list[ControllerLaw], points: int, seed: int, climb: int) -> Certificate:
    t0 = time.perf_counter()
    sizes = [_check_size(law, law.sig.n, law.sig.p) for law in laws]
    extra_steps = []
    usable = [s for s in sizes if s.residual is not None]
    slack: SlackTemplate | None = None
    if usable:
        small = usable[0]
        known = normal_form(small.residual) if small.law.sig.n <= SYMBOLIC_UP_TO else (True, 0)
        if not known[0]:
            slack, _ = recognize_slack(small.residual, small.law, small.plant, small.facts)
        described = False
        for size in usable:
            step = _identity_step(size, slack, seed, known if size is small else None, describe=not described)
            described = described or not step.passed
            size.steps.append(step)
    main = sizes[-1]
    cert_steps = []
    if main.residual is not None and all(s.passed for s in main.steps[:3]):
        f_expr = main.Vdot - main.bound
        scale = sum((abs(r.remainder) for r in main.remainders if isinstance(r, LemmaInstance)), sp.S.Zero) + abs(
            main.bound)
        result = search(f_expr, scale, main.law, main.plant, main.facts, points, seed, climb)
        detail = (f"{points} points inside the assumptions (t up to 10^4 s) and {climb} rounds of local "
                  f"maximisation: largest (V_dot - bound)/scale = {result.margin:.2e}")
        if result.point is not None:
            detail += f"; violated: {result.rechecked}"
        elif result.rechecked:
            detail += f"; {result.rechecked}"
        cert_steps.append(StepResult("counterexample search", result.point is None, detail,
                                     "sampling under the assumptions", "numeric", _size(main.law)))
        extra_steps = cert_steps
        cert = _merge(main.law.name, main.law.errata, sizes, extra_steps)
        cert.counterexample, cert.contributions, cert.margin = result.point, result.contributions, result.margin
    else:
        cert = _merge(main.law.name, main.law.errata, sizes, extra_steps)
    cert.claim = main.claim or cert.claim or "(the law is not well formed)"
    if not z3_available():
        cert.steps.append(StepResult("second engine", True, "z3 is not installed: sign obligations were decided by "
                                     "SymPy alone (pip install z3-solver)", "", ""))
    cert.seconds = time.perf_counter() - t0
    return cert


def verify(law: ControllerLaw, points: int = 10_000, seed: int = 0, climb: int = 20,
           plant: PlantSymbols | None = None) -> Certificate:
    """Verify one declared law at its own size; see the module docstring.

    Parameters
    ----------
    law : ControllerLaw
        Declared over ``signals(n, p)`` (for example ``signals(6, VERIFY_P)``).
    points : int
        Random points of the counterexample search.
    seed : int
    climb : int
        Rounds of local maximisation.
    plant : PlantSymbols, optional
        Unused (the plant symbols are built to the law's size).

    Returns
    -------
    Certificate
    """
    return _verify_sizes([law], points, seed, climb)


def verify_declaration(declared: Callable[[object], ControllerLaw], points: int = 10_000, seed: int = 0,
                       source: str = "", sizes: tuple = SIZES, climb: int = 20) -> Certificate:
    """Verify ``declared(sig)`` at every size of ``sizes`` (n, p); see the module docstring.

    Parameters
    ----------
    declared : callable
        ``declared(signals) -> ControllerLaw``.
    points : int
        Random points of the counterexample search (at the last size).
    seed : int
    source : str
        Where the declaration comes from, for the report.
    sizes : tuple of (int, int)
    climb : int
    """
    laws = [declared(signals(n, p)) for n, p in sizes]
    cert = _verify_sizes(laws, points, seed, climb)
    if source:
        cert.assumptions.append(f"declared in {source}")
    return cert


def verify_job(job: tuple) -> Certificate:
    """Verify one registered law: ``job = (name, errata, points, seed)`` (picklable, for process pools)."""
    name, errata, points, seed = job
    return verify_declaration(lambda sig: declare(name, sig, errata), points=points, seed=seed)


def law_digest(name: str, errata: tuple = ()) -> str:
    """A hash of everything that defines a registered law's verdict (declaration, verifier, sizes).

    Parameters
    ----------
    name : str
    errata : tuple of str
    """
    law = declare(name, signals(*SIZES[-1]), tuple(errata))
    return hashlib.sha256(f"{VERIFIER_VERSION}|{_law_digest(law)}|{SIZES}".encode()).hexdigest()


def verify_registered(jobs, points: int = 10_000, seed: int = 0, workers: int | None = None) -> list[Certificate]:
    """Verify registered laws, each (name, errata), on up to ``workers`` processes.

    Parameters
    ----------
    jobs : list of (str, tuple of str)
    points, seed : int
    workers : int, optional
        Processes (default: the cores, at most 2).
    """
    workers = worker_count(workers)
    payload = [(name, tuple(errata), points, seed) for name, errata in jobs]
    if workers > 1 and len(payload) > 1:
        import multiprocessing

        with multiprocessing.get_context("fork").Pool(min(workers, len(payload))) as pool:
            return pool.map(verify_job, payload)
    return [verify_job(job) for job in payload]


def certificate_from_dict(d: dict) -> Certificate:
    """A certificate back from :meth:`Certificate.to_dict`.

    Parameters
    ----------
    d : dict
    """
    return Certificate(d["law"], tuple(d["errata"]), d["claim"], [StepResult(**s) for s in d["steps"]],
                       d["counterexample"], [tuple(c) for c in d["contributions"]], d["margin"], d["seconds"],
                       d["assumptions"], d["constants"])
