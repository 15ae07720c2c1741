"""The envs' task semantics, each against its definition (the class docstrings' tables): the
action map, rewards, the success bonus, termination and truncation, the three fields, the
energy term, and the IDA integrator behind an env.

Expected values are computed here from the definitions and the info the env reports (head
position, source), never taken from the env's own reward or observation code.
"""

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import flagella_gym  # noqa: F401  (registers the ids)

SWIM, CHEMOTAXIS = "flagella_gym/Swim-v0", "flagella_gym/Chemotaxis-v0"
MU_A, SP = 2000.0, 1.0     # the default base parameters: bull sperm at Sp = 1


def _make(env_id, **kwargs):
    return gym.make(env_id, model="decoupled", **kwargs).unwrapped


def test_actions_map_to_activity_viscosity_and_curvature():
    env = _make(CHEMOTAXIS, actions=("activity", "viscosity", "asymmetry"), activity_span=1.5,
                viscosity_span=2.0, max_curvature=1.0)
    env.reset(seed=0)
    for action, (mu_a, sp, c) in [((1.0, -1.0, 0.5), (MU_A * 1.5, SP / 2.0, 0.5)),
                                  ((-0.5, 0.25, 3.0), (MU_A / math.sqrt(1.5), SP * 2 ** 0.25, 1.0)),
                                  ((0.0, 0.0, -1.0), (MU_A, SP, -1.0))]:
        obs, _, _, _, info = env.step(np.array(action))
        assert (info["mu_a"], info["sp"], info["curvature"]) == pytest.approx((mu_a, sp, c),
                                                                              rel=1e-12)
        # the applied (clipped) action is observed after the 8 γ sensors
        np.testing.assert_allclose(obs[8:11], np.clip(action, -1, 1), rtol=1e-7)


def test_point_source_progress_reward_and_success_bonus():
    env = _make(CHEMOTAXIS)
    _, info = env.reset(seed=1)
    distance = info["distance_to_source"]
    assert 2.0 <= distance <= 4.0                        # source_distance (2, 4) L
    for _ in range(4):
        _, reward, terminated, truncated, info = env.step(np.array([0.3, -0.2]))
        now = float(np.hypot(*(info["head_position"] - info["source"])))
        assert info["distance_to_source"] == pytest.approx(now, rel=1e-12)
        assert reward == pytest.approx(distance - now, rel=1e-9, abs=1e-15)
        assert not (terminated or truncated)
        distance = now
    # a source 0.3 L away lies inside source_radius 0.5 after the first step: bonus, terminated
    env = _make(CHEMOTAXIS, source_distance=(0.3, 0.3))
    _, info = env.reset(seed=2)
    _, reward, terminated, truncated, info = env.step(np.zeros(2))
    progress = 0.3 - info["distance_to_source"]
    assert terminated and not truncated and info["distance_to_source"] < 0.5
    assert reward == pytest.approx(progress + 10.0, rel=1e-9)
    assert info["reward_terms"] == pytest.approx({"progress": progress, "bonus": 10.0,
                                                  "energy": 0.0})
    # 0.6 L away: still outside after one step (~0.014 L): no bonus, not terminated
    env = _make(CHEMOTAXIS, source_distance=(0.6, 0.6))
    env.reset(seed=2)
    _, reward, terminated, _, info = env.step(np.zeros(2))
    assert 0.5 < info["distance_to_source"] and not terminated
    assert reward == pytest.approx(0.6 - info["distance_to_source"], rel=1e-9)


def test_leaving_the_domain_truncates():
    env = _make(CHEMOTAXIS, source_distance=(0.005, 0.005), source_radius=1e-4,
                domain_radius=0.02)
    _, info = env.reset(seed=3)
    start = info["head_position"]
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(np.zeros(2))
        outside = float(np.hypot(*(info["head_position"] - start))) > 0.02
        assert truncated == outside and not terminated
        if truncated:
            break
    assert truncated and info["time"] < 20 * 0.5        # the swimmer left; not the clock


