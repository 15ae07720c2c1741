"""DaskVecEnv: sub-envs on Dask workers as an SB3 VecEnv -- the same steps as in-process envs,
a killed worker costs its episode only, a hung one is timed out, PPO trains on it."""

import os
import signal
import time

import gymnasium as gym
import numpy as np
import pytest

import flagella_gym  # noqa: F401
from flagella_gym.agents.dask_vec_env import WORKER_LOST, DaskVecEnv

pytestmark = pytest.mark.xdist_group("dask_vec_env")

CHEMOTAXIS = "flagella_gym/Chemotaxis-v0"
# the phase rung: fast steps; 4 τ episodes of 8 steps, so episodes end inside a short run
ENV_KWARGS = {"model": "phase", "control_interval": 0.5, "max_time": 4.0}


def _factory(rank: int, hang_at: int | None = None):
    """Env ``rank`` (seeded like the training recipes); with ``hang_at`` its step of that
    number (counted over the env's life) sleeps far past any timeout."""
    def make():
        import flagella_gym  # noqa: F401
        env = gym.make(CHEMOTAXIS, **ENV_KWARGS)
        if hang_at is not None:
            env = _HangAt(env, hang_at)
        env.reset(seed=rank)
        return env
    return make


class _HangAt(gym.Wrapper):
    def __init__(self, env, step: int):
        super().__init__(env)
        self.hang_at, self.n = step, 0

    def step(self, action):
        self.n += 1
        if self.n == self.hang_at:
            time.sleep(3600)
        return self.env.step(action)


@pytest.fixture(scope="module")
def client():
    from flagella_gym.sweeps.dask_driver import client_for
    with client_for(None, 2) as c:
        yield c


def _actions(steps: int, n_envs: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (steps, n_envs, 2)).astype(np.float32)


def _reference(steps: int, n_envs: int = 2):
    """What SB3's in-process DummyVecEnv gives for the same factories, seeds and actions."""
    from stable_baselines3.common.vec_env import DummyVecEnv
    venv = DummyVecEnv([_factory(i) for i in range(n_envs)])
    venv.seed(7)
    out = [(venv.reset(), None, None, None)]
    for action in _actions(steps, n_envs):
        obs, rewards, dones, infos = venv.step(action)
        out.append((obs.copy(), rewards.copy(), dones.copy(), infos))
    venv.close()
    return out


def test_dask_vec_env_steps_exactly_as_in_process_envs_across_episode_ends(client):
    """Two envs on two workers, 20 steps (two episode ends each): observations, rewards,
    dones and terminal observations equal to DummyVecEnv's, each env on its own worker."""
    reference = _reference(20)
    venv = DaskVecEnv([_factory(i) for i in range(2)], client)
    try:
        assert len(set(venv.host_workers)) == 2
        venv.seed(7)
        assert np.array_equal(venv.reset(), reference[0][0])
        ends = 0
        for action, (obs_ref, rew_ref, done_ref, info_ref) in zip(_actions(20, 2), reference[1:]):
            obs, rewards, dones, infos = venv.step(action)
            assert np.array_equal(obs, obs_ref)
            assert np.array_equal(rewards.astype(np.float32), rew_ref)
            assert np.array_equal(dones, done_ref)
            for info, ref in zip(infos, info_ref):
                if "terminal_observation" in ref:
                    ends += 1
                    assert np.array_equal(info["terminal_observation"], ref["terminal_observation"])
                    assert info["TimeLimit.truncated"] == ref["TimeLimit.truncated"]
                assert WORKER_LOST not in info
        assert ends == 4
        assert venv.get_attr("control_interval") == [0.5, 0.5]
        assert venv.n_lost == 0
    finally:
        venv.close()


def test_a_killed_worker_costs_its_episode_only_and_its_env_is_made_again(client):
    """SIGKILL the worker of env 0 after step 2: step 3 ends env 0's episode (worker_lost,
    truncated, terminal_observation = its last observation), env 1 goes on exactly as without
    the kill, and env 0 steps again from a new env on another worker."""
    reference = _reference(8)
    client.wait_for_workers(2)
    venv = DaskVecEnv([_factory(i) for i in range(2)], client)
    try:
        assert len(set(venv.host_workers)) == 2
        venv.seed(7)
        venv.reset()
        actions = _actions(8, 2)
        for k in range(2):
            obs, *_ = venv.step(actions[k])
        lost_worker = venv.host_workers[0]
        pid = client.run(os.getpid, workers=[lost_worker])[lost_worker]
        os.kill(pid, signal.SIGKILL)
        obs3, rewards, dones, infos = venv.step(actions[2])
        assert infos[0].get(WORKER_LOST) is True
        assert dones[0] and infos[0]["TimeLimit.truncated"]
        assert np.array_equal(infos[0]["terminal_observation"], obs[0])
        assert WORKER_LOST not in infos[1]
        assert np.array_equal(obs3[1], reference[3][0][1])
        assert venv.host_workers[0] != lost_worker
        for k in range(3, 8):
            obs, rewards, dones, infos = venv.step(actions[k])
            assert np.array_equal(obs[1], reference[k + 1][0][1])
            assert np.isfinite(obs).all() and not any(WORKER_LOST in i for i in infos)
        assert venv.n_lost == 1
    finally:
        venv.close()


@pytest.mark.timeout(240)
def test_a_hung_worker_is_timed_out_and_never_hangs_the_step(client):
    """Env 0 hangs at its 3rd step: with step_timeout_s = 5 the step returns, env 0's episode
    ends flagged (worker_lost, worker_hung), the worker is restarted, stepping goes on."""
    client.wait_for_workers(2)   # the previous test's killed worker is back
    venv = DaskVecEnv([_factory(0, hang_at=3), _factory(1)], client, step_timeout_s=5.0)
    try:
        assert len(set(venv.host_workers)) == 2
        venv.seed(7)
        venv.reset()
        actions = _actions(6, 2)
        for k in range(2):
            venv.step(actions[k])
        obs, rewards, dones, infos = venv.step(actions[2])
        assert infos[0].get(WORKER_LOST) is True and infos[0].get("worker_hung") is True
        assert dones[0] and infos[0]["TimeLimit.truncated"]
        assert WORKER_LOST not in infos[1]
        for k in range(3, 5):   # the new env 0 counts its steps from 1 (it would hang at 3)
            obs, rewards, dones, infos = venv.step(actions[k])
            assert not any(WORKER_LOST in i for i in infos)
        assert np.isfinite(obs).all() and venv.n_lost == 1
    finally:
        venv.close()


def test_dask_vec_env_refuses_bad_arguments(client):
    with pytest.raises(ValueError, match="step_timeout_s"):
        DaskVecEnv([_factory(0)], client, step_timeout_s=0.0)
    with pytest.raises(ValueError, match="env_fns"):
        DaskVecEnv([], client)
