"""Symbolic verification of a controller's Lyapunov bound (paper Theorems 1, 2, Remark 5).

For a declared :class:`~auvrac.derive.controllers.ControllerLaw` every
obligation of the proof is checked, none asserted. The law is first bound
to the verifier's own signals (:mod:`~auvrac.derive.binding`): the plant,
the reference and its derivatives, H0, zeta, M0, t and the error kinematics
are the verifier's, whatever the law's ``Signals`` rebind; the law's gains
are its own. Then (:mod:`~auvrac.derive.obligations`,
:mod:`~auvrac.derive.decomposition`):

1. the law is implementable: it reads only e, e_dot, the reference, zeta,
   H0, the estimates, its gains and t (never Theta_p, d, Delta, M_Delta or
   the bounds alpha, beta), and its gains are constants;
2. its gains are in range, decided from the declaration: K and Gamma
   positive definite (their symmetric parts), gamma_a, gamma_b or rho > 0,
   the projection's widths > 0, and c(t) > 0 and integrable (or integrable
   up to the floor the law declares, :mod:`~auvrac.derive.smoothing`);
3. its switches (dead zone, anti-windup) satisfy 0 <= w <= 1 everywhere and
   w = 1 on the region the claim names, in terms of the norm the switch reads
   (:mod:`~auvrac.derive.switches`);
4. alpha_hat >= 0 and beta_hat >= 0 follow by forward invariance from their
   update laws (decided together with 3, each using the other's facts);
5. every denominator of the law is non-zero (decided > 0 or < 0) and every
   square root's argument >= 0, wherever the law is evaluated;
6. V (eq. 11, 24) is positive definite;
7. V_dot by the chain rule along the closed loop, eta_dd eliminated with the
   plant through a multiplier found and checked (:mod:`~auvrac.derive.vdot`);
8. V_dot = claimed bound + remainders [+ slack], each remainder an instance
   of a lemma whose hypotheses are checked (:mod:`~auvrac.derive.lemmas`),
   a slack only if it is a non-positive quadratic form
   (:mod:`~auvrac.derive.slack`); the identity is decided by a normal form
   (:mod:`~auvrac.derive.identity`);
9. a search for counterexamples strictly inside the law's assumptions, each
   one re-evaluated from the closed loop's definitions
   (:mod:`~auvrac.derive.counterexamples`);
10. the declaration at every size up to n = 6, p = 12, at numeric points
    (:mod:`~auvrac.derive.genericity`).

A declaration ``declare(sig) -> ControllerLaw`` is checked symbolically at
:data:`SIZES`; the identity is decided symbolically at n = 1 and by exact
evaluation above. Sign obligations are decided by SymPy and replayed with
z3 where they are in its fragment; the certificate lists which engine
decided what. An obligation the verifier fails to decide, for whatever
reason inside it, is a failed step that says so: a law is never accepted,
and the verifier never stops, because of an internal failure.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp

from .binding import bind_to_plant, rebound_fields
from .certificate import ASSUMPTIONS, Certificate, StepResult, certificate_from_dict
from .claims import PlantSymbols, claimed_bound, plant_symbols
from .controllers import ControllerLaw, declare, signals
from .counterexamples import search
from .decomposition import SYMBOLIC_UP_TO, identity_step, lemma_context, standard_remainders
from .genericity import GENERIC_SIZES, check_every_size
from .identity import is_zero_by_evaluation, normal_form
from .lemmas import LemmaInstance
from .obligations import (
    constant_gains,
    defined_everywhere,
    gains_definite,
    gains_positive,
    implementable,
    lyapunov_positive,
    size_text,
    smoothing_term,
    switches_and_invariance,
    well_formed,
)
from .signs import Facts, z3_available
from .slack import SlackTemplate, recognize_slack
from .vdot import vdot_chain_rule, vdot_matrix_form

__all__ = ["Certificate", "StepResult", "verify", "verify_declaration", "SIZES", "VERIFY_P", "PlantSymbols",
           "plant_symbols", "VERIFIER_VERSION", "law_digest", "certificate_from_dict", "verify_job",
           "standard_remainders", "ASSUMPTIONS"]

#: (n, p) at which a declaration is checked symbolically; the last is the size of the search.
SIZES = ((1, 1), (2, 2), (6, 3))
#: Adapted parameters at the main size (the laws declared over signals(6, VERIFY_P) by callers).
VERIFY_P = 3
#: Sizes up to which V_dot is also derived by the generic chain rule and compared with the matrix form.
CHAIN_RULE_UP_TO = 2
#: Bumped when the verifier's verdicts may change; part of a certificate's cache key.
VERIFIER_VERSION = "5"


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


def _guarded(step: str, size: str, function: Callable, *args):
    """``function(*args)``, or a failed step naming the obligation that could not be decided."""
    try:
        return function(*args)
    except Exception as exc:                                    # noqa: BLE001 - a user's law: anything
        return StepResult(step, False, f"could not be decided: the verifier failed on this law with "
                          f"{type(exc).__name__}: {str(exc)[:300]}", "", "", size)


def _structure(size: _Size, rebound: list[str]) -> bool:
    """Steps 1-6 at one size; whether V_dot can be formed (the first steps passed)."""
    law, plant, steps = size.law, size.plant, size.steps
    where = size_text(law)
    result = _guarded("law reads only implementable signals", where, implementable, law, plant, rebound)
    step, size.constants = result if isinstance(result, tuple) else (result, [])
    steps.append(step)
    steps.append(_guarded("gains constant", where, constant_gains, law, plant))
    gain_steps = _guarded("K positive definite", where, gains_definite, law)
    gain_steps = gain_steps if isinstance(gain_steps, list) else [gain_steps]
    steps += gain_steps
    scalars = _guarded("gains > 0", where, gains_positive, law)
    steps += scalars if isinstance(scalars, list) else [scalars]
    zones = _guarded("estimates non-negative (forward invariance)", where, switches_and_invariance, law,
                     Facts().with_unit_interval(law.sig.sat))
    if isinstance(zones, tuple):
        zone_steps, size.facts = zones
    else:
        zone_steps, size.facts = [zones], Facts().with_unit_interval(law.sig.sat)
    steps += zone_steps
    steps.append(_guarded("c(t) positive and integrable", where, smoothing_term, law, size.facts))
    steps.append(_guarded("law defined everywhere", where, defined_everywhere, law, size.facts))
    steps.append(_guarded("V positive definite", where, lyapunov_positive, law, gain_steps))
    return all(s.passed for s in steps[:3])


def _vdot_step(size: _Size) -> bool:
    """Step 7 at one size: V_dot in matrix form, and by the chain rule at small sizes; whether it stands."""
    law, plant = size.law, size.plant
    n = law.sig.n
    size.Vdot = vdot_matrix_form(law, plant)
    if n > CHAIN_RULE_UP_TO:
        size.steps.append(StepResult("V_dot along the closed loop", True, "matrix form of the chain rule with constant "
                                     f"gains (shown at n <= {CHAIN_RULE_UP_TO} to equal the generic chain rule); "
                                     f"eta_dd eliminated with the plant ({'eq. 20-21' if law.uses_beta else 'eq. 5'})",
                                     "chain rule", "structure", size_text(law)))
        return True
    try:
        chain, _, note = vdot_chain_rule(law, plant)
    except ValueError as exc:
        size.steps.append(StepResult("V_dot along the closed loop", False, str(exc), "chain rule", "sympy",
                                     size_text(law)))
        return False
    agree = (normal_form(chain - size.Vdot)[0] if n <= SYMBOLIC_UP_TO else
             is_zero_by_evaluation(chain - size.Vdot, points=2, seed=7)[0])
    size.steps.append(StepResult("V_dot along the closed loop", agree,
                                 f"chain rule over e, e_dot, M_Delta and the update laws; eta_dd eliminated with the "
                                 f"plant ({'eq. 20-21' if law.uses_beta else 'eq. 5'}), multiplier {note}; "
                                 + ("agrees with the matrix form" if agree else "DISAGREES with the matrix form"),
                                 "chain rule", "sympy", size_text(law)))
    return agree


def _user_remainders(law: ControllerLaw, plant: PlantSymbols) -> list:
    """The lemma instances a law of one's own declares with its claim (``claim_extra``)."""
    if law.claim_extra is None:
        return []
    result = law.claim_extra(law, plant)
    if not (isinstance(result, tuple) and len(result) == 2):
        raise TypeError(f"the law's claim_extra returned a {type(result).__name__}, not (bound_terms, "
                        "[LemmaInstance, ...])")
    sp.sympify(result[0])
    return list(result[1])


