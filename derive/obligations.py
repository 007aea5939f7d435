"""The structural obligations of a Lyapunov proof, each checked on a law bound to the plant.

Steps 1-6 of :mod:`~auvrac.derive.verifier`: what the law reads, its gains'
constancy and definiteness, the constants its claim relies on (c(t) among
them), its switches, the invariance of alpha_hat, beta_hat >= 0, where it is
defined, and V > 0. Every function takes a law already bound to the
verifier's signals (:func:`~auvrac.derive.binding.bind_to_plant`) and
returns :class:`~auvrac.derive.certificate.StepResult` objects; none asserts
what it cannot decide.
"""

from __future__ import annotations

import re

import numpy as np
import sympy as sp

from .certificate import StepResult
from .claims import PlantSymbols
from .controllers import IMPLEMENTABLE, ControllerLaw, signals
from .definiteness import prove_definite
from .signs import Facts, decide
from .smoothing import analyse_smoothing
from .switches import switch_region
from .vdot import time_varying

__all__ = ["size_text", "well_formed", "implementable", "constant_gains", "gains_definite", "gains_positive",
           "smoothing_term", "switches_and_invariance", "defined_everywhere", "lyapunov_positive", "plant_like"]


def size_text(law: ControllerLaw) -> str:
    """``"n=6, p=3"``: the size a step was checked at.

    Parameters
    ----------
    law : ControllerLaw
    """
    return f"n={law.sig.n}, p={law.sig.p}"


def plant_like(s: sp.Symbol) -> bool:
    """Whether a symbol's name is one of the plant's (a law building ``Theta0`` by name reads Theta_p).

    Parameters
    ----------
    s : sp.Symbol
    """
    return bool(re.fullmatch(r"(Theta|d|Delta|eta_dd)\d+|MD(dot)?_\d+_\d+|alpha[12]?|beta", s.name))


def well_formed(law: object, n: int, p: int) -> StepResult:
    """What the declaration returned has the law's shapes, before anything else reads it.

    Parameters
    ----------
    law : object
        As the declaration returned it (not yet bound).
    n, p : int
    """
    size = f"n={n}, p={p}"
    problems = []
    sig = getattr(law, "sig", None)
    if getattr(sig, "n", None) != n or getattr(sig, "p", None) != p:
        problems.append(f"it is declared for n={getattr(sig, 'n', '?')}, p={getattr(sig, 'p', '?')}, asked for "
                        f"n={n}, p={p}")
    # every matrix the declaration states, read by the verifier or not: its parts are the law as shown
    shapes = {name: (getattr(law, name, None), (n, 1)) for name in ("tau_eta", "S", "S_r", "tau_a", "tau_s")}
    shapes["Theta_hat_dot"] = (getattr(law, "Theta_hat_dot", None), (p, 1))
    for name, (m, shape) in shapes.items():
        if not isinstance(m, sp.MatrixBase) or m.shape != shape:
            problems.append(f"{name} has shape {getattr(m, 'shape', type(m).__name__)}, expected {shape}")
    for name in ("alpha_hat_dot", "beta_hat_dot", "c", "dead_zone_alpha", "dead_zone_beta"):
        value = getattr(law, name, None)
        if value is None and name.startswith("dead_zone"):
            continue
        try:
            value = sp.sympify(value)
            if not isinstance(value, sp.Expr) or value.has(sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I):
                problems.append(f"{name} is {sp.sstr(value)[:60]}, not a finite real expression")
        except (sp.SympifyError, TypeError, ValueError):
            problems.append(f"{name} is a {type(value).__name__}, not an expression")
    for name in shapes:
        m = getattr(law, name, None)
        if isinstance(m, sp.MatrixBase) and any(sp.sympify(e).has(sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I) for e in m):
            problems.append(f"{name} has an infinite, undefined or complex entry")
    return StepResult("law well formed", not problems, "; ".join(problems) or "shapes of tau_eta (and its "
                      "parts S, S_r, tau_a, tau_s) and Theta_hat_dot match n and p; every output a finite real "
                      "expression", "structure", "", size)


