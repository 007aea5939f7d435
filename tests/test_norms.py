"""runtime/norms.largest_spectral_norm: the same maximum as solving every eigenvalue problem."""

import doctest

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from auvrac.runtime import norms
from auvrac.runtime.norms import largest_spectral_norm


def _brute(A):
    return float(np.abs(np.linalg.eigvalsh(A)).max())


def test_examples_run():
    failures, tests = doctest.testmod(norms)
    assert tests >= 1 and failures == 0


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 400), rank_one=st.booleans(), drift=st.booleans())
def test_equals_the_brute_force_maximum(seed, n, rank_one, drift):
    rng = np.random.default_rng(seed)
    if rank_one:                                  # ||A||_2 = ||A||_F: the bound is tight, nothing may be pruned wrongly
        v = rng.standard_normal((n, 6, 1))
        A = v @ v.transpose(0, 2, 1) * rng.choice([-1.0, 1.0], (n, 1, 1))
    else:
        B = rng.standard_normal((n, 6, 6))
        A = (B + B.transpose(0, 2, 1)) / 2
    if drift:                                     # norms that grow along the run, as alpha's do
        A = A * np.linspace(0.1, 3.0, n)[:, None, None]
    assert largest_spectral_norm(A) == _brute(A)


def test_reads_the_lower_triangle_as_eigvalsh_does():
    A = np.array([[[1.0, 100.0], [0.0, 1.0]]])    # not symmetric: eigvalsh sees diag(1, 1)
    assert largest_spectral_norm(A) == _brute(A) == 1.0


def test_empty_and_non_finite_stacks():
    assert largest_spectral_norm(np.zeros((0, 6, 6))) == 0.0
    A = np.stack([np.eye(6), np.full((6, 6), np.nan)])
    outcomes = []
    for f in (largest_spectral_norm, _brute):     # whatever eigvalsh does with it, both do
        try:
            outcomes.append(repr(f(A)))
        except np.linalg.LinAlgError as exc:
            outcomes.append(type(exc).__name__)
    assert outcomes[0] == outcomes[1]
