"""The linear parametrisation H = H0 + zeta Theta_p (+ H_Delta), paper eq. 3 and 20."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .model import EarthModel
from .parameters import Parameter

__all__ = ["Regressor", "regressor"]


@dataclass(frozen=True)
class Regressor:
    """Split of the controller model's H into a known part and a regressor.

    Attributes
    ----------
    earth : EarthModel
        The controller's nominal model.
    adapted : tuple of Parameter
        Theta_p, in order.
    H0 : Matrix, shape (6, 1)
        H with every adapted parameter set to zero (the known part).
    zeta : Matrix, shape (6, p)
        dH/dTheta_p. H = J^-T (C nu + D nu - M a) is linear in the added-mass
        and velocity derivatives (C_A, M_A and D are), so H = H0 + zeta Theta_p
        holds identically.
    """

    earth: EarthModel
    adapted: tuple[Parameter, ...]
    H0: sp.Matrix
    zeta: sp.Matrix

    @property
    def theta(self) -> sp.Matrix:
        """Theta_p as a column of symbols."""
        return sp.Matrix([p.symbol for p in self.adapted])


def regressor(earth: EarthModel, adapted: tuple[str, ...]) -> Regressor:
    """Split H into H0 + zeta Theta_p for the ``adapted`` parameters.

    Parameters
    ----------
    earth : EarthModel
        Usually the controller's nominal model.
    adapted : tuple of str
        Names of the adapted parameters; each must be one of the model's
        added-mass or velocity derivatives (H must be linear in it).

    Returns
    -------
    Regressor

    Raises
    ------
    ValueError
        If a name is not an added-mass or velocity derivative of the model.
    """
    body = earth.body
    params = []
    for name in adapted:
        if name not in body.coefficients:
            raise ValueError(f"cannot adapt {name!r}: the {body.part} model of {body.vehicle} has "
                             f"no such hydrodynamic derivative; it has {', '.join(body.coefficients)}")
        params.append(next(p for p in body.parameters if p.name == name))
    symbols = [p.symbol for p in params]
    # Differentiate and substitute in the body frame, where the expressions are
    # small; a = J^-1 J_dot nu does not depend on any parameter.
    zero = {s: 0 for s in symbols}
    J_inv_T = body.J_inv.T
    velocity_forces = body.C * body.nu + body.D * body.nu
    H0 = J_inv_T * (velocity_forces.subs(zero) - body.M.subs(zero) * earth.a)
    columns = []
    for sym in symbols:
        dC = velocity_forces.diff(sym)
        dM = body.M.diff(sym)
        columns.append(dC - dM * earth.a)
    zeta = J_inv_T * sp.Matrix.hstack(*columns)
    return Regressor(earth=earth, adapted=tuple(params), H0=H0, zeta=zeta)