def implementable(law: ControllerLaw, plant: PlantSymbols, rebound: list[str]) -> tuple[StepResult, list[str]]:
    """Step 1: the law reads only what a vehicle's computer has; its own symbols are constants.

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    rebound : list of str
        The plant's signals the declaration's Signals rebound (reported; the law is checked against
        the true ones).
    """
    canonical = signals(law.sig.n, law.sig.p)
    allowed = set()
    for name in IMPLEMENTABLE:
        for value in (getattr(canonical, name), getattr(law.sig, name)):
            for e in (value if isinstance(value, sp.MatrixBase) else [value]):
                allowed |= sp.sympify(e).free_symbols
    used = set(sp.sympify(law.c).free_symbols)
    for e in law.expressions():
        used |= sp.sympify(e).free_symbols
    true_values = sorted((s for s in used if s in plant.symbols() or plant_like(s)), key=lambda s: s.name)
    constants = sorted(s.name for s in used - allowed if s not in true_values)
    if true_values:
        names = ", ".join(s.name for s in true_values)
        return StepResult("law reads only implementable signals", False,
                          f"it uses {names}: the plant's true values (Theta_p, d, Delta, M_Delta, alpha, beta) "
                          "are not available to a controller", "implementability", "structure"), constants
    detail = "reads e, e_dot, the reference, zeta, H0, the estimates, its gains and t"
    if constants:
        detail += f"; its own symbols {', '.join(constants)} are treated as constants"
    if rebound:
        detail += (f"; its Signals rebind {', '.join(rebound)}, which are the plant's and the computer's: the law is "
                   "checked as what it computes from them, against the true ones")
    return StepResult("law reads only implementable signals", True, detail, "implementability", "structure"), \
        constants


def constant_gains(law: ControllerLaw, plant: PlantSymbols) -> StepResult:
    """Step 1b: no gain contains a time-varying signal (V_dot would miss its rate).

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    """
    varying = time_varying(law, plant)
    bad = []
    gain_names = [n for n in ("K", "Gamma", "gamma_a", "gamma_b", "rho", "delta", "sigma", "epsilon", "width",
                              "c_min", "proj_eps", "theta_c", "theta_r") if hasattr(law.sig, n)]
    for name in gain_names:
        value = getattr(law.sig, name)
        symbols = set()
        for e in (value if isinstance(value, sp.MatrixBase) else [value]):
            symbols |= sp.sympify(e).free_symbols
        hits = sorted(s.name for s in symbols & varying)
        if hits:
            bad.append(f"{name} depends on {', '.join(hits)}")
    if law.c_floor is not None and sp.sympify(law.c_floor).free_symbols & varying:
        bad.append("the declared floor of c(t) is not constant")
    return StepResult("gains constant", not bad, "; ".join(bad) + (": V_dot would miss their rates" if bad else "")
                      or "K, Gamma and the scalar gains contain no time-varying signal", "structure", "structure")


def gains_definite(law: ControllerLaw) -> list[StepResult]:
    """Step 2: K and Gamma positive definite (their symmetric parts, for a quadratic form).

    Parameters
    ----------
    law : ControllerLaw
    """
    out = []
    for name, M in (("K", law.sig.K), ("Gamma", law.sig.Gamma)):
        d = prove_definite(M)
        out.append(StepResult(f"{name} positive definite", d.proved, d.detail or ("shown" if d.proved else
                              "not shown"), "definiteness from the declared structure", d.engine, size_text(law)))
    return out


def gains_positive(law: ControllerLaw) -> list[StepResult]:
    """Step 2b: every scalar constant the claim relies on, decided in range from the declaration.

    Parameters
    ----------
    law : ControllerLaw
    """
    sig = law.sig
    scalars = [("gamma_a", sig.gamma_a, "V's weight 1/(2 gamma_a)")]
    if law.uses_beta:
        scalars.append(("gamma_b", sig.gamma_b, "U's weight 1/(2 gamma_b)"))
    else:
        scalars.append(("rho", sig.rho, "the attenuation level of the claim (S + rho d)^2/(2 rho)"))
    if law.projection is not None:
        scalars += [("projection width", sig.proj_eps, "the boundary layer")]
        scalars += [(f"theta_r{i}", r, "a half-width of the box") for i, r in enumerate(sig.theta_r)]
    out = []
    for name, value, why in scalars:
        d = decide(value, "> 0")
        out.append(StepResult(f"{name} > 0", d.proved, f"{sp.sstr(value)} " + ("> 0" if d.proved else
                              f"is not shown > 0 ({why}) {d.detail}"), "sign", d.engine))
    return out