def _decomposition(size: _Size) -> None:
    """Step 8 at one size: the claim, the remainders and each lemma's hypotheses (the identity comes later)."""
    law, plant = size.law, size.plant
    user = _user_remainders(law, plant)            # first: a claim_extra of the wrong kind is named as such
    claim = claimed_bound(law, plant)
    size.claim, size.bound = claim.text, claim.bound
    size.remainders = standard_remainders(law, plant) + user
    total = sum((r.remainder for r in size.remainders if isinstance(r, LemmaInstance)), sp.S.Zero)
    size.residual = size.Vdot - claim.bound - total
    context = lemma_context(plant, size.facts, law)
    for r in size.remainders:
        if not isinstance(r, LemmaInstance):
            size.steps.append(StepResult("remainder <= 0", False, f"{type(r).__name__} is not a LemmaInstance",
                                         "lemma", ""))
            continue
        ok, why, engine = r.check_with_engines(context)
        size.steps.append(StepResult(f"remainder <= 0 ({r.assumption})", ok, f"{r.statement}: {why}", r.lemma,
                                     engine, size_text(law)))


def _check_size(raw: object, canonical) -> _Size:
    """Steps 1-8 (but the identity) for a declaration's result at one size."""
    n, p = canonical.n, canonical.p
    plant = plant_symbols(n, p)
    first = well_formed(raw, n, p)
    law = bind_to_plant(raw, canonical) if first.passed else raw
    size = _Size(law, plant, [first], Facts())
    if not first.passed:
        return size
    if not _structure(size, rebound_fields(raw, canonical)):
        return size
    where = size_text(law)
    try:
        if _vdot_step(size):
            _decomposition(size)
    except Exception as exc:                                    # noqa: BLE001 - a user's law: anything
        size.residual = None
        size.steps.append(StepResult("decomposition V_dot = bound + remainders", False, "could not be decided: the "
                                     f"verifier failed on this law with {type(exc).__name__}: {str(exc)[:300]}",
                                     "", "", where))
    return size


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


