"""The phase rung behind the envs (``model="phase"``): the same spaces and info as the
mechanistic rungs, the same start for the same seed on every rung, reproducible episodes, and
a clear error where the shipped table does not reach."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import flagella_gym  # noqa: F401  (registers the ids)

IDS = ["flagella_gym/Swim-v0", "flagella_gym/Chemotaxis-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_phase_envs_pass_the_api_checkers(env_id):
    env = gym.make(env_id, model="phase")
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)
    mechanistic = gym.make(env_id, model="decoupled")
    assert env.observation_space == mechanistic.observation_space
    assert env.action_space == mechanistic.action_space


def test_same_seed_same_start_on_every_rung():
    """reset(seed) draws phase, heading and source alike: the head and the source coincide on
    all three rungs, and the phase rung's beat is the decoupled one's snapshot (γ/2 at the
    sensors within 0.01, the table's interpolation)."""
    starts = {}
    for model in ("phase", "decoupled", "chemoeh"):
        env = gym.make(IDS[1], model=model)
        starts[model] = env.reset(seed=11)
    for model in ("decoupled", "chemoeh"):
        for key in ("head_position", "heading", "source"):
            np.testing.assert_array_equal(starts["phase"][1][key], starts[model][1][key])
    np.testing.assert_allclose(starts["phase"][0][:8], starts["decoupled"][0][:8], atol=0.01)
    assert np.abs(starts["phase"][0][:8]).max() > 0.1          # a beating shape, not zeros


def test_phase_episodes_are_reproducible_and_survive_pickling():
    actions = np.random.default_rng(4).uniform(-1, 1, size=(60, 2))

    def run(env, acts):
        return [env.step(a)[:2] for a in acts]
    twin = gym.make(IDS[1], model="phase").unwrapped
    twin.reset(seed=2)
    expected = run(twin, actions)
    env = gym.make(IDS[1], model="phase").unwrapped
    env.reset(seed=2)
    first = run(env, actions[:30])
    clone = pickle.loads(pickle.dumps(env))
    for got in (first + run(env, actions[30:]), first + run(clone, actions[30:])):
        for (obs, reward), (obs_e, reward_e) in zip(got, expected):
            np.testing.assert_array_equal(obs, obs_e)
            assert reward == reward_e
    # it swims: ~0.027 L/τ for 30 τ
    assert np.hypot(*twin.head_state()["head"]) > 0.3


def test_phase_env_outside_the_shipped_table_says_what_to_build():
    with pytest.raises(ValueError, match="phase-tables"):
        gym.make(IDS[1], model="phase", activity_span=3.0)


def test_phase_env_beyond_the_tables_viscosity_range_says_what_to_build():
    # the shipped table's chemoEH viscosity axis reaches Sp = Sp_base · 2^±1
    with pytest.raises(ValueError, match="phase-tables .*--viscosity-span 3.0.*"
                                         "--viscosity-model chemoeh"):
        gym.make(IDS[1], model="phase", viscosity_span=3.0)


def test_phase_env_viscosity_reaches_the_chemoeh_axis():
    # the default env's table has the chemoEH viscosity axis: Sp ∈ [0.5, 2] is served (and
    # changes the beat's velocity table, by ≲ 1 %: tests/test_phase_viscosity.py), Sp beyond
    # it is refused naming the control
    from flagella_gym.rungs import get_rung
    from flagella_gym.rungs.phase import PhaseSwimmer
    env = gym.make(IDS[1], model="phase").unwrapped
    tables = get_rung("phase").tables(env.base_params, env.options, env._spans())
    assert tables.spec.viscosity_model == "chemoeh" and tables.velocity.shape[2] == 3
    change = tables.velocity[4, 4, 2, :, 0].mean() / tables.velocity[4, 4, 1, :, 0].mean() - 1
    assert 1e-3 < abs(change) < 0.02
    swimmer = PhaseSwimmer(tables, env.base_params.replace(sp=2.0))
    with pytest.raises(ValueError, match="sp must be in"):
        swimmer.set_params(env.base_params.replace(sp=2.5))
