"""The compiled BDF integrator: banded algebra, declared bands, agreement with IDA, chunking,
and the batched driver against lone simulations."""

import gymnasium as gym
import numpy as np
import pytest

import flagella_gym  # noqa: F401  (registers the envs)
from flagella_gym.analysis import r_squared
from flagella_gym.analysis.summary import mode_of
from flagella_gym.envs.batched import BatchedSwimmerEnv
from flagella_gym.models import adapter
from flagella_gym.numerics import bdf_kernel as kernel
from flagella_gym.numerics.banded import band_factor, band_solve, pivots
from flagella_gym.physics.residuals import model_residual
from flagella_gym.parameters import MotorParams, SwimmerParams, preset
from flagella_gym.simulation import Simulation, SolverOptions, simulate
from flagella_gym.simulation_batch import advance_all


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


def _beating(model: str, points: int = 12) -> Simulation:
    params = SwimmerParams(**preset("bull-sperm").as_dict(), sp=1.0)
    sim = Simulation(model, params if model == "chemoeh" else preset("bull-sperm"),
                     SolverOptions(points=points))
    sim.advance(3.0)            # a beating state: every coupling active
    return sim


@pytest.mark.parametrize("model", ["rd", "chemoeh"])
def test_declared_bands_and_column_groups_cover_the_measured_jacobian(model):
    """Every nonzero of dF/dy and dF/dy' (by finite differences) lies inside the declared band
    and inside the rows the Jacobian plan gives its column."""
    sim = _beating(model)
    y, yp = sim.state
    a = adapter(model)
    p = a.pack_params(sim.params, 12)
    plan = sim._solver.plan
    n = y.size
    r0 = np.empty_like(y)
    a.residual(0.0, y, yp, r0, p)
    for half, which in enumerate(("y", "yp")):
        first, last = plan[half, 2 * n + 2:3 * n + 2], plan[half, 3 * n + 2:4 * n + 2]
        for j in range(n):
            yy, pp = y.copy(), yp.copy()
            (yy if which == "y" else pp)[j] += 1e-6
            r = np.empty_like(y)
            a.residual(0.0, yy, pp, r, p)
            rows = np.flatnonzero(np.abs(r - r0) > 1e-12)
            assert np.all(rows - j <= a.lband) and np.all(j - rows <= a.uband), (which, j, rows)
            assert np.all((rows >= first[j]) & (rows <= last[j])), (which, j, rows)


def _driven_start() -> Simulation:
    """The RD model's start without motor feedback into the shape (μa = 0) and with a static
    curvature: the shear rate V ~ 100 drives detachment rates e^{f*(1 + ζV)} ~ 1e74, under
    which a motor rate's dependence on a neighbour's shape is far below rounding."""
    params = MotorParams(mu=10.0, mu_a=0.0, lam=1.0, curvature=0.7)
    return Simulation("rd", params, SolverOptions(points=31))


@pytest.mark.parametrize("model,state", [("rd", "beating"), ("chemoeh", "beating"),
                                         ("rd", "driven"), ("chemoeh", "start")])
def test_grouped_jacobian_equals_the_column_by_column_one(model, state):
    """Perturbing the plan's column groups together gives, bit for bit, the Jacobian of one
    residual call per column -- and takes far fewer calls -- also at a state whose motor rates
    are ~1e74, and at the paper's start on 101 points (where γ_1 next to γ(0) ≡ 0 drives the
    first node hard: a probe at one state size missed an entry there)."""
    if state == "beating":
        sim = _beating(model, points=31)
    elif state == "driven":
        sim = _driven_start()
    else:
        sim = Simulation(model, SwimmerParams(**preset("bull-sperm").as_dict()))
    s = sim._solver
    y, yp = s.y.copy(), s.yp.copy()
    n = y.size
    cols = np.arange(n)
    lone = np.concatenate([[n], cols, [n], cols, np.maximum(cols - s.uband, 0),
                           np.minimum(cols + s.lband, n - 1)]).astype(np.int64)
    plans = {"grouped": s.plan, "lone": np.stack([lone, lone])}
    r0 = np.empty(n)
    model_residual(s._model, 0.0, y, yp, r0, s.params)
    scale = s.atol + s.rtol * np.abs(y)
    out = {}
    for name, plan in plans.items():
        fy, fyp = np.zeros_like(s.arrays["fy"]), np.zeros_like(s.arrays["fyp"])
        cnt = np.zeros_like(s.arrays["cnt"])
        kernel._jacobian(s._model, s.params, 0.0, y, yp, r0, 1e-6, scale, s.uband, plan,
                         fy, fyp, cnt, np.empty((4, n)))
        out[name] = (fy, fyp, cnt[kernel.C_RES])
    np.testing.assert_array_equal(out["grouped"][0], out["lone"][0])
    np.testing.assert_array_equal(out["grouped"][1], out["lone"][1])
    assert out["grouped"][2] <= (s.lband + s.uband + 1) < out["lone"][2] == 2 * n


@pytest.mark.parametrize("c", [1e-3, 1e-5])
def test_chemoeh_newton_matrix_pivots_only_in_the_head_block(c):
    """Stored tip first, the chemoEH Newton matrix keeps its diagonal pivots along the whole
    flagellum, so its factors stay within the declared band (no fill)."""
    sim = _beating("chemoeh", points=41)
    s = sim._solver
    n = s.y.size
    fy, fyp = s.arrays["fy"], s.arrays["fyp"]
    piv = pivots(n)
    lu = np.zeros_like(s.arrays["lu"])
    cnt = np.zeros_like(s.arrays["cnt"])
    assert kernel._factor(fy, fyp, c, s.lband, s.uband, lu, piv, cnt) == 0
    swapped = np.flatnonzero(piv[0] != np.arange(n))
    assert np.all(swapped >= n - 9), swapped                      # head block only
    assert np.all(np.arange(n) - piv[1] <= s.uband + s.lband)
    assert np.mean(np.arange(n) - piv[1]) <= s.uband + 0.5        # no fill to speak of
