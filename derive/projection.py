"""Theta_hat projected onto a box: the update law's option, and the parts the verifier checks.

Componentwise projection (Ioannou and Sun 1996, sec. 8.5.1, smoothed): the
outward part of z = zeta^T S is removed once an estimate is past the box
theta_c +- theta_r, through a C^1 switch over a boundary layer. The verifier
recomputes the projection's remainder from these parts and checks each one
(:func:`~auvrac.derive.lemmas.projection`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy as sp

from .lemmas import ramp

if TYPE_CHECKING:
    from .controllers import ControllerLaw

__all__ = ["Projection", "with_projection"]


@dataclass(frozen=True)
class Projection:
    """Theta_hat_dot = Gamma (z - m), m_i = chi_hi_i a_i - chi_lo_i b_i, z = zeta^T S.

    Attributes
    ----------
    z : Matrix (p, 1)
        The unprojected direction zeta^T S.
    chi_hi, chi_lo : Matrix (p, 1)
        Switches in [0, 1], zero while Theta_hat_i <= theta_c_i + theta_r_i (resp.
        >= theta_c_i - theta_r_i), one past the boundary layer.
    a, b : Matrix (p, 1)
        max(z_i, 0) and max(-z_i, 0): the outward parts of z removed.
    """

    z: sp.Matrix
    chi_hi: sp.Matrix
    chi_lo: sp.Matrix
    a: sp.Matrix
    b: sp.Matrix

    def m(self) -> sp.Matrix:
        """The part of z the projection removes."""
        return sp.Matrix([self.chi_hi[i] * self.a[i] - self.chi_lo[i] * self.b[i] for i in range(self.z.rows)])


def with_projection(law: ControllerLaw) -> ControllerLaw:
    """``law`` with Theta_hat kept in the box theta_c +- theta_r (a boundary layer proj_eps theta_r wide).

    Componentwise projection (Ioannou and Sun 1996, sec. 8.5.1, smoothed): the
    outward part of z_i = (zeta^T S)_i is removed once Theta_hat_i is past the
    box, Theta_hat_dot = Gamma (z - m). In V_dot the term Theta_tilde^T m adds
    sum_i (Theta_i - Theta_hat_i) m_i, <= 0 when Theta_p is in the box; with a
    diagonal Gamma the estimate never leaves the box by more than the layer.

    Parameters
    ----------
    law : ControllerLaw
    """
    sig = law.sig
    z = sig.zeta.T * law.S
    u = sp.Matrix([(sig.Theta_hat[i] - sig.theta_c[i]) / sig.theta_r[i] for i in range(sig.p)])
    chi_hi = sp.Matrix([ramp((u[i] - 1) / sig.proj_eps) for i in range(sig.p)])
    chi_lo = sp.Matrix([ramp((-u[i] - 1) / sig.proj_eps) for i in range(sig.p)])
    parts = Projection(z, chi_hi, chi_lo, z.applyfunc(lambda v: sp.Max(v, 0)), z.applyfunc(lambda v: sp.Max(-v, 0)))
    rate = sig.Gamma * (z - parts.m())
    return dataclasses.replace(law, Theta_hat_dot=rate, projection=parts, name=law.name + "-proj",
                               description=law.description + ", Theta_hat projected onto a box")
