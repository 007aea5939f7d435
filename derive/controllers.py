"""The paper's controllers, declared once over abstract signals.

Each law is a :class:`ControllerLaw` of SymPy expressions over the symbols of
:class:`Signals`: the closed-loop code generator binds ``zeta`` and ``H0`` to
the vehicle model's expressions (``Let``), and the Lyapunov verifier treats
them as free symbols under the stated assumptions, so that both read the very
same declaration. The registry of laws (names, options, gains) is
:mod:`auvrac.core.laws`; :func:`declare` looks a name up there.

Laws as corrected in ``shared/paper/CORRECTIONS.md`` (paper eq. 6-10, 22, 23,
29); ``errata`` reproduce each printed erratum for the verifier:

- erratum 1 ``S_r``: S_r = eta_des_dot + e_dot (printed) vs eta_des_ddot + e_dot;
- erratum 2 ``c_constant``: c = delta exp(-sigma) (printed) vs c(t) = delta exp(-sigma t);
- erratum 3 ``tau_s_sign``: tau_s = -S/(2 rho) (printed) vs +S/(2 rho);
- erratum 4 ``gamma_update``: Theta_hat_dot = Gamma S zeta with Gamma < 0
  (printed; the shapes do not match, the conformable reading is
  Gamma zeta^T S with Gamma negative definite) vs Gamma zeta^T S, Gamma > 0.

Norms are the exact Euclidean norm sqrt(x^T x); the generated code uses a
square root whose derivative at 0 is 0, equal in value everywhere. The
Remark 5 dead zone is a C^1 smoothstep w(||e||) that is exactly 0 for
||e|| <= epsilon and 1 for ||e|| >= epsilon + width: the running law and the
verified law are the same expression.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp

from auvrac.core.laws import GAINS, law_info

from .matrices import positive_definite_matrix
from .projection import Projection, with_projection

__all__ = ["Signals", "ControllerLaw", "Projection", "with_projection", "signals", "norm", "symbol_column",
           "smoothstep_dead_zone", "theorem1",
           "theorem2", "remark5", "ERRATA", "declare", "IMPLEMENTABLE"]

#: The printed errata of the paper that ``errata`` can reproduce.
ERRATA = ("S_r", "c_constant", "tau_s_sign", "gamma_update")

#: Fields of :class:`Signals` a law may read: what a vehicle's computer has (measurements,
#: reference, estimates, model, gains, time). The plant's true values are not among them.
IMPLEMENTABLE = ("t", "e", "e_dot", "eta_des_dot", "eta_des_ddot", "zeta", "H0", "g_eta", "Theta_hat",
                 "alpha_hat", "beta_hat", "sat", "K", "K_lin", "M0", "Gamma", "gamma_a", "gamma_b", "rho", "delta",
                 "sigma", "c_min", "epsilon", "width", "theta_c", "theta_r", "proj_eps")


def symbol_column(name: str, k: int) -> sp.Matrix:
    """A column of k real symbols ``name0 ... name{k-1}``.

    Parameters
    ----------
    name : str
        Prefix of the symbol names.
    k : int
        Number of symbols.
    """
    return sp.Matrix(sp.symbols(f"{name}0:{k}", real=True)) if k else sp.zeros(0, 1)


def norm(x: sp.Matrix) -> sp.Expr:
    """Euclidean norm sqrt(x^T x) of a column of real expressions.

    Parameters
    ----------
    x : sp.Matrix
    """
    return sp.sqrt(sum((xi**2 for xi in x), sp.S.Zero))


@dataclass(frozen=True)
class Signals:
    """Abstract symbols a controller law is written in.

    Attributes
    ----------
    n, p : int
        Degrees of freedom and number of adapted parameters.
    t : Symbol
        Time, s.
    e, e_dot : Matrix (n, 1)
        Tracking error eta_des - eta and its derivative.
    eta_des_dot, eta_des_ddot : Matrix (n, 1)
        Reference velocity and acceleration (earth frame).
    zeta : Matrix (n, p)
        Regressor.
    H0 : Matrix (n, 1)
        Known part of H (optionally with g_eta).
    g_eta : Matrix (n, 1)
        The nominal model's restoring forces in the earth frame (Fossen eq. 7.190),
        N and N m: for laws with gravity compensation (the PD and LQR baselines).
    Theta_hat : Matrix (p, 1)
    alpha_hat, beta_hat : Symbol
        Real: their signs are derived by the verifier from the update laws.
    sat : Symbol
        The allocation's saturation indicator, in [0, 1] (1: an actuator is at its
        limit; always 0 with ideal actuators).
    K, M0 : Matrix (n, n)
        Gain (declared positive definite) and nominal inertia (symmetric,
        declared positive definite: it is the nominal model's M_eta).
    K_lin : Matrix (n, 2 n)
        A constant state-feedback gain on [e; e_dot] (the LQR baseline's, computed
        at run time from the model linearised at the set-point).
    Gamma : Matrix (p, p)
        Adaptation gain, declared positive definite.
    gamma_a, gamma_b, rho, delta, sigma, c_min, epsilon, width, proj_eps : Symbol
        Positive constants (adaptation gains, attenuation level, c(t) = delta
        exp(-sigma t) [+ c_min, the floor of a sampled law], dead-zone radius
        and transition width, projection boundary layer); see
        :data:`auvrac.core.laws.GAINS`.
    theta_c, theta_r : Matrix (p, 1)
        Centre and half-widths (> 0) of the box the projection keeps Theta_hat in;
        the plant's Theta_p is assumed inside it (laws with projection only).
    """

    n: int
    p: int
    t: sp.Symbol
    e: sp.Matrix
    e_dot: sp.Matrix
    eta_des_dot: sp.Matrix
    eta_des_ddot: sp.Matrix
    zeta: sp.Matrix
    H0: sp.Matrix
    g_eta: sp.Matrix
    Theta_hat: sp.Matrix
    alpha_hat: sp.Symbol
    beta_hat: sp.Symbol
    sat: sp.Symbol
    K: sp.Matrix
    K_lin: sp.Matrix
    M0: sp.Matrix
    Gamma: sp.Matrix
    gamma_a: sp.Symbol
    gamma_b: sp.Symbol
    rho: sp.Symbol
    delta: sp.Symbol
    sigma: sp.Symbol
    c_min: sp.Symbol
    epsilon: sp.Symbol
    width: sp.Symbol
    proj_eps: sp.Symbol
    theta_c: sp.Matrix
    theta_r: sp.Matrix

    def gains(self) -> list[sp.Expr]:
        """The scalar gains, in the order of :data:`auvrac.core.laws.GAINS`."""
        return [getattr(self, g.signal) for g in GAINS]


def signals(n: int = 6, p: int = 12) -> Signals:
    """Fresh abstract signals for an n-DOF vehicle with p adapted parameters.

    The symbols are built once per (n, p) (SymPy identifies a symbol by its name and
    assumptions, so every call would build equal ones); each call gets its own copies
    of the matrices, so a declaration that assigns into one cannot change another's.

    Parameters
    ----------
    n : int
        degrees of freedom
    p : int
        number of adapted parameters
    """
    built = _signals(n, p)
    return dataclasses.replace(built, **{f.name: getattr(built, f.name).copy() for f in dataclasses.fields(built)
                                         if isinstance(getattr(built, f.name), sp.MatrixBase)})


@functools.cache
def _signals(n: int, p: int) -> Signals:
    col = symbol_column
    pos = lambda name: sp.Symbol(name, positive=True)  # noqa: E731
    return Signals(
        n=n, p=p, t=sp.Symbol("t", nonnegative=True), e=col("e", n), e_dot=col("e_dot", n),
        eta_des_dot=col("eta_des_dot", n), eta_des_ddot=col("eta_des_ddot", n),
        zeta=sp.Matrix(n, p, lambda i, j: sp.Symbol(f"zeta_{i}_{j}", real=True)),
        H0=col("H0_", n), g_eta=col("g_eta_", n), Theta_hat=col("Theta_hat", p),
        alpha_hat=sp.Symbol("alpha_hat", real=True), beta_hat=sp.Symbol("beta_hat", real=True),
        sat=sp.Symbol("sat", nonnegative=True), K=positive_definite_matrix("K", n),
        K_lin=sp.Matrix(n, 2 * n, lambda i, j: sp.Symbol(f"K_lin_{i}_{j}", real=True)),
        M0=positive_definite_matrix("M0", n),
        Gamma=positive_definite_matrix("Gamma", p),
        theta_c=col("theta_c", p), theta_r=sp.Matrix([pos(f"theta_r{i}") for i in range(p)]) if p else sp.zeros(0, 1),
        **{g.signal: pos(g.signal) for g in GAINS},
    )


def smoothstep_dead_zone(r: sp.Expr, epsilon: sp.Expr, width: sp.Expr) -> sp.Expr:
    """w(r) = 0 for r <= epsilon, 1 for r >= epsilon + width, C^1 smoothstep between.

    The Remark 5 switch ("eta" in the paper: gamma_beta if ||e|| > epsilon,
    else 0), made continuously differentiable so that CVODES does not stall
    on a jump inside a step; it stays exactly 0 inside the dead zone.

    Parameters
    ----------
    r : Expr
        ||e||, m and rad
    epsilon : Expr
        dead-zone radius
    width : Expr
        transition width
    """
    u = (r - epsilon) / width
    return sp.Piecewise((0, r <= epsilon), (1, r >= epsilon + width), (3 * u**2 - 2 * u**3, True))


@dataclass(frozen=True)
class ControllerLaw:
    """A declared control law and its Lyapunov claim.

    Attributes
    ----------
    name : str
        ``theorem1``, ``theorem2`` or ``remark5`` (with suffixes for options).
    description : str
    sig : Signals
        The signals and gains the law is written in (a law may scale the gains).
    S, S_r : Matrix (n, 1)
        Error metrics.
    c : Expr
        The smoothing term c(t).
    tau_a, tau_s : Matrix (n, 1)
        Adaptive and robust subcontrollers.
    tau_eta : Matrix (n, 1)
        Control law eq. (6), earth frame; the force is tau = J^T tau_eta.
    Theta_hat_dot : Matrix (p, 1)
    alpha_hat_dot, beta_hat_dot : Expr
    uses_beta : bool
        Whether beta_hat and U = V + beta_tilde^2/(2 gamma_b) belong to the law.
    dead_zone_beta, dead_zone_alpha : Expr or None
        The switches w on the beta_hat and alpha_hat updates (a dead zone in
        ||e||, the saturation indicator, or both). The claim adds (1 - w) times
        the update's term, and promises w = 1 wherever ||e|| >= epsilon + width
        (outside the dead zone) and, for a saturation-aware law, no actuator
        saturates (sat = 0).
    errata : tuple of str
        Printed errata reproduced (empty for the corrected law).
    c_floor : Expr, optional
        The constant part of ``c`` the law declares (c_min for a law with a floor,
        :mod:`~auvrac.derive.smoothing`): its claim is then an ultimate bound, not
        convergence. None: c must be integrable.
    projection : Projection, optional
        The parts of a projected Theta_hat update (:func:`with_projection`); the
        verifier recomputes its remainder from them and checks each part.
    claim_extra : callable, optional
        ``claim_extra(law, plant) -> (bound_terms, [LemmaInstance, ...])`` for a
        law of one's own whose bound differs from the theorem's: the terms are
        added to the claimed bound, the lemma instances to the remainders
        (``plant`` is a :class:`~auvrac.derive.claims.PlantSymbols`).
    """

    name: str
    description: str
    sig: Signals
    S: sp.Matrix
    S_r: sp.Matrix
    c: sp.Expr
    tau_a: sp.Matrix
    tau_s: sp.Matrix
    tau_eta: sp.Matrix
    Theta_hat_dot: sp.Matrix
    alpha_hat_dot: sp.Expr
    beta_hat_dot: sp.Expr
    uses_beta: bool
    dead_zone_beta: sp.Expr | None = None
    dead_zone_alpha: sp.Expr | None = None
    errata: tuple[str, ...] = field(default=())
    claim_extra: Callable | None = None
    saturation_aware: bool = False
    projection: Projection | None = None
    c_floor: sp.Expr | None = None

    def expressions(self) -> list[sp.Expr]:
        """What the law computes from its signals: tau_eta, the update laws and the dead-zone weights."""
        out = [*self.tau_eta, *self.Theta_hat_dot, self.alpha_hat_dot, self.beta_hat_dot]
        out += [w for w in (self.dead_zone_alpha, self.dead_zone_beta) if w is not None]
        return [sp.sympify(e) for e in out]

    def reads(self, signal: sp.Matrix) -> bool:
        """Whether any of :meth:`expressions` reads a symbol of ``signal`` (a Signals matrix)."""
        used = set().union(*(e.free_symbols for e in self.expressions()))
        return bool(used & set(signal))


def _common(sig: Signals, errata: tuple[str, ...], c_floor: bool = False):
    for name in errata:
        if name not in ERRATA:
            raise ValueError(f"unknown erratum {name!r}; known: {', '.join(ERRATA)}")
    if "gamma_update" in errata:
        # Printed "Gamma S zeta" with "Gamma < 0": the conformable reading, Gamma zeta^T S
        # with a negative definite Gamma; V (eq. 11) then carries that Gamma's inverse.
        sig = dataclasses.replace(sig, Gamma=-sig.Gamma)
    S = sig.e_dot + sig.e                                         # paper, after eq. 5
    if "S_r" in errata:
        S_r = sig.eta_des_dot + sig.e_dot                         # as printed (erratum 1)
    else:
        S_r = sig.eta_des_ddot + sig.e_dot                        # corrected
    if "c_constant" in errata:
        c = sig.delta * sp.exp(-sig.sigma)                        # as printed (erratum 2)
    else:
        c = sig.delta * sp.exp(-sig.sigma * sig.t)                # corrected c(t)
    if c_floor:
        # A floor for a sampled law (derive/smoothing.py): c >= c_min keeps the robust gain
        # beta_hat^2 / c bounded; a smooth upper bound of max(delta exp(-sigma t), c_min).
        c = c + sig.c_min
    nS, nSr = norm(S), norm(S_r)
    # tau_a1, paper eq. 7 with c(t)
    tau_a1 = sig.zeta * sig.Theta_hat + sig.alpha_hat * (
        S / 2 + sig.alpha_hat * S * nSr**2 / (sig.alpha_hat * nSr * nS + c))
    Theta_hat_dot = sig.Gamma * sig.zeta.T * S                    # eq. 9, corrected
    alpha_rate = sig.gamma_a * ((S.T * S)[0] / 2 + nSr * nS)      # eq. 10
    return sig, S, S_r, c, nS, nSr, tau_a1, Theta_hat_dot, alpha_rate


def theorem1(sig: Signals, errata: tuple[str, ...] = ()) -> ControllerLaw:
    """Theorem 1: adaptive H-infinity control for d in L2 (paper eq. 6-10).

    tau_eta = K S + M0 S_r + H0 + tau_a1 + tau_s, tau_s = +S/(2 rho).

    Parameters
    ----------
    sig : Signals
        abstract signals
    errata : tuple of str
        printed errata to reproduce (see ERRATA)
    """
    sig, S, S_r, c, _, _, tau_a1, Theta_hat_dot, alpha_rate = _common(sig, errata)
    sign = -1 if "tau_s_sign" in errata else 1
    tau_s = sign * S / (2 * sig.rho)                               # eq. 8 (corrected sign)
    tau_eta = sig.K * S + sig.M0 * S_r + sig.H0 + tau_a1 + tau_s   # eq. 6
    return ControllerLaw("theorem1", "Theorem 1, adaptive H-infinity (d in L2)", sig, S, S_r, c,
                         tau_a1, tau_s, tau_eta, Theta_hat_dot, alpha_rate, sp.S.Zero, False,
                         errata=tuple(errata))


def theorem2(sig: Signals, errata: tuple[str, ...] = (), dead_zone_alpha: bool = False,
             anti_windup: bool = False, projection: bool = False, c_floor: bool = False) -> ControllerLaw:
    """Theorem 2: robust adaptive control for bounded perturbations (paper eq. 22, 23).

    tau_s = 0, tau_a = tau_a1 + beta_hat^2 S / (||S|| beta_hat + c(t)),
    beta_hat_dot = gamma_b ||S||.

    Parameters
    ----------
    sig : Signals
        abstract signals
    errata : tuple of str
        printed errata to reproduce
    dead_zone_alpha : bool
        also a dead zone on alpha_hat_dot
    anti_windup : bool
        stop the alpha_hat and beta_hat updates while an actuator saturates:
        both rates times (1 - sat)
    projection : bool
        keep Theta_hat in a box (:func:`with_projection`)
    c_floor : bool
        c(t) = delta exp(-sigma t) + c_min: the robust gain stays <= beta_hat^2 / c_min when
        sampled; the claim is then an ultimate bound (derive/smoothing.py)
    """
    if "tau_s_sign" in errata:
        raise ValueError("erratum 'tau_s_sign' concerns Theorem 1 only (Theorem 2 has tau_s = 0)")
    sig, S, S_r, c, nS, _, tau_a1, Theta_hat_dot, alpha_rate = _common(sig, errata, c_floor)
    tau_a = tau_a1 + sig.beta_hat**2 * S / (nS * sig.beta_hat + c)  # eq. 22
    tau_s = sp.zeros(sig.n, 1)
    tau_eta = sig.K * S + sig.M0 * S_r + sig.H0 + tau_a             # eq. 6
    w_alpha = smoothstep_dead_zone(norm(sig.e), sig.epsilon, sig.width) if dead_zone_alpha else None
    w_beta = None
    if anti_windup:                                                 # conditional adaptation
        w_alpha = (1 - sig.sat) * (w_alpha if w_alpha is not None else 1)
        w_beta = 1 - sig.sat
    law = ControllerLaw("theorem2" + ("-alpha-dz" if dead_zone_alpha else "") + ("-aw" if anti_windup else "")
                        + ("-floor" if c_floor else ""),
                        "Theorem 2, robust adaptive (bounded perturbations)", sig, S, S_r, c, tau_a,
                        tau_s, tau_eta, Theta_hat_dot,
                        alpha_rate * (w_alpha if w_alpha is not None else 1),
                        sig.gamma_b * nS * (w_beta if w_beta is not None else 1), True, w_beta, w_alpha,
                        tuple(errata), saturation_aware=anti_windup,
                        c_floor=sig.c_min if c_floor else None)  # eq. 23
    return with_projection(law) if projection else law


def remark5(sig: Signals, errata: tuple[str, ...] = (), dead_zone_alpha: bool = False,
            anti_windup: bool = False, projection: bool = False, c_floor: bool = False) -> ControllerLaw:
    """Remark 5: Theorem 2 with a dead zone on beta_hat (paper eq. 29).

    beta_hat_dot = gamma_b w(||e||) ||S||, w = 0 inside ||e|| <= epsilon.

    Parameters
    ----------
    sig : Signals
        abstract signals
    errata : tuple of str
        printed errata to reproduce
    dead_zone_alpha : bool
        also a dead zone on alpha_hat_dot
    anti_windup : bool
        stop the alpha_hat and beta_hat updates while an actuator saturates
    projection : bool
        keep Theta_hat in a box (:func:`with_projection`)
    c_floor : bool
        c(t) with the floor c_min (see :func:`theorem2`)
    """
    base = theorem2(sig, errata, dead_zone_alpha, anti_windup, projection, c_floor)
    w = smoothstep_dead_zone(norm(base.sig.e), base.sig.epsilon, base.sig.width)
    if anti_windup:
        w = w * (1 - base.sig.sat)
    return dataclasses.replace(base, name="remark5" + ("-alpha-dz" if dead_zone_alpha else "")
                               + ("-aw" if anti_windup else "") + ("-floor" if c_floor else ""),
                               description="Remark 5, Theorem 2 with a dead zone on beta_hat",
                               beta_hat_dot=base.sig.gamma_b * w * norm(base.S), dead_zone_beta=w)


def _declaration(path: str) -> Callable:
    module, _, function = path.rpartition(":")
    target = importlib.import_module(module) if module else importlib.import_module(__name__)
    try:
        return getattr(target, function)
    except AttributeError:
        raise ValueError(f"the law registry names {path!r}, which does not exist") from None


def declare(name: str, sig: Signals, errata: tuple[str, ...] = ()) -> ControllerLaw:
    """The registered law called ``name`` (:mod:`auvrac.core.laws`), declared over ``sig``.

    Parameters
    ----------
    name : str
        law name
    sig : Signals
        abstract signals
    errata : tuple of str
        printed errata to reproduce

    Raises
    ------
    BadInputError
        For an unknown name, listing the known ones.
    """
    info = law_info(name)
    law = _declaration(info.declaration)(sig, tuple(errata), **info.options)
    return law if law.name == name else dataclasses.replace(law, name=name)
