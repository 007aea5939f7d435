"""Laws of one's own, second round: the classes a held-out set of user laws found (fix the class).

For each class at least one right law and one wrong one, each with the argument
for its verdict; ``fails`` names the obligation a wrong law must fail (the
first words of the step's name).
"""

from __future__ import annotations

import dataclasses

import sympy as sp

from auvrac.derive.controllers import Projection, norm, remark5, smoothstep_dead_zone, theorem1, theorem2
from auvrac.derive.lemmas import ramp
from auvrac.derive.matrices import positive_definite_matrix

from .first_round import Case


def _rebind(sig, **changes):
    return dataclasses.replace(sig, **changes)


def _theorem2_with_c(sig, c):
    """Theorem 2 (eq. 6, 7, 22) written out with a smoothing term c of one's own, declared as the law's c."""
    S = sig.e_dot + sig.e
    S_r = sig.eta_des_ddot + sig.e_dot
    nS, nSr = norm(S), norm(S_r)
    tau_a1 = sig.zeta * sig.Theta_hat + sig.alpha_hat * (S / 2 + sig.alpha_hat * S * nSr**2
                                                         / (sig.alpha_hat * nSr * nS + c))
    tau_a = tau_a1 + sig.beta_hat**2 * S / (nS * sig.beta_hat + c)
    base = theorem2(sig)
    return dataclasses.replace(base, c=c, tau_a=tau_a, tau_eta=sig.K * S + sig.M0 * S_r + sig.H0 + tau_a)


# --------------------------------------------------------------------------- the plant's signals rebound

def no_reference_acceleration(sig):
    # A reference generator without acceleration: printed erratum 1 in disguise.
    return theorem1(_rebind(sig, eta_des_ddot=sig.eta_des_dot))


def unused_reference_rebound(sig):
    # Theorem 1 does not read the reference velocity: rebinding it changes nothing the law computes.
    return theorem1(_rebind(sig, eta_des_dot=sp.zeros(sig.n, 1)))


def zero_H0(sig):
    return theorem2(_rebind(sig, H0=sp.zeros(sig.n, 1)))


def zero_H0_restored(sig):
    law = theorem2(_rebind(sig, H0=sp.zeros(sig.n, 1)))
    return dataclasses.replace(law, tau_eta=law.tau_eta + sig.H0)


def doubled_M0(sig):
    return theorem1(_rebind(sig, M0=2 * sig.M0))


def frozen_time(sig):
    # t := 0 in the law's signals: its c is delta, constant; the plant's time still runs.
    return theorem2(_rebind(sig, t=sp.S.Zero))


# --------------------------------------------------------------------------- constants in range

def sigma_zero(sig):
    return theorem2(_rebind(sig, sigma=sp.S.Zero))


def sigma_negative(sig):
    return theorem1(_rebind(sig, sigma=-sig.sigma))


def sigma_kappa_past_one(sig):
    kappa = 1 + sp.Symbol("k_extra", positive=True)           # kappa >= 1
    return theorem2(_rebind(sig, sigma=sig.sigma * (1 - kappa)))


def sigma_kappa_below_one(sig):
    kappa = sp.Symbol("kappa", positive=True)
    return theorem2(_rebind(sig, sigma=sig.sigma * (1 + kappa)))


def delta_negative(sig):
    return theorem2(_rebind(sig, delta=-sig.delta))


def half_life(sig):
    T = sp.Symbol("T_half", positive=True)
    return _theorem2_with_c(_rebind(sig, sigma=sp.log(2) / T), sig.delta * 2 ** (-sig.t / T))


def half_life_own_c(sig):
    # c = delta 2^(-t/T) as the law's own c, whatever sigma: positive and integrable (delta T / ln 2).
    T = sp.Symbol("T_half", positive=True)
    return _theorem2_with_c(sig, sig.delta * 2 ** (-sig.t / T))


def half_life_negative(sig):
    T = sp.Symbol("T_half", negative=True)
    return _theorem2_with_c(sig, sig.delta * 2 ** (-sig.t / T))


def floor_declared(sig):
    return remark5(sig, c_floor=True)


def floor_undeclared(sig):
    return dataclasses.replace(theorem2(sig, c_floor=True), c_floor=None)


def floor_misdeclared(sig):
    return dataclasses.replace(theorem2(sig, c_floor=True), c_floor=sig.c_min / 2)


# --------------------------------------------------------------------------- sizes

def first_three_only(sig):
    law = theorem1(sig)
    mask = sp.diag(*[1 if k < 3 else 0 for k in range(sig.p)])
    return dataclasses.replace(law, Theta_hat_dot=mask * law.Theta_hat_dot)


