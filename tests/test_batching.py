"""Batched simulations and the batched vector env: equal, bit for bit, to lone simulations and
to SyncVectorEnv; a failing swimmer ends only its own episode."""

import gymnasium as gym
import numpy as np
import pytest

import flagella_gym  # noqa: F401  (registers the envs)
from flagella_gym.envs.batched import BatchedSwimmerEnv
from flagella_gym.parameters import preset
from flagella_gym.simulation import Simulation, SolverOptions
from flagella_gym.simulation.batch import advance_all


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
    env.unwrapped.envs[1].unwrapped.simulation.solver.max_steps = 2   # cannot reach the next output
    obs, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert list(truncated) == [False, True, False] and not terminated.any()
    assert list(info["solver_failed"]) == [False, True, False]
    assert np.all(np.isfinite(obs))
    np.testing.assert_array_equal(obs[1], obs0[1])
