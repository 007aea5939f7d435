"""What the verifier hands back: a certificate of steps, each decided by a named engine.

:class:`Certificate` is the outcome of :func:`~auvrac.derive.verifier.verify`
for one law: every obligation of the proof as a :class:`StepResult`, the
claim, the assumptions, and (for a rejected law) a re-checked
counterexample with the entries that contribute most to it. It is plain
data: JSON-able (:meth:`Certificate.to_dict`) and back
(:func:`certificate_from_dict`), picklable for the worker processes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["StepResult", "Certificate", "ASSUMPTIONS", "certificate_from_dict"]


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


def certificate_from_dict(d: dict) -> Certificate:
    """A certificate back from :meth:`Certificate.to_dict`.

    Parameters
    ----------
    d : dict
    """
    return Certificate(d["law"], tuple(d["errata"]), d["claim"], [StepResult(**s) for s in d["steps"]],
                       d["counterexample"], [tuple(c) for c in d["contributions"]], d["margin"], d["seconds"],
                       d["assumptions"], d["constants"])