def all_but_the_eighth(sig):
    law = theorem2(sig)
    rate = sp.Matrix([0 if k == 7 else law.Theta_hat_dot[k] for k in range(sig.p)])
    return dataclasses.replace(law, Theta_hat_dot=rate)


def extra_term_at_n4(sig):
    law = theorem2(sig)
    return dataclasses.replace(law, tau_eta=law.tau_eta - (1 if sig.n == 4 else 0) * sig.K * law.S)


def per_parameter_gains(sig):
    G = sp.diag(*[sp.Symbol(f"g{k}", positive=True) for k in range(sig.p)])
    return theorem2(_rebind(sig, Gamma=G))


def loop_over_parameters(sig):
    law = theorem1(sig)
    S = law.S
    rate = sp.Matrix([sum(sig.Gamma[k, j] * sum(sig.zeta[i, j] * S[i] for i in range(sig.n)) for j in range(sig.p))
                      for k in range(sig.p)])
    return dataclasses.replace(law, Theta_hat_dot=rate)


# --------------------------------------------------------------------------- the law's own assumptions

def numeric_box(sig):
    return theorem2(_rebind(sig, theta_c=sp.zeros(sig.p, 1), theta_r=sp.Matrix([sp.Rational(1, 2)] * sig.p)),
                    projection=True)


def numeric_box_acting_inside(sig):
    law = theorem2(_rebind(sig, theta_r=sp.Matrix([sp.Rational(3, 4)] * sig.p)), projection=True)
    s, pr = law.sig, law.projection
    u = [(s.Theta_hat[i] - s.theta_c[i]) / s.theta_r[i] for i in range(s.p)]
    chi_hi = sp.Matrix([ramp((u[i] - sp.Rational(1, 2)) / s.proj_eps) for i in range(s.p)])
    wrong = Projection(pr.z, chi_hi, pr.chi_lo, pr.a, pr.b)
    return dataclasses.replace(law, projection=wrong, Theta_hat_dot=s.Gamma * (pr.z - wrong.m()))


def radius_grows_with_beta_hat(sig):
    law = remark5(sig)
    w = smoothstep_dead_zone(norm(sig.e), sig.epsilon * (1 + sig.beta_hat), sig.width)
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def width_shrinks_with_beta_hat(sig):
    law = remark5(sig)
    w = smoothstep_dead_zone(norm(sig.e), sig.epsilon, sig.width * (1 - sig.beta_hat))
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def dead_zone_on_S(sig):
    law = remark5(sig)
    w = smoothstep_dead_zone(norm(law.S), sig.epsilon, sig.width)
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def dead_zone_on_S_inverted(sig):
    law = remark5(sig)
    w = 1 - smoothstep_dead_zone(norm(law.S), sig.epsilon, sig.width)
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def dead_zone_weighted_norm(sig):
    law = remark5(sig)
    W = sp.diag(*[sp.Symbol(f"w{i}", positive=True) for i in range(sig.n)])
    r = sp.sqrt((sig.e.T * W * sig.e)[0])
    w = smoothstep_dead_zone(r, sig.epsilon, sig.width)
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


# --------------------------------------------------------------------------- normal forms and definiteness

def gamma_inverse(sig):
    P = positive_definite_matrix("P", sig.p)
    return theorem1(_rebind(sig, Gamma=P.inv()))


def gamma_congruence(sig):
    P, Q = positive_definite_matrix("P", sig.p), positive_definite_matrix("Q", sig.p)
    return theorem2(_rebind(sig, Gamma=P * Q * P))


def gamma_product(sig):
    P, Q = positive_definite_matrix("P", sig.p), positive_definite_matrix("Q", sig.p)
    return theorem2(_rebind(sig, Gamma=P * Q))


def expanded_norms(sig):
    # Theorem 1 with every norm written sqrt(expand(x^T x)): at n = 1 SymPy's own norm is Abs(x).
    law = theorem1(sig)
    S, S_r = law.S, law.S_r
    nS, nSr = sp.sqrt(sp.expand((S.T * S)[0])), sp.sqrt(sp.expand((S_r.T * S_r)[0]))
    tau_a1 = sig.zeta * sig.Theta_hat + sig.alpha_hat * (S / 2 + sig.alpha_hat * S * nSr**2
                                                         / (sig.alpha_hat * nSr * nS + law.c))
    tau = sig.K * S + sig.M0 * S_r + sig.H0 + tau_a1 + S / (2 * sig.rho)
    return dataclasses.replace(law, tau_eta=tau, alpha_hat_dot=sig.gamma_a * ((S.T * S)[0] / 2 + nSr * nS))


def expanded_norms_halved(sig):
    law = expanded_norms(sig)
    S, S_r = law.S, law.S_r
    nS, nSr = sp.sqrt(sp.expand((S.T * S)[0])), sp.sqrt(sp.expand((S_r.T * S_r)[0]))
    return dataclasses.replace(law, alpha_hat_dot=sig.gamma_a * ((S.T * S)[0] / 2 + nSr * nS / 2))


