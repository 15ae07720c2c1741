"""Batched vector environments: many swimmers advanced in one compiled solver call.

``gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=8, model="decoupled")`` (the ids'
``vector_entry_point``) returns a :class:`BatchedSwimmerEnv`.  It behaves as
``SyncVectorEnv`` over the same single envs -- same spaces, seeds, autoreset modes and info
layout, and the same episodes bit for bit -- but each step applies every swimmer's action,
then advances all simulations together with
:func:`flagella_gym.simulation_batch.advance_all` (the compiled BDF integrator over a stack of
swimmers, threads across cores), then computes observations and rewards.  The per-swimmer
Python round trips (one per decoupled sub-step of 0.01 τ) disappear, and the swimmers share
the cores.  Simulations on ``integrator="ida"`` still work, advanced one by one.
"""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import concatenate, iterate

from ..simulation_batch import advance_all

__all__ = ["BatchedSwimmerEnv", "chemotaxis_vector_env", "swim_vector_env"]


class BatchedSwimmerEnv(SyncVectorEnv):
    """``num_envs`` copies of one swimmer env, stepped together.

    Args:
        env_id: a registered flagella_gym id.
        num_envs: number of swimmers (≥ 1).
        autoreset_mode: as for ``SyncVectorEnv`` (default next-step).
        **kwargs: the single env's options (``model``, ``actions``, ``control_interval``, …).
    """

    def __init__(self, env_id: str, num_envs: int = 1,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **kwargs: Any):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer in [1, inf), got {num_envs!r}")
        makers: list[Callable[[], gym.Env]] = [
            (lambda: gym.make(env_id, **kwargs)) for _ in range(num_envs)]
        super().__init__(makers, autoreset_mode=autoreset_mode)

    def step(self, actions):
        """As ``SyncVectorEnv.step``: apply every action, advance all swimmers in one compiled
        call, then observations, rewards and autoresets per swimmer."""
        infos: dict[str, Any] = {}
        stepping: list[tuple[int, str]] = []
        for i, action in enumerate(iterate(self.action_space, actions)):
            if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
                self._env_obs[i], env_info = self.envs[i].reset()
                self._rewards[i] = 0.0
                self._terminations[i] = self._truncations[i] = False
                infos = self._add_info(infos, env_info, i)
                continue
            if self.autoreset_mode == AutoresetMode.DISABLED:
                assert not self._autoreset_envs[i], f"{self._autoreset_envs=}"
            stepping.append((i, self.envs[i].unwrapped._begin_step(action)))
        moving = [i for i, failure in stepping if not failure]
        units = [self.envs[i].unwrapped for i in moving]
        reasons = dict(zip(moving, advance_all([u._sim for u in units],
                                               [u._target_time() for u in units])))
        for i, failure in stepping:
            (self._env_obs[i], self._rewards[i], self._terminations[i], self._truncations[i],
             env_info) = self.envs[i].unwrapped._end_step(failure or reasons[i])
            if (self.autoreset_mode == AutoresetMode.SAME_STEP
                    and (self._terminations[i] or self._truncations[i])):
                infos = self._add_info(infos, {"final_obs": self._env_obs[i],
                                               "final_info": env_info}, i)
                self._env_obs[i], env_info = self.envs[i].reset()
            infos = self._add_info(infos, env_info, i)
        self._observations = concatenate(self.single_observation_space, self._env_obs,
                                         self._observations)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return (self._observations.copy(), np.copy(self._rewards), np.copy(self._terminations),
                np.copy(self._truncations), infos)


def chemotaxis_vector_env(num_envs: int = 1, **kwargs: Any) -> BatchedSwimmerEnv:
    """Vector entry point of ``flagella_gym/Chemotaxis-v0``."""
    return BatchedSwimmerEnv("flagella_gym/Chemotaxis-v0", num_envs, **kwargs)


def swim_vector_env(num_envs: int = 1, **kwargs: Any) -> BatchedSwimmerEnv:
    """Vector entry point of ``flagella_gym/Swim-v0``."""
    return BatchedSwimmerEnv("flagella_gym/Swim-v0", num_envs, **kwargs)
