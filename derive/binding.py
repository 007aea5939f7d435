"""The verifier owns the plant: a declared law is checked against the verifier's own signals.

A declaration ``declare(sig) -> ControllerLaw`` may scale or replace its
gains (that is the law's choice), but it may not redefine what the proof is
checked against: the reference and its derivatives, the regressor zeta, the
known force H0, the nominal inertia M0, time, the measured errors, the
estimates and the saturation indicator are the plant's and the computer's
signals, not the law's. A law whose ``Signals`` rebind one of them (a
reference generator without acceleration, ``eta_des_ddot := eta_des_dot``;
``H0 := 0``) has fed its controller other values; :func:`bind_to_plant`
puts the verifier's own signals back under it, so that the law is checked
as what it computes, against the true plant, and is refused where the claim
then fails, with the term that breaks it.

The error metrics of V are the verifier's too: S = e_dot + e (paper, after
eq. 5) and S_r = eta_des_ddot + e_dot (eq. 13 as corrected); the law's own
``S``, ``S_r`` are intermediate results of its computation, nothing more.
"""

from __future__ import annotations

import dataclasses

import sympy as sp

from .controllers import ControllerLaw, Signals

__all__ = ["PLANT_FIELDS", "GAIN_FIELDS", "bind_to_plant", "rebound_fields"]

#: Fields of Signals that belong to the plant, the reference or the vehicle's computer.
PLANT_FIELDS = ("t", "e", "e_dot", "eta_des_dot", "eta_des_ddot", "zeta", "H0", "g_eta", "Theta_hat", "alpha_hat",
                "beta_hat", "sat", "M0")
#: Fields a law may choose (its gains and the box it assumes the parameters in).
GAIN_FIELDS = tuple(f.name for f in dataclasses.fields(Signals) if f.name not in PLANT_FIELDS + ("n", "p"))


def _same(a, b) -> bool:
    if isinstance(a, sp.MatrixBase) or isinstance(b, sp.MatrixBase):
        return (isinstance(a, sp.MatrixBase) and isinstance(b, sp.MatrixBase) and a.shape == b.shape
                and all(sp.sympify(x) == sp.sympify(y) for x, y in zip(a, b, strict=True)))
    return sp.sympify(a) == sp.sympify(b)


def rebound_fields(law: ControllerLaw, canonical: Signals) -> list[str]:
    """The plant's signals that the law's ``Signals`` rebind (empty for a law that keeps them).

    Parameters
    ----------
    law : ControllerLaw
    canonical : Signals
        The verifier's signals at the law's size.
    """
    out = []
    for name in PLANT_FIELDS:
        try:
            if not _same(getattr(law.sig, name), getattr(canonical, name)):
                out.append(name)
        except (TypeError, ValueError, AttributeError):
            out.append(name)
    return out


def bind_to_plant(law: ControllerLaw, canonical: Signals) -> ControllerLaw:
    """``law`` with the verifier's plant signals, its own gains, and the verifier's S and S_r.

    Parameters
    ----------
    law : ControllerLaw
        As the declaration returned it.
    canonical : Signals
        The verifier's signals at the law's size (those the declaration was given).

    Returns
    -------
    ControllerLaw
        Its expressions (what it computes) unchanged.
    """
    gains = {name: getattr(law.sig, name) for name in GAIN_FIELDS}
    sig = dataclasses.replace(canonical, **gains)
    S = sig.e_dot + sig.e                      # paper, after eq. 5
    S_r = sig.eta_des_ddot + sig.e_dot         # eq. 13, corrected (erratum 1)
    return dataclasses.replace(law, sig=sig, S=S, S_r=S_r)