def _antisymmetric(n):
    A = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"a_{min(i, j)}_{max(i, j)}", real=True) if i != j else 0)
    return sp.Matrix(n, n, lambda i, j: A[i, j] if i < j else -A[i, j])


def non_symmetric_K(sig):
    return theorem1(_rebind(sig, K=sig.K + _antisymmetric(sig.n)))


def non_symmetric_K_indefinite(sig):
    N = sp.Matrix(sig.n, sig.n, lambda i, j: sp.Symbol(f"nk_{i}_{j}", real=True) if i != j else 0)
    return theorem1(_rebind(sig, K=sig.K + N))


def fresh_negative_gamma(sig):
    G = sp.diag(*[sp.Symbol(f"gn{k}", negative=True) for k in range(sig.p)])
    return theorem2(_rebind(sig, Gamma=G))


def fresh_negative_K(sig):
    return theorem2(_rebind(sig, K=sp.diag(*[sp.Symbol(f"kn{i}", negative=True) for i in range(sig.n)])))


CASES = [
    Case("no reference acceleration", no_reference_acceleration, False, "eta_des_ddot := eta_des_dot in the "
         "signals is printed erratum 1: M0 (eta_des_ddot - eta_des_dot) is left over", "decomposition"),
    Case("an unused reference velocity rebound", unused_reference_rebound, True,
         "Theorem 1 reads eta_des_ddot, not eta_des_dot: what it computes is unchanged"),
    Case("H0 = 0 in the signals", zero_H0, False, "the plant's H0 is not compensated: -S^T H0 is left over",
         "decomposition"),
    Case("H0 = 0, restored", zero_H0_restored, True, "the law adds H0 itself: the same tau as Theorem 2"),
    Case("M0 doubled in the signals", doubled_M0, False, "the plant's inertia is M0 + M_Delta, not 2 M0 + M_Delta: "
         "S^T M0 S_r is left over", "decomposition"),
    Case("time frozen in the signals", frozen_time, False, "t := 0 makes the law's c = delta, a constant: "
         "not integrable", "c(t) positive and integrable"),
    Case("sigma = 0", sigma_zero, False, "c = delta does not decay (erratum 2 in disguise)",
         "c(t) positive and integrable"),
    Case("sigma negative", sigma_negative, False, "c = delta exp(sigma t) grows", "c(t) positive and integrable"),
    Case("sigma (1 - kappa), kappa >= 1", sigma_kappa_past_one, False, "the rate sigma (1 - kappa) <= 0",
         "c(t) positive and integrable"),
    Case("sigma (1 + kappa)", sigma_kappa_below_one, True, "a faster decay is integrable too"),
    Case("delta negative", delta_negative, False, "c < 0: x^2/(x + c) >= x - c needs c > 0", "c(t) positive"),
    Case("c with a half-life, sigma = ln 2 / T", half_life, True, "2^(-t/T) = exp(-t ln 2 / T)"),
    Case("c with a half-life as the law's c", half_life_own_c, True, "delta 2^(-t/T): integral delta T / ln 2"),
    Case("c with a negative half-life", half_life_negative, False, "T < 0: 2^(-t/T) grows",
         "c(t) positive and integrable"),
    Case("floor declared", floor_declared, True, "c = delta exp(-sigma t) + c_min with its floor declared: an "
         "ultimate bound"),
    Case("floor not declared", floor_undeclared, False, "c does not decay to 0 and the law claims it does",
         "c(t) positive and integrable"),
    Case("floor declared at half its size", floor_misdeclared, False, "the declared floor is not c's constant part",
         "c(t) positive and integrable"),
    Case("adapts the first three parameters only", first_three_only, False, "right at p <= 3 only: "
         "S^T zeta_k Theta_tilde_k survives for k >= 3", "every size"),
    Case("adapts all but the eighth parameter", all_but_the_eighth, False, "right at p <= 7 only",
         "every size"),
    Case("a term at n = 4 only", extra_term_at_n4, False, "-K S at n = 4 leaves +S^T K S", "every size"),
    Case("a gain per parameter", per_parameter_gains, True, "diag(g_k), g_k > 0, at every p"),
    Case("the update written as a loop", loop_over_parameters, True, "the same Gamma zeta^T S at every size"),
    Case("projection onto a box of numbers", numeric_box, True, "theta_c = 0, theta_r = 1/2: the search samples "
         "Theta_p in that box"),
    Case("projection of numbers acting inside the box", numeric_box_acting_inside, False,
         "the switch acts from half the half-width on", "remainder <= 0"),
    Case("dead-zone radius growing with beta_hat", radius_grows_with_beta_hat, True,
         "epsilon (1 + beta_hat) is a radius once beta_hat >= 0 is established"),
    Case("dead-zone width shrinking with beta_hat", width_shrinks_with_beta_hat, False,
         "width (1 - beta_hat) <= 0 for beta_hat >= 1: the switch leaves [0, 1] or divides by 0", "dead-zone switch"),
    Case("dead zone on ||S||", dead_zone_on_S, True, "w = 1 wherever ||S|| >= epsilon + width"),
    Case("dead zone on ||S||, inverted", dead_zone_on_S_inverted, False, "1 - w is 0 outside the zone",
         "dead-zone switch"),
    Case("dead zone on a weighted norm", dead_zone_weighted_norm, True, "w = 1 wherever sqrt(e^T W e) >= "
         "epsilon + width"),
    Case("Gamma = P^-1", gamma_inverse, True, "the inverse of a positive definite matrix is"),
    Case("Gamma = P Q P", gamma_congruence, True, "a congruence of Q > 0 by the invertible P"),
    Case("Gamma = P Q", gamma_product, False, "not symmetric; its symmetric part can be indefinite",
         "Gamma positive definite"),
    Case("norms written sqrt(expand(x^T x))", expanded_norms, True, "at n = 1 the same as Abs(x)"),
    Case("norms written sqrt(expand(x^T x)), half the rate", expanded_norms_halved, False,
         "alpha_hat_dot with ||S_r|| ||S|| / 2 leaves alpha_tilde ||S|| ||S_r|| / 2", "decomposition"),
    Case("K with an antisymmetric part", non_symmetric_K, True, "a quadratic form reads the symmetric part, K's own"),
    Case("K with an arbitrary off-diagonal part", non_symmetric_K_indefinite, False,
         "its symmetric part is not shown positive definite", "K positive definite"),
    Case("Gamma of fresh negative symbols", fresh_negative_gamma, False, "Gamma < 0: V indefinite (and no crash on "
         "a singular draw)", "Gamma positive definite"),
    Case("K of fresh negative symbols", fresh_negative_K, False, "K < 0", "K positive definite"),
]