def test_max_time_truncates_on_the_step_that_reaches_it():
    env = _make(SWIM, max_time=1.5, control_interval=0.5)
    env.reset(seed=0)
    ends = [env.step(np.zeros(1))[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]


def test_linear_field_rewards_progress_up_the_gradient_and_never_terminates():
    env = _make(CHEMOTAXIS, field="linear", source_distance=(0.3, 0.3))
    obs, info = env.reset(seed=4)
    start, source = info["head_position"], info["source"]
    up = (source - start) / np.linalg.norm(source - start)
    slope = 0.5 / 0.3                                     # c rises by 0.5 over the distance
    head = start
    for _ in range(4):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0, 0.5]))
        step = info["head_position"] - head
        assert reward == pytest.approx(float(step @ up), rel=1e-9, abs=1e-15)
        c = 1.0 + slope * float((info["head_position"] - start) @ up)
        assert obs[-2] == pytest.approx(math.log(c) / 5.0, rel=1e-5, abs=1e-7)
        assert info["distance_to_source"] < 0.5 and not terminated   # no source to reach
        head = info["head_position"]


def test_gaussian_field_concentration_at_the_head():
    env = _make(CHEMOTAXIS, field="gaussian")
    obs, info = env.reset(seed=5)
    width = np.linalg.norm(info["source"] - info["head_position"]) / 2.0   # σ = distance/2
    for _ in range(3):
        obs, _, _, _, info = env.step(np.zeros(2))
        r2 = float(np.sum((info["head_position"] - info["source"]) ** 2))
        assert info["concentration"] == pytest.approx(math.exp(-r2 / (2 * width**2)), rel=1e-12)
        assert obs[-2] == pytest.approx(-r2 / (2 * width**2) / 5.0, rel=1e-6)


@pytest.mark.parametrize("task", ["distance", "speed"])
def test_swim_rewards_progress_along_the_initial_heading(task):
    env = _make(SWIM, task=task, target_speed=0.02, control_interval=0.5)
    _, info = env.reset(seed=6)
    direction = np.array([math.cos(info["heading"]), math.sin(info["heading"])])
    head = info["head_position"]
    for _ in range(4):
        _, reward, terminated, truncated, info = env.step(np.array([0.4]))
        progress = float((info["head_position"] - head) @ direction)
        expected = progress if task == "distance" else -abs(progress / 0.5 - 0.02)
        assert reward == pytest.approx(expected, rel=1e-9, abs=1e-15)
        assert info["speed"] == pytest.approx(
            float(np.hypot(*(info["head_position"] - head))) / 0.5, rel=1e-12)
        assert not terminated and not truncated            # Swim-v0 never terminates
        head = info["head_position"]


def test_a_target_speed_range_draws_one_target_per_episode_and_observes_it():
    low, high = 0.005, 0.025
    env = _make(SWIM, task="speed", target_speed=(low, high), control_interval=0.5)
    targets = []
    for seed in (0, 1, 2, 0):
        obs, info = env.reset(seed=seed)
        target = info["target_speed"]
        assert low <= target <= high and obs[-1] == pytest.approx(target / high, rel=1e-6)
        direction = np.array([math.cos(info["heading"]), math.sin(info["heading"])])
        head = info["head_position"]
        for _ in range(2):
            obs, reward, _, _, info = env.step(np.array([0.2]))
            progress = float((info["head_position"] - head) @ direction)
            assert reward == pytest.approx(-abs(progress / 0.5 - target), rel=1e-9)
            assert info["target_speed"] == target and obs[-1] == pytest.approx(target / high)
            head = info["head_position"]
        targets.append(target)
    assert targets[0] == targets[3] and len(set(targets)) == 3   # seeded, and drawn
    # the fixed target adds nothing to the observation
    assert _make(SWIM, task="speed").observation_space.shape[0] == \
        env.observation_space.shape[0] - 1


