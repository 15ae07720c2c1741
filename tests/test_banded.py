"""The compiled banded LU: against dense solves (with and without interchanges), and the
chemoEH Newton matrix factored without fill."""

import numpy as np
import pytest

import flagella_gym  # noqa: F401  (registers the envs)
from flagella_gym.numerics import bdf_kernel as kernel
from flagella_gym.numerics.banded import band_factor, band_solve, pivots


@pytest.mark.parametrize("kl,ku,small_every", [(3, 3, 3), (5, 3, 3), (9, 12, 3), (9, 12, 1),
                                                (12, 9, 1)])
def test_band_lu_with_pivoting_solves_like_a_dense_solve(kl, ku, small_every):
    """Small diagonals force interchanges (on every row: fill up to kl + ku super-diagonals,
    which the solve must follow); the result is the dense solve's."""
    rng = np.random.default_rng(kl + ku + small_every)
    n = 40
    dense = np.zeros((n, n))
    ab = np.zeros((n, 2 * kl + ku + 1))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            # below the pivot threshold (0.01) relative to the rest of the column
            small = i == j and i % small_every == 0
            dense[i, j] = ab[j, kl + ku + i - j] = rng.normal() * (1e-3 if small else 1.0)
    piv = pivots(n)
    assert band_factor(ab, kl, ku, piv) == 0
    assert np.any(piv[0] != np.arange(n))                          # it pivoted
    if small_every == 1:
        assert np.any(piv[1] < np.arange(n) - ku)                   # and U filled
    b = rng.normal(size=n)
    x = b.copy()
    band_solve(ab, kl, ku, piv, x)
    expected = np.linalg.solve(dense, b)
    np.testing.assert_allclose(x, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())


def test_band_lu_keeps_an_adequate_diagonal_pivot():
    """A diagonal above the threshold stays the pivot (no interchange, no fill), and the
    solve still matches the dense one."""
    rng = np.random.default_rng(7)
    n, kl, ku = 30, 4, 2
    dense = np.zeros((n, n))
    ab = np.zeros((n, 2 * kl + ku + 1))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            dense[i, j] = ab[j, kl + ku + i - j] = 0.05 if i == j else rng.uniform(0.5, 1.0)
    piv = pivots(n)
    assert band_factor(ab, kl, ku, piv) == 0
    np.testing.assert_array_equal(piv[0], np.arange(n))
    np.testing.assert_array_equal(piv[1], np.maximum(np.arange(n) - ku, 0))
    b = rng.normal(size=n)
    x = b.copy()
    band_solve(ab, kl, ku, piv, x)
    np.testing.assert_allclose(x, np.linalg.solve(dense, b), rtol=1e-9)


@pytest.mark.parametrize("c", [1e-3, 1e-5])
def test_chemoeh_newton_matrix_pivots_only_in_the_head_block(c, beating):
    """Stored tip first, the chemoEH Newton matrix keeps its diagonal pivots along the whole
    flagellum, so its factors stay within the declared band (no fill)."""
    sim = beating("chemoeh", points=41)
    s = sim.solver
    n = s.y.size
    fy, fyp = s.state.fy, s.state.fyp
    piv = pivots(n)
    lu = np.zeros_like(s.state.lu)
    cnt = np.zeros_like(s.state.cnt)
    assert kernel._factor(fy, fyp, c, s.lband, s.uband, lu, piv, cnt) == 0
    swapped = np.flatnonzero(piv[0] != np.arange(n))
    assert np.all(swapped >= n - 9), swapped                      # head block only
    assert np.all(np.arange(n) - piv[1] <= s.uband + s.lband)
    assert np.mean(np.arange(n) - piv[1]) <= s.uband + 0.5        # no fill to speak of