def smoothing_term(law: ControllerLaw, facts: Facts) -> StepResult:
    """c(t) > 0, and integrable, or integrable up to the floor the law declares (derive/smoothing.py).

    Parameters
    ----------
    law : ControllerLaw
    facts : Facts
    """
    sig = law.sig
    s = analyse_smoothing(law.c, sig.t, facts)
    name = "c(t) positive and integrable"
    text = sp.sstr(law.c)
    positive = decide(law.c, "> 0", facts)
    if not positive.proved:
        return StepResult(name, False, f"c(t) = {text} is not shown > 0 (the robust and adaptive terms divide by "
                          f"x + c, and x^2/(x + c) >= x - c needs c > 0)", "sign", positive.engine)
    if not s.recognised:
        return StepResult(name, False, f"c(t) = {text}: {s.detail}; its integral over [0, inf), which eq. (19) needs "
                          "finite, is not shown to exist", "integrability of c(t)", s.engine)
    declared = sp.sympify(law.c_floor) if law.c_floor is not None else sp.S.Zero
    if s.floor != 0 or declared != 0:
        same = sp.simplify(s.floor - declared) == 0
        if not same:
            if declared == 0:
                why = (f"it does not decay to 0: its constant part {sp.sstr(s.floor)} makes int c dt infinite, so "
                       "eq. (19) gives no finite bound (printed erratum 2 is c = delta exp(-sigma), a constant). A "
                       "floor is an option of its own (c_floor), whose claim is an ultimate bound")
            else:
                why = f"the declared floor {sp.sstr(declared)} is not its constant part {sp.sstr(s.floor)}"
            return StepResult(name, False, f"c(t) = {text}: {why}", "integrability of c(t)", s.engine)
        return StepResult(name, True, f"c(t) = {text} > 0 with the declared floor c_min = {sp.sstr(s.floor)} > 0 "
                          f"and a decaying part of integral {sp.sstr(s.integral)}: the claim gives an ultimate "
                          "bound, int_0^T (e^T K e + e_dot^T K e_dot) dt <= V(0) + (supply's integral) + "
                          f"{'2 ' if law.uses_beta else ''}c_min T, not convergence",
                          "integrability of c(t) up to a floor", s.engine)
    return StepResult(name, True, f"c(t) = {text} > 0, int_0^inf c dt = {sp.sstr(s.integral)} < inf",
                      "integrability of c(t)", ", ".join(sorted({s.engine, positive.engine} - {""})))


def _switch_step(law: ControllerLaw, name: str, w: sp.Expr, facts: Facts) -> tuple[StepResult, bool]:
    """One switch: 0 <= w <= 1 everywhere, w = 1 on the region the claim names; (step, range proven)."""
    sig = law.sig
    region = switch_region(law, w)
    w_r = region.w_r
    lo = decide(w_r, ">= 0", facts)
    hi = decide(1 - w_r, ">= 0", facts)
    # Where the claim says the term vanishes: on the region of the switch's norm and, for a
    # saturation-aware law, with no actuator saturated.
    w_one = w_r.xreplace({sig.sat: 0}) if law.saturation_aware else w_r
    outside = decide(sp.expand(w_one - 1), ">= 0", facts, assumptions=region.assumptions())
    ok = lo.proved and hi.proved and outside.proved
    problems = []
    if not lo.proved:
        problems.append("w < 0 somewhere" + (f" ({lo.detail})" if lo.detail else ""))
    if not hi.proved:
        problems.append("w > 1 somewhere" + (f" ({hi.detail})" if hi.detail else ""))
    if not outside.proved:
        problems.append(f"w is not 1 wherever {region.text}, where the claim says its term vanishes"
                        + (f" ({outside.detail})" if outside.detail else ""))
    symbols = sp.sympify(w).free_symbols
    kind = "saturation switch" if sig.sat in symbols and region.r is None else "dead-zone switch"
    step = StepResult(f"{kind} on {name}", ok, "; ".join(problems) or
                      f"0 <= w <= 1 everywhere, w = 1 wherever {region.text}", "range of a piecewise switch",
                      ", ".join(sorted({lo.engine, hi.engine, outside.engine} - {""})))
    return step, lo.proved and hi.proved


def _invariance(law: ControllerLaw, facts: Facts) -> tuple[StepResult, set]:
    """Step 4: alpha_hat, beta_hat >= 0 by forward invariance (each rate >= 0 on its face)."""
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
                      "orthant", engine, size_text(law)), proven


