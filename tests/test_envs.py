"""The Gymnasium environments: API checks, seeding, robustness, pickling, physics sanity."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import flagella_gym  # noqa: F401  (registers the ids)

IDS = ["flagella_gym/Swim-v0", "flagella_gym/Chemotaxis-v0"]


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("model", ["decoupled", "chemoeh"])
def test_api_checkers(env_id, model):
    env = gym.make(env_id, model=model, control_interval=0.2)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)
    env.close()


def _rollout(env_id, seed, steps=6, **kwargs):
    env = gym.make(env_id, model="decoupled", **kwargs)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    env.action_space.seed(seed)
    for _ in range(steps):
        obs, *_ = env.step(env.action_space.sample())
        out.append(obs)
    return np.array(out)


def test_same_seed_same_episode_different_seed_differs():
    a = _rollout(IDS[1], 7)
    b = _rollout(IDS[1], 7)
    c = _rollout(IDS[1], 8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("model, steps", [("decoupled", 2000), ("chemoeh", 300)])
def test_random_actions_at_the_bounds_stay_finite(model, steps):
    env = gym.make(IDS[1], model=model, control_interval=0.1, max_time=50.0,
                   actions=("activity", "viscosity", "asymmetry"))
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(steps):
        action = rng.choice([-1.0, 1.0], size=3) * rng.uniform(1.0, 2.0, size=3)  # beyond: clipped
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            env.reset()


def test_non_finite_actions_are_rejected():
    env = gym.make(IDS[0], model="decoupled")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan], np.float32))


def test_bad_options_name_the_option():
    with pytest.raises(ValueError, match="actions must be distinct names"):
        gym.make(IDS[0], actions=("activity", "speed"))
    with pytest.raises(ValueError, match="control_interval must be"):
        gym.make(IDS[0], control_interval=0.0)


def test_sensed_concentration_is_the_field_at_the_head():
    env = gym.make(IDS[1], model="decoupled").unwrapped
    obs, info = env.reset(seed=3)
    for _ in range(5):
        obs, _, _, _, info = env.step(np.array([0.0, 0.3]))
        c = env.field.concentration(info["head_position"])
        assert info["concentration"] == pytest.approx(float(c))
        assert obs[-2] == pytest.approx(np.log(c) / 5.0, rel=1e-5)


def test_fixed_asymmetry_swims_in_circles():
    env = gym.make(IDS[1], model="decoupled", control_interval=1.0, max_time=400.0,
                   domain_radius=1e3, source_distance=(500.0, 600.0)).unwrapped
    env.reset(seed=0)
    headings, positions = [], []
    for _ in range(250):
        _, _, _, truncated, info = env.step(np.array([0.0, 1.0]))
        headings.append(info["heading"])
        positions.append(info["head_position"])
    turned = np.unwrap(headings)
    assert abs(turned[-1] - turned[0]) > 2 * np.pi  # more than a full turn
    positions = np.array(positions)
    spread = positions.max(axis=0) - positions.min(axis=0)
    assert spread.max() < 10.0  # it stays near a circle instead of leaving


def _assert_same_steps(got, expected):
    """Step results (obs, reward, terminated, truncated, info) equal bit for bit."""
    assert len(got) == len(expected)
    for a, b in zip(got, expected):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        assert a[4].keys() == b[4].keys()
        for key in a[4]:
            if isinstance(a[4][key], dict):
                assert a[4][key] == b[4][key], key
            else:
                np.testing.assert_array_equal(a[4][key], b[4][key], err_msg=key)


@pytest.mark.parametrize("model", ["decoupled", "chemoeh"])
def test_looking_at_an_env_mid_episode_changes_nothing(model):
    """Pickling, deep-copying or snapshotting an env after 50 steps: it and each copy take the
    next 50 steps exactly as a twin that nobody looked at (BDF carries its step history)."""
    import copy

    from flagella_gym.simulation import Simulation
    actions = np.random.default_rng(3).uniform(-1, 1, size=(100, 2))

    def make():
        env = gym.make(IDS[1], model=model).unwrapped
        env.reset(seed=5)
        return env
    twin = make()
    expected = [twin.step(a) for a in actions]
    env = make()
    _assert_same_steps([env.step(a) for a in actions[:50]], expected[:50])
    pickled = pickle.loads(pickle.dumps(env))
    copied = copy.deepcopy(env)
    snapshot = pickle.loads(pickle.dumps(env.simulation.snapshot()))
    _assert_same_steps([env.step(a) for a in actions[50:]], expected[50:])
    for clone in (pickled, copied):
        _assert_same_steps([clone.step(a) for a in actions[50:]], expected[50:])
    # the bare simulation restored from the snapshot follows the twin's simulation too
    restored = Simulation.restore(snapshot)
    restored.advance(restored.t + 10.0)
    reference = make()
    for a in actions[:50]:
        reference.step(a)
    reference.simulation.advance(reference.simulation.t + 10.0)
    np.testing.assert_array_equal(restored.state[0], reference.simulation.state[0])
    np.testing.assert_array_equal(restored.pose, reference.simulation.pose)


def test_render_rgb_array():
    env = gym.make(IDS[1], model="decoupled", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (480, 480, 3)
    assert frame.std() > 0


def _make_chemotaxis():
    return gym.make(IDS[1], model="decoupled")


def test_vector_envs_in_worker_processes():
    from stable_baselines3.common.vec_env import SubprocVecEnv
    vec = gym.vector.AsyncVectorEnv([_make_chemotaxis, _make_chemotaxis])
    obs, _ = vec.reset(seed=[1, 2])
    for _ in range(3):
        obs, reward, *_ = vec.step(vec.action_space.sample())
    assert obs.shape == (2, 12) and np.all(np.isfinite(obs))
    vec.close()
    sb3 = SubprocVecEnv([_make_chemotaxis, _make_chemotaxis])
    sb3.seed(3)
    obs = sb3.reset()
    obs, reward, done, info = sb3.step(np.zeros((2, 2), np.float32))
    assert obs.shape == (2, 12) and np.all(np.isfinite(obs))
    sb3.close()
