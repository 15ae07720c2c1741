"""The Gymnasium environments: API checks, seeding, robustness, pickling, physics sanity."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import flagella_gym  # noqa: F401  (registers the ids)
from flagella_gym.simulation import Simulation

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
    """Bang-bang actions beyond the box (clipped to ±1) at the default spans: the solver never
    fails, and the applied parameters are the bounds' μa_base·1.5^±1, Sp_base·2^±1, C = ±1."""
    env = gym.make(IDS[1], model=model, control_interval=0.1, max_time=50.0,
                   actions=("activity", "viscosity", "asymmetry"))
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    allowed = {"mu_a": (2000.0 * 1.5, 2000.0 / 1.5), "sp": (2.0, 0.5), "curvature": (1.0, -1.0)}
    episodes = 1
    for _ in range(steps):
        action = rng.choice([-1.0, 1.0], size=3) * rng.uniform(1.0, 2.0, size=3)  # beyond: clipped
        obs, reward, terminated, truncated, info = env.step(action)
        assert not info["solver_failed"], info.get("failure_reason")
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert env.observation_space.contains(obs)
        for key, (high, low) in allowed.items():
            expected = high if action[("mu_a", "sp", "curvature").index(key)] > 0 else low
            assert info[key] == pytest.approx(expected, rel=1e-12), key
        if terminated or truncated:
            assert info["time"] >= 50.0 - 1e-9 or terminated  # only the clock ends it
            env.reset()
            episodes += 1
    assert episodes >= (2 if model == "decoupled" else 1)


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
    """c = a / max(r, a) (a = 0.5 L) at the head centre, which sits ε = head_major behind the
    base along the head axis: computed here from the pose, the head size and the source."""
    env = gym.make(IDS[1], model="decoupled").unwrapped
    obs, info = env.reset(seed=3)
    log_c_before = None
    for _ in range(5):
        obs, _, _, _, info = env.step(np.array([0.0, 0.3]))
        x0, y0, theta0 = env.simulation.pose
        head = np.array([x0 - 0.077 * np.cos(theta0), y0 - 0.077 * np.sin(theta0)])
        np.testing.assert_allclose(info["head_position"], head, rtol=0, atol=1e-15)
        c = 0.5 / max(float(np.hypot(*(head - info["source"]))), 0.5)
        assert info["concentration"] == pytest.approx(c, rel=1e-12)
        assert obs[-2] == pytest.approx(np.log(c) / 5.0, rel=1e-6)
        if log_c_before is not None:
            assert obs[-1] == pytest.approx(10.0 * (np.log(c) - log_c_before), rel=1e-5)
        log_c_before = np.log(c)


def test_fixed_asymmetry_swims_in_circles():
    """C = +1 (action 1 at max_curvature 1): the swimmer circles clockwise (θ0 decreases,
    the README's convention) at ≈ 0.05 rad/τ, on a path ≈ 2·0.027/0.05 ≈ 1.1 L across."""
    env = gym.make(IDS[1], model="decoupled", control_interval=1.0, max_time=400.0,
                   domain_radius=1e3, source_distance=(500.0, 600.0)).unwrapped
    env.reset(seed=0)
    headings, positions = [], []
    for _ in range(250):
        _, _, _, truncated, info = env.step(np.array([0.0, 1.0]))
        headings.append(info["heading"])
        positions.append(info["head_position"])
    turned = np.unwrap(headings)
    assert turned[-1] - turned[0] < -2 * np.pi  # more than a full turn, clockwise
    positions = np.array(positions)
    spread = positions.max(axis=0) - positions.min(axis=0)
    assert spread.max() < 2.0  # it stays on a circle about a body length across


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
