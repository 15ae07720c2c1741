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
    params = preset("bull-sperm", sp=1.0)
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


def test_bdf_and_ida_reach_the_same_bull_sperm_limit_cycle():
    params = preset("bull-sperm")
    runs = {name: simulate("rd", params, 60.0, options=SolverOptions(integrator=name))
            for name in ("bdf", "ida")}
    slack = 10 * SolverOptions().atol_motors    # IDA keeps n ≥ 0 to about its tolerance
    for ds in runs.values():
        assert ds.attrs["status"] == "completed"
        for n in (ds["n_plus"], ds["n_minus"]):
            assert -slack <= float(n.min()) and float(n.max()) <= 1.0
    assert float(runs["bdf"]["n_plus"].min()) >= 0.0       # the BDF's outputs are clipped
    assert r_squared(mode_of(runs["bdf"]).mode, mode_of(runs["ida"]).mode) > 0.999
    assert runs["bdf"].attrs["solver_steps"] > 0


def test_bdf_output_times_do_not_change_the_trajectory():
    """Outputs are interpolated and IDA windows start from accepted steps only: a run advanced
    in odd chunks equals the one-piece run bit for bit (15 τ include an IDA hand-over)."""
    params = preset("bull-sperm")
    whole = Simulation("rd", params)
    whole.advance(15.0)
    pieces = Simulation("rd", params)
    for t in np.arange(0.37, 15.0, 0.37):
        pieces.advance(float(t))
    pieces.advance(15.0)
    assert whole.statistics()["ida_fallbacks"] >= 1
    np.testing.assert_array_equal(whole.state[0], pieces.state[0])


def test_snapshot_inside_an_ida_window_changes_nothing():
    """A snapshot taken while IDA integrates a hand-over window (the second: the original
    reuses its IDA object, the copy starts a new one): the original continues as an untouched
    twin, and the restored copy (which re-runs the window from its start) exactly as both."""
    import pickle
    params = preset("bull-sperm")
    twin, sim = Simulation("rd", params), Simulation("rd", params)
    t = 0.0
    while not (sim._solver.in_ida_window and sim.statistics()["ida_fallbacks"] == 2):
        t += 2e-4
        sim.advance(t)
        twin.advance(t)
        assert t < 15.0, "no second IDA window in 15 τ"
    copy = Simulation.restore(pickle.loads(pickle.dumps(sim.snapshot())))
    assert copy._solver.in_ida_window
    for run in (twin, sim, copy):
        run.advance(t + 3.0)              # through the window's end and a later window
    assert twin.statistics()["ida_fallbacks"] >= 3
    np.testing.assert_array_equal(sim.state[0], twin.state[0])
    np.testing.assert_array_equal(copy.state[0], twin.state[0])
    assert copy.statistics()["steps"] == twin.statistics()["steps"]


@pytest.mark.parametrize("model", ["decoupled", "chemoeh"])
def test_advance_all_matches_lone_simulations_bit_for_bit(model):
    params = preset("bull-sperm", sp=1.0)
    options = SolverOptions(points=31)
    starts = []
    for k in range(3):
        sim = Simulation(model, params.replace(mu_a=2000.0 + 100 * k), options)
        sim.advance(5.0 + k)
        starts.append(sim.snapshot())
    lone = [Simulation.restore(s) for s in starts]
    for sim in lone:
        sim.advance(sim.t + 1.5)
    batch = [Simulation.restore(s) for s in starts]
    assert advance_all(batch, [s.t + 1.5 for s in starts]) == ["", "", ""]
    for a, b in zip(lone, batch):
        assert a.t == b.t
        np.testing.assert_array_equal(a.state[0], b.state[0])
        np.testing.assert_array_equal(a.pose, b.pose)


@pytest.mark.parametrize("model", ["decoupled", "chemoeh"])
def test_batched_vector_env_equals_sync_vector_env(model):
    """Same seeds, same actions: identical observations, rewards and episode ends, across an
    autoreset (max_time 1.5 τ ends every episode after three 0.5 τ steps)."""
    kwargs = dict(model=model, max_time=1.5, points=31)
    batched = gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=3, **kwargs)
    sync = gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=3, vectorization_mode="sync",
                        **kwargs)
    assert isinstance(batched, BatchedSwimmerEnv)
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1, 1, size=batched.action_space.shape) for _ in range(5)]
    results = []
    for env in (batched, sync):
        out = [env.reset(seed=7)[0]]
        for a in actions:
            obs, reward, terminated, truncated, _ = env.step(a)
            out += [obs, reward, terminated, truncated]
        results.append(out)
    for a, b in zip(*results):
        np.testing.assert_array_equal(a, b)
    assert any(np.any(x) for x in results[0][4::4])     # an episode did end (truncation)


def test_batched_env_ends_only_the_failing_swimmers_episode():
    """A solver failure in one swimmer of the batch truncates that episode, flags it in
    ``info`` and keeps its last finite observation; the other swimmers step on."""
    env = gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=3, model="decoupled", points=31)
    obs0, _ = env.reset(seed=3)
    env.unwrapped.envs[1].unwrapped._sim._solver.max_steps = 2   # cannot reach the next output
    obs, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert list(truncated) == [False, True, False] and not terminated.any()
    assert list(info["solver_failed"]) == [False, True, False]
    assert np.all(np.isfinite(obs))
    np.testing.assert_array_equal(obs[1], obs0[1])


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