@pytest.mark.parametrize("kw, match", [
    (dict(task="speed", target_speed=(0.02, 0.01)),
     r"target_speed\[1\] must be a finite number in \(0\.02"),
    (dict(task="speed", target_speed=(-0.01, 0.01)),
     r"target_speed\[0\] must be a finite number in \[0"),
    (dict(task="speed", target_speed=(0.01, 0.02, 0.03)), "target_speed must be a speed"),
    (dict(task="distance", target_speed=(0.01, 0.02)), "a range needs task='speed'"),
])
def test_bad_target_speeds_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        _make(SWIM, **kw)


def test_energy_cost_charges_activity_per_interval():
    env = _make(SWIM, energy_cost=0.1, control_interval=0.5)
    env.reset(seed=7)
    for a, ratio in ((1.0, 1.5), (-1.0, 1.0 / 1.5), (0.0, 1.0)):
        _, reward, _, _, info = env.step(np.array([a]))
        energy = -0.1 * ratio * 0.5
        assert info["reward_terms"]["energy"] == pytest.approx(energy, rel=1e-12)
        assert reward == pytest.approx(info["reward_terms"]["task"] + energy, rel=1e-12)


def test_an_env_on_ida_follows_the_bdf_env():
    """integrator="ida": the same episode to the solvers' tolerance (each integrator settles
    its own cached limit cycle over 60 τ, so the starts differ at ~1e-4 L already; the path
    here is ~0.1 L); an IDA env pickled mid-episode restarts its solver, so the clone and the
    original continue identically."""
    actions = np.random.default_rng(8).uniform(-1, 1, size=(8, 2))
    runs = {}
    for integrator in ("bdf", "ida"):
        env = _make(CHEMOTAXIS, integrator=integrator)
        env.reset(seed=8)
        runs[integrator] = [env.step(a)[4]["head_position"] for a in actions]
    assert env.simulation.statistics()["steps"] > 0
    np.testing.assert_allclose(runs["ida"], runs["bdf"], rtol=0, atol=2e-3)
    assert np.abs(np.diff(runs["ida"], axis=0)).max() > 0.01       # it did move
    clone = pickle.loads(pickle.dumps(env))
    for a in actions[:3]:
        obs, obs_clone = env.step(a)[0], clone.step(a)[0]
        np.testing.assert_array_equal(obs, obs_clone)


def test_sensing_noise_has_the_berg_purcell_relative_spread():
    """Off by default and at 0: the observations are today's, bit for bit.  With σ = 0.1 the
    sensed concentration is unbiased with relative std σ/√c (0.2 at c = 0.25, 0.1 at c = 1)."""
    actions = np.random.default_rng(9).uniform(-1, 1, size=(6, 2))
    runs = []
    for kwargs in ({}, {"sensing_noise": 0.0}):
        env = _make(CHEMOTAXIS, **kwargs)
        obs = [env.reset(seed=9)[0]] + [env.step(a)[0] for a in actions]
        runs.append(np.array(obs))
    np.testing.assert_array_equal(runs[0], runs[1])
    env = _make(CHEMOTAXIS, sensing_noise=0.1)
    env.reset(seed=9)
    for c in (0.25, 1.0):
        sensed = np.array([env.sense(c) for _ in range(40_000)])
        assert sensed.mean() == pytest.approx(c, rel=0.01)
        assert sensed.std() / c == pytest.approx(0.1 / math.sqrt(c), rel=0.03)
    noisy = _make(CHEMOTAXIS, sensing_noise=0.1)
    obs, info = noisy.reset(seed=9)
    assert obs[-1] == 0.0                                   # no "before" at the start
    obs, _, _, _, info = noisy.step(actions[0])
    assert obs[-2] != pytest.approx(math.log(info["concentration"]) / 5.0, rel=1e-6)
    with pytest.raises(ValueError, match="sensing_noise"):
        _make(CHEMOTAXIS, sensing_noise=-1.0)