def _identities(sizes: list[_Size], seed: int) -> SlackTemplate | None:
    """The identity at every size that got that far (a slack recognised at the smallest); the slack."""
    usable = [s for s in sizes if s.residual is not None]
    if not usable:
        return None
    small = usable[0]
    slack = None
    try:
        known = normal_form(small.residual) if small.law.sig.n <= SYMBOLIC_UP_TO else (True, 0)
        if not known[0]:
            slack, _ = recognize_slack(small.residual, small.law, small.plant, small.facts)
    except Exception:                                           # noqa: BLE001 - decided per size below
        known = None
    described = False
    for size in usable:
        step = _guarded("decomposition V_dot = bound + remainders", size_text(size.law), identity_step, size, slack,
                        seed, known if size is small else None, not described)
        described = described or not step.passed
        size.steps.append(step)
    return slack


def _search_step(main: _Size, points: int, seed: int, climb: int):
    """Step 9: the counterexample search at the main size; (step, result or None)."""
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
    return StepResult("counterexample search", result.point is None, detail, "sampling under the assumptions",
                      "numeric", size_text(main.law)), result


def _verify_sizes(raws: list, canonicals: list, points: int, seed: int, climb: int,
                  declared: Callable | None = None, workers: int = 1) -> Certificate:
    t0 = time.perf_counter()
    sizes = [_check_size(raw, canonical) for raw, canonical in zip(raws, canonicals, strict=True)]
    slack = _identities(sizes, seed)
    main = sizes[-1]
    extra, result = [], None
    if main.residual is not None and all(s.passed for s in main.steps[:3]):
        step = _guarded("counterexample search", size_text(main.law), _search_step, main, points, seed, climb)
        step, result = step if isinstance(step, tuple) else (step, None)
        extra.append(step)
    name = getattr(main.law, "name", "law")
    cert = _merge(name, getattr(main.law, "errata", ()), sizes, extra)
    if result is not None:
        cert.counterexample, cert.contributions, cert.margin = result.point, result.contributions, result.margin
    if declared is not None and cert.passed:
        ok, detail = _generic(declared, slack is not None, seed, workers)
        cert.steps.append(StepResult("every size up to n = 6, p = 12", ok, detail, "evaluation at numeric points",
                                     "numeric (40 digits)"))
    cert.claim = main.claim or cert.claim or "(the law is not well formed)"
    if not z3_available():
        cert.steps.append(StepResult("second engine", True, "z3 is not installed: sign obligations were decided by "
                                     "SymPy alone (pip install z3-solver)", "", ""))
    cert.seconds = time.perf_counter() - t0
    return cert


