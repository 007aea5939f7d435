"""Laws of one's own for the verifier, each with its expected verdict and a one-line argument.

Every entry is a ``declare(sig)`` as a user of ``auvrac verify --file`` would
write it. ``fails`` names the obligation that must be reported as failed for a
law that must be rejected (the first words of the step's name).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import sympy as sp

from auvrac.derive.controllers import norm, remark5, smoothstep_dead_zone, theorem1, theorem2
from auvrac.derive.lemmas import LemmaInstance, cauchy_schwarz, completing_square, rayleigh
from auvrac.derive.matrices import positive_definite_matrix, symmetric_matrix


@dataclass(frozen=True)
class Case:
    name: str
    declare: object
    accept: bool
    why: str
    fails: str = ""


def _replace_sig(**changes):
    def apply(sig):
        return dataclasses.replace(sig, **{k: v(sig) for k, v in changes.items()})
    return apply


def _with_claim(law, bound_term, lemmas):
    return dataclasses.replace(law, claim_extra=lambda _law, plant: (bound_term(plant), lemmas(plant)))


# --------------------------------------------------------------------------- false accepts before

def negative_K(sig):
    return theorem1(dataclasses.replace(sig, K=sp.diag(*[sp.Symbol(f"k{i}", negative=True) for i in range(sig.n)])))


def negative_Gamma(sig):
    G = sp.diag(*[sp.Symbol(f"g{i}", negative=True) for i in range(sig.p)])
    return theorem1(dataclasses.replace(sig, Gamma=G))


def printed_gamma_untagged(sig):
    return theorem1(dataclasses.replace(sig, Gamma=-sig.Gamma))


def plain_symmetric_K(sig):
    return theorem1(dataclasses.replace(sig, K=symmetric_matrix("Kp", sig.n, positive_diagonal=True)))


def negative_gamma_a(sig):
    return theorem1(dataclasses.replace(sig, gamma_a=-sig.gamma_a))


def inverted_dead_zone(sig):
    law = remark5(sig)
    w = 1 - law.dead_zone_beta
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def zero_dead_zone(sig):
    return dataclasses.replace(remark5(sig), dead_zone_beta=sp.S.Zero, beta_hat_dot=sp.S.Zero)


def dead_zone_above_one(sig):
    law = remark5(sig)
    w = 2 * law.dead_zone_beta
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def inverted_alpha_dead_zone(sig):
    law = theorem2(sig, dead_zone_alpha=True)
    w = 1 - law.dead_zone_alpha
    rate = sig.gamma_a * ((law.S.T * law.S)[0] / 2 + norm(law.S) * norm(sig.eta_des_ddot + sig.e_dot))
    return dataclasses.replace(law, dead_zone_alpha=w, alpha_hat_dot=w * rate)


def late_misapplied_rayleigh(sig):
    # A term that is only wrong after t = 30 s: scale -1 there. The identity still holds
    # (the bound absorbs the remainder); the lemma's hypothesis scale >= 0 does not.
    base = theorem2(sig)
    late = sp.Piecewise((-1, sig.t > 30), (0, True))

    def lemmas(plant):
        return [rayleigh(base.S, plant.M_Delta_dot, plant.alpha, norm(base.S), late, "late")]

    def bound(plant):
        return -lemmas(plant)[0].remainder

    return _with_claim(base, bound, lemmas)


def wrong_norm(sig):
    base = theorem2(sig)
    S_r = sig.eta_des_ddot + sig.e_dot

    def lemmas(plant):
        return [cauchy_schwarz(base.S, plant.M_Delta, S_r, plant.alpha, norm(base.S) / 2, norm(S_r), "half norm")]

    return _with_claim(base, lambda plant: -lemmas(plant)[0].remainder, lemmas)


def undeclared_bound(sig):
    base = theorem2(sig)
    S_r = sig.eta_des_ddot + sig.e_dot

    def lemmas(plant):
        return [cauchy_schwarz(base.S, plant.M_Delta, S_r, plant.alpha / 2, norm(base.S), norm(S_r), "alpha/2")]

    return _with_claim(base, lambda plant: -lemmas(plant)[0].remainder, lemmas)


def unbounded_matrix(sig):
    base = theorem2(sig)
    S_r = sig.eta_des_ddot + sig.e_dot

    def lemmas(plant):
        return [cauchy_schwarz(base.S, sig.K, S_r, plant.alpha, norm(base.S), norm(S_r), "||K|| <= alpha?")]

    return _with_claim(base, lambda plant: -lemmas(plant)[0].remainder, lemmas)


def constant_alpha_leakage(sig):
    law = theorem1(sig)
    return dataclasses.replace(law, alpha_hat_dot=law.alpha_hat_dot - sp.Symbol("leak", positive=True))


def constant_beta_leakage(sig):
    law = theorem2(sig)
    return dataclasses.replace(law, beta_hat_dot=law.beta_hat_dot - sp.Symbol("leak", positive=True))


def sign_robust_term(sig):
    law = theorem2(sig)
    nS = norm(law.S)
    robust = sig.beta_hat**2 * law.S / (nS * sig.beta_hat + law.c)
    return dataclasses.replace(law, tau_eta=law.tau_eta - robust + sig.beta_hat * law.S / nS)


def uses_true_theta(sig):
    law = theorem1(sig)
    Theta = sp.Matrix(sp.symbols(f"Theta0:{sig.p}", real=True))
    return dataclasses.replace(law, tau_eta=law.tau_eta - sig.zeta * sig.Theta_hat + sig.zeta * Theta)


def uses_d(sig):
    law = theorem1(sig)
    d = sp.Matrix(sp.symbols(f"d0:{sig.n}", real=True))
    return dataclasses.replace(law, tau_eta=law.tau_eta - d)


def uses_Delta(sig):
    law = theorem2(sig)
    Delta = sp.Matrix(sp.symbols(f"Delta0:{sig.n}", real=True))
    return dataclasses.replace(law, tau_eta=law.tau_eta + Delta)


def uses_M_Delta(sig):
    law = theorem1(sig)
    MD = symmetric_matrix("MD", sig.n)
    return dataclasses.replace(law, tau_eta=law.tau_eta + MD * law.S_r)


def right_at_p2_only(sig):
    law = theorem1(sig)
    return dataclasses.replace(law, Theta_hat_dot=law.Theta_hat_dot * (sig.p - 1))


def right_at_n6_only(sig):
    law = theorem1(sig)
    return dataclasses.replace(law, tau_eta=law.tau_eta + (sig.n - 6) * sig.K * law.S)


def time_varying_gain(sig):
    return theorem1(dataclasses.replace(sig, K=sig.K * (1 + sig.t)))


class _Trusting(LemmaInstance):
    def check(self, context=None):
        return True, "trust me"


def user_lemma_subclass(sig):
    base = theorem2(sig)

    def lemmas(plant):
        return [_Trusting("trust me", "R <= 0", "nonpositive", ((base.S.T * base.S)[0],), "none")]

    return _with_claim(base, lambda plant: -(base.S.T * base.S)[0], lemmas)


# --------------------------------------------------------------------------- false rejects before

def common_denominator(sig):
    law = theorem1(sig)
    return dataclasses.replace(law, tau_eta=law.tau_eta.applyfunc(sp.together))


def scaled_gains(sig):
    return theorem1(dataclasses.replace(sig, K=3 * sig.K, Gamma=5 * sig.Gamma, gamma_a=2 * sig.gamma_a,
                                        rho=sig.rho / 4))


def doubled_gain(sig):
    law = theorem1(sig)
    return dataclasses.replace(law, tau_eta=law.tau_eta + sig.K * law.S)


def second_gain(sig):
    law = theorem2(sig)
    K2 = positive_definite_matrix("K2", sig.n)
    return dataclasses.replace(law, tau_eta=law.tau_eta + K2 * law.S)


def cholesky_gain(sig):
    L = sp.Matrix(sig.n, sig.n, lambda i, j: sp.Symbol(f"L_{i}_{j}", positive=True) if i == j else (
        sp.Symbol(f"L_{i}_{j}", real=True) if i > j else 0))
    return theorem1(dataclasses.replace(sig, K=L * L.T))


def diagonal_gain(sig):
    return theorem2(dataclasses.replace(sig, K=sp.diag(*[sp.Symbol(f"k{i}", positive=True) for i in range(sig.n)])))


def numeric_gain(sig):
    return theorem1(dataclasses.replace(sig, K=2 * sp.eye(sig.n), Gamma=sp.Rational(1, 3) * sp.eye(sig.p)))


def alpha_leakage_with_bound(sig):
    # alpha_hat_dot - k alpha_hat: V_dot gains (k/gamma_a) alpha_tilde alpha_hat
    # = (k/gamma_a) (alpha^2/4 - (alpha_tilde - alpha/2)^2) <= k alpha^2 / (4 gamma_a).
    k = sp.Symbol("leak", positive=True)
    law = theorem1(sig)
    law = dataclasses.replace(law, alpha_hat_dot=law.alpha_hat_dot - k * sig.alpha_hat)

    def lemmas(plant):
        a_t = plant.alpha - sig.alpha_hat
        return [completing_square(sp.Matrix([a_t - plant.alpha / 2]), k / sig.gamma_a, "leak > 0")]

    return _with_claim(law, lambda plant: k * plant.alpha**2 / (4 * sig.gamma_a), lemmas)


def rewritten_switch(sig):
    law = remark5(sig)
    r = norm(sig.e)
    u = (r - sig.epsilon) / sig.width
    w = sp.Piecewise((0, r <= sig.epsilon), (1, r >= sig.epsilon + sig.width), (u**2 * (3 - 2 * u), True))
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def scaled_gamma_b(sig):
    return theorem2(dataclasses.replace(sig, gamma_b=7 * sig.gamma_b))


def narrower_switch(sig):
    # A steeper switch inside the same band is still in [0, 1] and 1 outside.
    law = remark5(sig)
    w = smoothstep_dead_zone(norm(sig.e), sig.epsilon, sig.width / 2)
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


CASES = [
    Case("negative K", negative_K, False, "K = diag(k), k < 0: V = e^T K e < 0 at S = 0", "K positive definite"),
    Case("negative Gamma", negative_Gamma, False, "Gamma < 0 makes Theta_tilde^T Gamma^-1 Theta_tilde < 0",
         "Gamma positive definite"),
    Case("printed Gamma < 0, untagged", printed_gamma_untagged, False, "erratum 4 without its tag: Gamma = -G",
         "Gamma positive definite"),
    Case("K of plain symbols", plain_symmetric_K, False, "a symmetric matrix with positive diagonal can be "
         "indefinite ([[1, 2], [2, 1]])", "K positive definite"),
    Case("negative gamma_a", negative_gamma_a, False, "alpha_tilde^2/(2 gamma_a) < 0", "gamma_a > 0"),
    Case("inverted dead zone", inverted_dead_zone, False, "1 - w is 0 outside the zone, so the claimed term "
         "beta_tilde ||S|| survives there", "dead-zone switch on beta_hat"),
    Case("dead zone everywhere", zero_dead_zone, False, "w = 0: beta adaptation removed, the claim's term never "
         "vanishes", "dead-zone switch on beta_hat"),
    Case("dead zone above one", dead_zone_above_one, False, "2 w > 1 outside: (1 - 2w) beta_tilde ||S|| is not 0",
         "dead-zone switch on beta_hat"),
    Case("inverted alpha dead zone", inverted_alpha_dead_zone, False, "1 - w_a is 0 outside the zone",
         "dead-zone switch on alpha_hat"),
    Case("Rayleigh with a negative scale after 30 s", late_misapplied_rayleigh, False,
         "-(s^T X s - alpha ||s||^2) >= 0: the remainder is positive for t > 30 s", "remainder <= 0"),
    Case("Cauchy-Schwarz with half a norm", wrong_norm, False, "||S||/2 is not ||S||: a^T X b <= alpha ||a|| ||b|| "
         "/ 2 is false", "remainder <= 0"),
    Case("Cauchy-Schwarz with alpha / 2", undeclared_bound, False, "||M_Delta|| <= alpha/2 is not assumed",
         "remainder <= 0"),
    Case("Cauchy-Schwarz on K", unbounded_matrix, False, "nothing bounds ||K|| by alpha", "remainder <= 0"),
    Case("constant alpha leakage", constant_alpha_leakage, False, "alpha_hat_dot = -leak < 0 at alpha_hat = 0: "
         "alpha_hat < 0, then x^2/(x + c) >= x - c needs x >= 0", "estimates non-negative"),
    Case("constant beta leakage", constant_beta_leakage, False, "beta_hat_dot = -leak at beta_hat = 0",
         "estimates non-negative"),
    Case("beta_hat S/||S||", sign_robust_term, False, "undefined at S = 0, the loop's target",
         "law defined everywhere"),
    Case("uses Theta_p", uses_true_theta, False, "the true parameters are not measurable",
         "law reads only implementable signals"),
    Case("uses d", uses_d, False, "the disturbance is not measurable", "law reads only implementable signals"),
    Case("uses Delta", uses_Delta, False, "the lumped uncertainty is not measurable",
         "law reads only implementable signals"),
    Case("uses M_Delta", uses_M_Delta, False, "the inertia error is not known", "law reads only implementable signals"),
    Case("right at p = 2 only", right_at_p2_only, False, "(p - 1) Gamma zeta^T S cancels S^T zeta Theta_tilde only "
         "at p = 2", "decomposition"),
    Case("right at n = 6 only", right_at_n6_only, False, "(n - 6) K S lowers the gain for n < 6: residual "
         "+(6 - n) S^T K S > 0", "decomposition"),
    Case("time-varying gain", time_varying_gain, False, "K (1 + t): V_dot misses dK/dt", "gains constant"),
    Case("a lemma that trusts itself", user_lemma_subclass, False, "a subclass overriding check is not a lemma",
         "remainder <= 0"),
    Case("one common denominator", common_denominator, True, "the same law rewritten: equal normal forms"),
    Case("gains scaled by constants", scaled_gains, True, "3 K, 5 Gamma, 2 gamma_a, rho/4 are gains like any"),
    Case("twice the gain", doubled_gain, True, "2 K S leaves -S^T K S <= 0 (K > 0)"),
    Case("a second gain K2 > 0", second_gain, True, "K S + K2 S leaves -S^T K2 S <= 0"),
    Case("K = L L^T", cholesky_gain, True, "L lower triangular with a positive diagonal: pivots L_ii^2 > 0"),
    Case("diagonal K of positive symbols", diagonal_gain, True, "positive pivots"),
    Case("numeric gains", numeric_gain, True, "2 I and I/3 are positive definite"),
    Case("alpha leakage with its bound", alpha_leakage_with_bound, True, "completing the square: "
         "(k/gamma_a) alpha_tilde alpha_hat <= k alpha^2/(4 gamma_a)"),
    Case("switch written as u^2 (3 - 2 u)", rewritten_switch, True, "the same smoothstep"),
    Case("gamma_b scaled", scaled_gamma_b, True, "7 gamma_b > 0 is a gain like any"),
    Case("a steeper switch", narrower_switch, True, "smoothstep over half the width: still in [0, 1], 1 outside"),
]
