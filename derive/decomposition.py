"""V_dot = claimed bound + remainders: the lemma instances of the proofs and the identity between them.

The standard remainders of Theorems 1, 2 and Remark 5 (paper eq. 14-15,
26-27): Cauchy-Schwarz with the induced norm for S^T M_Delta S_r, the
Rayleigh quotient for S^T M_Delta_dot S, x^2/(x + c) >= x - c for the
adaptive and robust terms, Cauchy-Schwarz for S^T Delta, and the
projection's term. The identity V_dot - bound - sum(remainders) = 0 is
decided by a normal form at the smallest sizes and by exact evaluation at
random points above them (:mod:`~auvrac.derive.identity`).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .certificate import StepResult
from .claims import PlantSymbols, true_S_r
from .controllers import ControllerLaw, norm
from .identity import is_zero_by_evaluation, normal_form
from .lemmas import LemmaContext, LemmaInstance, cauchy_schwarz, fraction_bound, projection, rayleigh
from .signs import Facts
from .slack import SlackTemplate

__all__ = ["standard_remainders", "lemma_context", "identity_step", "residual_text", "SYMBOLIC_UP_TO"]

#: Sizes up to which the identity is decided symbolically (normal form); beyond, by exact evaluation.
SYMBOLIC_UP_TO = 1
#: Operations up to which a non-zero residual is cancelled for its description (theorem 1's
#: erratum S_r has 565 at n = 1, its other errata fewer than 130).
CANCEL_TEXT_UP_TO = 300


def standard_remainders(law: ControllerLaw, plant: PlantSymbols) -> list[LemmaInstance]:
    """The lemma instances of the paper's proofs for ``law`` (bound to the verifier's signals).

    Parameters
    ----------
    law : ControllerLaw
    plant : PlantSymbols
    """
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


def lemma_context(plant: PlantSymbols, facts: Facts, law: ControllerLaw | None = None) -> LemmaContext:
    """What the lemmas' hypotheses are checked against: the problem's bounds, the facts, the box.

    Parameters
    ----------
    plant : PlantSymbols
    facts : Facts
    law : ControllerLaw, optional
        A law with projection adds its box as an assumption on Theta_p.
    """
    boxes = ()
    if law is not None and law.projection is not None:    # the projection law's assumption on the plant
        boxes = ((plant.Theta, law.sig.theta_c, law.sig.theta_r, "|Theta_i - theta_c_i| <= theta_r_i assumed"),)
    return LemmaContext(bounds=((plant.M_Delta, (plant.alpha1, plant.alpha), "||M_Delta|| <= alpha1 <= alpha"),
                                (plant.M_Delta_dot, (plant.alpha2, plant.alpha), "||M_Delta_dot|| <= alpha2 <= alpha"),
                                (plant.Delta, (plant.beta,), "||Delta|| <= beta")), facts=facts, boxes=boxes)


def identity_step(size: object, slack: SlackTemplate | None, seed: int, known: tuple | None = None,
                  describe: bool = True) -> StepResult:
    """The identity at one size; ``known`` is its normal form if already computed (no slack), and
    ``describe`` whether to spell out a non-zero residual (the smallest failing size's is enough).

    Parameters
    ----------
    size : verifier's record of one size
        With ``law``, ``plant`` and ``residual`` (V_dot - bound - sum(remainders)).
    slack : SlackTemplate or None
    seed : int
    known : tuple, optional
    describe : bool
    """
    law = size.law
    residual = size.residual
    where = f"n={law.sig.n}, p={law.sig.p}"
    extra_text = ""
    if slack is not None:
        template = slack.instantiate(law, size.plant)
        if template is None:
            return StepResult("decomposition V_dot = bound + remainders", False, "the slack found at a smaller size "
                              f"({slack.text()}) has no counterpart here", "normal form", "", where)
        residual = residual - template
        extra_text = f" + slack {slack.text()} (<= 0: declared positive (semi-)definite matrices, coefficients " \
                     f">= 0)"
    if law.sig.n <= SYMBOLIC_UP_TO:
        zero, rest = known if (known is not None and slack is None) else normal_form(residual)
        detail = "V_dot - bound - sum(remainders)" + (" - slack" if slack else "") + " = 0: normal form, exact"
        if not zero:
            detail = residual_text(rest, law) if describe else (
                "V_dot - bound - sum(remainders) is not 0 (its leading terms: see the smallest size)")
        return StepResult("decomposition V_dot = bound + remainders" + extra_text, zero, detail,
                          "exact identity (normal form)", "sympy", where)
    zero, detail = is_zero_by_evaluation(residual, points=3, seed=seed)
    return StepResult("decomposition V_dot = bound + remainders" + extra_text, zero,
                      ("V_dot - bound - sum(remainders) = 0: " if zero else "V_dot - bound - sum(remainders) is ")
                      + detail, "exact identity (evaluation)", "exact rational evaluation", where)


def residual_text(rest: sp.Expr, law: ControllerLaw) -> str:
    """A non-zero residual in words: its largest terms in S = e_dot + e, the largest first.

    Parameters
    ----------
    rest : sp.Expr
    law : ControllerLaw
    """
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


