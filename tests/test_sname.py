"""SNAME derivative names: parsing, D(nu) columns, primed exponents."""

import pytest

from auvrac.core.sname import parse_added_mass, parse_damping


@pytest.mark.parametrize("name, row, factors, column", [
    ("X_u|u|", 0, ((0, False), (0, True)), 0),
    ("Y_uv", 1, ((0, False), (1, False)), 1),
    ("Y_ur", 1, ((0, False), (5, False)), 5),
    ("M_uw", 4, ((0, False), (2, False)), 2),
    ("N_r|r|", 5, ((5, False), (5, True)), 5),
    ("K_up", 3, ((0, False), (3, False)), 3),
    ("X_u", 0, ((0, False),), 0),
    ("X_vv", 0, ((1, False), (1, False)), 1),
    # one plain factor beside an absolute value that is not the row's (Fossen's cross-flow terms)
    ("Y_r|v|", 1, ((5, False), (1, True)), 5),
    ("N_v|r|", 5, ((1, False), (5, True)), 1),
    ("Z_uvq", 2, ((0, False), (1, False), (4, False)), 4),     # three plain factors: the last written
])
def test_damping_names(name, row, factors, column):
    d = parse_damping(name)
    assert (d.row, d.factors, d.column) == (row, factors, column)


@pytest.mark.parametrize("name, k", [
    ("Y_uv", 2), ("Y_ur", 3), ("N_uv", 3), ("K_up", 4), ("M_uq", 4), ("X_u|u|", 2), ("M_vv", 3),
])
def test_prime_exponents_degree_two(name, k):
    # VEHICLES.md: k = 2 for force per velocity^2, 3 for cross terms, 4 for moment per (u * rate).
    assert parse_damping(name).prime_exponents() == (k, 0)


@pytest.mark.parametrize("name, k, canonical", [
    ("X_udot", 3, "X_udot"), ("K_pdot", 5, "K_pdot"), ("N_vdot", 4, "Y_rdot"), ("M_wdot", 4, "Z_qdot"),
])
def test_added_mass_names(name, k, canonical):
    d = parse_added_mass(name)
    assert d.prime_exponent() == k and d.canonical == canonical


@pytest.mark.parametrize("bad", ["X_udt", "x_udot", "Q_udot", "X_", "X_uz", "X_|u|", "X_u|u", "Xu"])
def test_bad_names_are_rejected(bad):
    with pytest.raises(ValueError):
        parse_damping(bad)
    with pytest.raises(ValueError):
        parse_added_mass(bad)