# --------------------------------------------------------------------------- switches and norms written otherwise

def ramp_by_min_max(sig):
    law = remark5(sig)
    w = sp.Min(1, sp.Max(0, (norm(sig.e) - sig.epsilon) / sig.width))
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def ramp_by_min_max_above_one(sig):
    law = remark5(sig)
    w = sp.Min(2, sp.Max(0, (norm(sig.e) - sig.epsilon) / sig.width))
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def discontinuous_dead_zone(sig):
    # The paper's own Remark 5: beta_hat adapts only outside ||e|| <= epsilon, a jump at the radius.
    law = remark5(sig)
    w = sp.Piecewise((0, norm(sig.e) <= sig.epsilon), (1, True))
    return dataclasses.replace(law, dead_zone_beta=w, beta_hat_dot=sig.gamma_b * w * norm(law.S))


def matrix_norm_method(sig):
    law = theorem2(sig)
    S, S_r = law.S, law.S_r
    nS, nSr = S.norm(), S_r.norm()
    tau_a = sig.zeta * sig.Theta_hat + sig.alpha_hat * (S / 2 + sig.alpha_hat * S * nSr**2
                                                        / (sig.alpha_hat * nSr * nS + law.c))
    tau_a += sig.beta_hat**2 * S / (nS * sig.beta_hat + law.c)
    return dataclasses.replace(law, tau_eta=sig.K * S + sig.M0 * S_r + sig.H0 + tau_a,
                               alpha_hat_dot=sig.gamma_a * ((S.T * S)[0] / 2 + nSr * nS),
                               beta_hat_dot=sig.gamma_b * nS)


def float_gains(sig):
    return theorem1(_rebind(sig, K=0.3 * sig.K, Gamma=2.5 * sig.Gamma, gamma_a=0.1 * sig.gamma_a))


CASES += [
    Case("dead zone as min(1, max(0, ...))", ramp_by_min_max, True, "a C^0 ramp: in [0, 1], 1 wherever ||e|| >= "
         "epsilon + width"),
    Case("dead zone as min(2, max(0, ...))", ramp_by_min_max_above_one, False, "reaches 2 outside the zone",
         "dead-zone switch"),
    Case("dead zone with a jump (the paper's)", discontinuous_dead_zone, True, "0 inside ||e|| <= epsilon, 1 outside"),
    Case("norms by Matrix.norm()", matrix_norm_method, True, "sqrt(|x_i|^2 + ...) = sqrt(x^T x) for real x"),
    Case("gains scaled by floats", float_gains, True, "0.3 K, 2.5 Gamma, 0.1 gamma_a: binary fractions, exact"),
]