def _generic(declared: Callable, slack: bool, seed: int, workers: int) -> tuple[bool, str]:
    try:
        return check_every_size(declared, slack, seed, GENERIC_SIZES, workers)
    except Exception as exc:                                    # noqa: BLE001 - a user's law: anything
        return False, f"could not be decided: {type(exc).__name__}: {str(exc)[:300]}"


def verify(law: ControllerLaw, points: int = 10_000, seed: int = 0, climb: int = 20) -> Certificate:
    """Verify one declared law at its own size; see the module docstring.

    The law is checked against the verifier's signals of its size, as
    :func:`verify_declaration` does; a law at one size cannot be checked at the others.

    Parameters
    ----------
    law : ControllerLaw
        Declared over ``signals(n, p)`` (for example ``signals(6, VERIFY_P)``).
    points : int
        Random points of the counterexample search.
    seed : int
        Of the search.
    climb : int
        Rounds of local maximisation.

    Returns
    -------
    Certificate
    """
    return _verify_sizes([law], [signals(law.sig.n, law.sig.p)], points, seed, climb)


def verify_declaration(declared: Callable[[object], ControllerLaw], points: int = 10_000, seed: int = 0,
                       source: str = "", sizes: tuple = SIZES, climb: int = 20, workers: int = 1) -> Certificate:
    """Verify ``declared(sig)`` at every size of ``sizes`` (n, p), then up to (6, 12); see the module docstring.

    Parameters
    ----------
    declared : callable
        ``declared(signals) -> ControllerLaw``.
    points : int
        Random points of the counterexample search (at the last size).
    seed : int
        Of the search and of the numeric sizes.
    source : str
        Where the declaration comes from, for the report.
    sizes : tuple of (int, int)
        The symbolic sizes.
    climb : int
        Rounds of local maximisation.
    workers : int
        Processes for the numeric sizes (forked; 1 in a worker of a pool of laws).

    Returns
    -------
    Certificate
    """
    canonicals = [signals(n, p) for n, p in sizes]
    raws = [declared(signals(n, p)) for n, p in sizes]
    cert = _verify_sizes(raws, canonicals, points, seed, climb, declared, workers)
    if source:
        cert.assumptions.append(f"declared in {source}")
    return cert


def verify_job(job: tuple) -> Certificate:
    """Verify one registered law: ``job = (name, errata, points, seed)`` (picklable, for process pools).

    Parameters
    ----------
    job : tuple
    """
    name, errata, points, seed = job
    return verify_declaration(lambda sig: declare(name, sig, errata), points=points, seed=seed)


def _law_digest(law: ControllerLaw) -> str:
    parts = [law.name, ",".join(law.errata), str(law.uses_beta), sp.srepr(law.c), sp.srepr(law.c_floor)]
    for e in (*law.tau_eta, *law.Theta_hat_dot, law.alpha_hat_dot, law.beta_hat_dot, law.dead_zone_alpha,
              law.dead_zone_beta, *law.sig.K, *law.sig.Gamma, *law.sig.gains()):
        parts.append(sp.srepr(e))
    if law.claim_extra is not None:
        b, rems = law.claim_extra(law, plant_symbols(law.sig.n, law.sig.p))
        parts.append(sp.srepr(b))
        parts += [r.kind + sp.srepr(r.args) if isinstance(r, LemmaInstance) else repr(r) for r in rems]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def law_digest(name: str, errata: tuple = ()) -> str:
    """A hash of everything that defines a registered law's verdict (declaration, verifier, sizes).

    Parameters
    ----------
    name : str
    errata : tuple of str
    """
    law = declare(name, signals(*SIZES[-1]), tuple(errata))
    return hashlib.sha256(f"{VERIFIER_VERSION}|{_law_digest(law)}|{SIZES}|{GENERIC_SIZES}".encode()).hexdigest()