def switches_and_invariance(law: ControllerLaw, facts: Facts) -> tuple[list[StepResult], Facts]:
    """Steps 3 and 4 together: the switches' ranges and the estimates' signs, each using the other.

    A switch whose radius or width reads beta_hat is in [0, 1] only once beta_hat >= 0 is
    established, and beta_hat_dot >= 0 at beta_hat = 0 may need the switch >= 0: the two are
    decided alternately until neither gains a fact (at most three rounds).

    Returns
    -------
    steps : list of StepResult
        The switches' steps, then the invariance step.
    facts : Facts
        ``facts`` with the estimates proven >= 0 and the switches proven in [0, 1].

    Parameters
    ----------
    law : ControllerLaw
    facts : Facts
    """
    switches = [(name, w) for name, w in (("beta_hat", law.dead_zone_beta), ("alpha_hat", law.dead_zone_alpha))
                if w is not None]
    known = facts
    previous = None
    for _ in range(3):
        invariance, proven = _invariance(law, known)
        known = known.with_nonnegative(*proven)
        steps, unit = [], []
        for name, w in switches:
            step, in_range = _switch_step(law, name, w, known)
            steps.append(step)
            if in_range:
                unit.append(w)
        state = (frozenset(proven), len(unit))
        known = known.with_unit_interval(*[w for w in unit if w not in known.unit_interval])
        if state == previous:
            break
        previous = state
    return steps + [invariance], known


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


def defined_everywhere(law: ControllerLaw, facts: Facts) -> StepResult:
    """Step 5: every denominator decided non-zero and every square root's argument >= 0 on its branch.

    Parameters
    ----------
    law : ControllerLaw
    facts : Facts
    """
    seen = {}
    for e in law.expressions():
        for base, kind, conds in _denominators(e):
            seen.setdefault((base, kind), conds)
    problems = []
    engines = set()
    for (base, kind), conds in seen.items():
        if kind == "denominator":
            pos = decide(base, "> 0", facts, assumptions=conds)
            ok = pos.proved or decide(base, "< 0", facts, assumptions=conds).proved
            engines.add(pos.engine)
            if not ok:
                problems.append(f"it divides by {sp.sstr(base)[:90]}, which is not shown non-zero"
                                + (" (" + pos.detail + ")" if pos.detail else ""))
        else:
            d = decide(base, ">= 0", facts, assumptions=conds)
            engines.add(d.engine)
            if not d.proved:
                problems.append(f"it takes the square root of {sp.sstr(base)[:90]}, not shown >= 0")
    return StepResult("law defined everywhere", not problems, "; ".join(problems) or
                      f"{sum(1 for k in seen if k[1] == 'denominator')} denominators decided non-zero, "
                      f"{sum(1 for k in seen if k[1] != 'denominator')} square-root arguments >= 0",
                      "signs of denominators", ", ".join(sorted(engines - {""})), size_text(law))


def lyapunov_positive(law: ControllerLaw, gain_steps: list[StepResult]) -> StepResult:
    """Step 6: V > 0 from the weights shown positive definite (and M_eta > 0 assumed).

    Parameters
    ----------
    law : ControllerLaw
    gain_steps : list[StepResult]
    """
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


def _witness_values(M: sp.Matrix, rng: np.random.Generator) -> dict:
    """Random values under the declarations: declared matrices positive definite, symbols by their signs."""
    from .matrices import declared_matrices

    values = {}
    for P, _ in declared_matrices(set(M.free_symbols)):
        k = P.shape[0]
        A = rng.standard_normal((k, k))
        PD = A @ A.T + 0.1 * np.eye(k)
        values |= {P[i, j]: PD[i, j] for i in range(k) for j in range(k)}
    for s in M.free_symbols - set(values):
        magnitude = float(rng.lognormal(0, 1))
        values[s] = magnitude if (s.is_positive or s.is_nonnegative) else (
            -magnitude if (s.is_negative or s.is_nonpositive) else float(rng.standard_normal()))
    return values


def _indefinite_witness(law: ControllerLaw) -> str:
    """A concrete point where a weight of V is indefinite (for the report), if one is found in 20 draws."""
    rng = np.random.default_rng(0)
    sig = law.sig
    for name, M, inverse in (("Gamma", sig.Gamma, True), ("K", sig.K, False)):
        for _ in range(20):
            try:
                A = np.array(M.xreplace(_witness_values(M, rng)).evalf(), dtype=float)
                W = np.linalg.inv(A) if inverse else A
            except (TypeError, ValueError, np.linalg.LinAlgError):
                continue            # a singular draw, or entries that are not numbers: draw again
            if not np.all(np.isfinite(W)):
                continue
            w, v = np.linalg.eigh((W + W.T) / 2)
            if w[0] < 0:
                which = "Theta_tilde" if inverse else "e"
                value = w[0] / (2 if inverse else 1)
                return (f"at {name} = {np.array2string(A, precision=3)} and {which} = "
                        f"{np.array2string(v[:, 0], precision=3)} (every other error 0), V = {value:.3g} < 0")
    return ""
