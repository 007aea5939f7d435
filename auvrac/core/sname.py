"""SNAME (1950) names of hydrodynamic derivatives, parsed into monomials.

A derivative's name encodes the force or moment it contributes to and the
monomial of body velocities it multiplies, so that any coefficient set a paper
lists can be written into a vehicle file without code:

=============  ===========================  ==============================
name           meaning                      contributes
=============  ===========================  ==============================
``X_udot``     added mass                   ``-X_udot * u_dot`` to M_A
``Y_rdot``     added mass, off-diagonal     ``M_A[1, 5] = -Y_rdot``
``X_u|u|``     quadratic drag               ``X_u|u| * u * |u|`` to X
``Y_uv``       speed-dependent lift         ``Y_uv * u * v`` to Y
``M_uq``       speed-dependent damping      ``M_uq * u * q`` to M
``X_u``        linear damping               ``X_u * u`` to X
=============  ===========================  ==============================

Rows are X, Y, Z (forces, N) and K, M, N (moments, N m); velocity letters are
u, v, w (m/s) and p, q, r (rad/s). A factor written ``|v|`` is the absolute
value of v.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = [
    "ROWS",
    "VELOCITIES",
    "AddedMassName",
    "DampingName",
    "parse_added_mass",
    "parse_damping",
]

#: Force/moment letters in the order of tau = [X, Y, Z, K, M, N].
ROWS = ("X", "Y", "Z", "K", "M", "N")
#: Body velocity letters in the order of nu = [u, v, w, p, q, r].
VELOCITIES = ("u", "v", "w", "p", "q", "r")

_ADDED_MASS = re.compile(r"^([XYZKMN])_([uvwpqr])dot$")
_DAMPING = re.compile(r"^([XYZKMN])_((?:\|[uvwpqr]\||[uvwpqr])+)$")
_FACTOR = re.compile(r"\|([uvwpqr])\||([uvwpqr])")


@dataclass(frozen=True)
class AddedMassName:
    """An added-mass derivative such as ``Y_rdot``.

    Attributes
    ----------
    name : str
        The name as written.
    row : int
        Index of the force/moment (0..5 for X..N).
    col : int
        Index of the acceleration (0..5 for u_dot..r_dot).
    """

    name: str
    row: int
    col: int

    @property
    def canonical(self) -> str:
        """Name of the symmetric partner with row <= col (``N_vdot`` -> ``Y_rdot``)."""
        i, j = sorted((self.row, self.col))
        return f"{ROWS[i]}_{VELOCITIES[j]}dot"

    @property
    def unit(self) -> str:
        """SI unit of the dimensional value (kg, kg m or kg m^2)."""
        exponent = (self.row >= 3) + (self.col >= 3)
        return ("kg", "kg m", "kg m^2")[exponent]

    def prime_exponent(self) -> int:
        """Power k of L in ``dimensional = primed * (rho/2) * L^k``."""
        return 3 + (self.row >= 3) + (self.col >= 3)


@dataclass(frozen=True)
class DampingName:
    """A velocity derivative such as ``X_u|u|`` or ``N_ur``.

    Attributes
    ----------
    name : str
        The name as written.
    row : int
        Index of the force/moment (0..5 for X..N).
    factors : tuple of (int, bool)
        The monomial: velocity index and whether the factor is ``|.|``.
    """

    name: str
    row: int
    factors: tuple[tuple[int, bool], ...]

    @property
    def degree(self) -> int:
        """Number of velocity factors in the monomial."""
        return len(self.factors)

    @property
    def monomial_key(self) -> tuple[int, tuple[tuple[int, bool], ...]]:
        """Row and sorted factors: two names with equal keys are the same term."""
        return (self.row, tuple(sorted(self.factors)))

    @property
    def column(self) -> int:
        """Column of D(nu) that carries this term, so that D(nu) nu = -f(nu).

        The factor equal to the row's own velocity if the monomial has one
        (a diagonal term, e.g. ``Y_uv`` -> column v), otherwise the last
        plain factor as written (``Y_ur`` -> column r). The remaining factors
        stay in the matrix entry.
        """
        plain = [i for i, is_abs in self.factors if not is_abs]
        if self.row in plain:
            return self.row
        return plain[-1]

    @property
    def n_rates(self) -> int:
        """Number of angular-rate factors (p, q, r) in the monomial."""
        return sum(1 for i, _ in self.factors if i >= 3)

    @property
    def unit(self) -> str:
        """SI unit of the dimensional value, e.g. ``N/((m/s)(rad/s))``."""
        top = "N m" if self.row >= 3 else "N"
        parts = ["(m/s)" if i < 3 else "(rad/s)" for i, _ in self.factors]
        return f"{top}/({''.join(parts)})" if len(parts) > 1 else f"{top}/{parts[0]}"

    def prime_exponents(self) -> tuple[int, int]:
        """Powers (k, n) in ``dimensional = primed * (rho/2) * L^k * U^n``.

        Forces scale as (rho/2) L^2 U^2 and moments as (rho/2) L^3 U^2; a
        linear velocity scales as U and a rate as U/L (Fossen 2021, App. D).
        """
        k = 2 + (self.row >= 3) + self.n_rates
        return k, 2 - self.degree


def parse_added_mass(name: str) -> AddedMassName:
    """Parse an added-mass derivative name such as ``Z_qdot``.

    Parameters
    ----------
    name : str
        SNAME name ``<F>_<v>dot`` with F in X, Y, Z, K, M, N and v in u..r.

    Returns
    -------
    AddedMassName

    Raises
    ------
    ValueError
        If the name is not of that form.
    """
    match = _ADDED_MASS.match(name)
    if match is None:
        raise ValueError(
            f"{name!r} is not an added-mass derivative name; expected "
            "'<F>_<v>dot' with F one of X Y Z K M N and v one of u v w p q r "
            "(e.g. 'X_udot', 'Y_rdot')"
        )
    return AddedMassName(name, ROWS.index(match[1]), VELOCITIES.index(match[2]))


def parse_damping(name: str) -> DampingName:
    """Parse a velocity-derivative name such as ``X_u|u|`` or ``M_uq``.

    Parameters
    ----------
    name : str
        SNAME name ``<F>_<factors>`` where each factor is a velocity letter
        or a velocity letter between bars (its absolute value).

    Returns
    -------
    DampingName

    Raises
    ------
    ValueError
        If the name is not of that form, or the monomial has no plain
        (non-absolute) factor, so that it cannot be written as D(nu) nu.
    """
    match = _DAMPING.match(name)
    if match is None:
        raise ValueError(
            f"{name!r} is not a velocity-derivative name; expected "
            "'<F>_<factors>' with F one of X Y Z K M N and factors from "
            "u v w p q r, '|v|' for an absolute value (e.g. 'X_u|u|', 'Y_uv', 'N_ur')"
        )
    factors = tuple(
        (VELOCITIES.index(a or b), bool(a)) for a, b in _FACTOR.findall(match[2])
    )
    if all(is_abs for _, is_abs in factors):
        raise ValueError(
            f"{name!r}: the monomial has only absolute-value factors, so it is an "
            "even function of nu and cannot be a damping term D(nu) nu; write "
            "one factor without bars"
        )
    return DampingName(name, ROWS.index(match[1]), factors)
