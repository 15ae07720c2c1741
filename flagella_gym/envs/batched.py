"""Batched vector environments: many swimmers advanced in one compiled solver call.

``gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=8, model="decoupled")`` (the ids'
``vector_entry_point``) returns a :class:`BatchedSwimmerEnv`.  It behaves as
``SyncVectorEnv`` over the same single envs -- same spaces, seeds, autoreset modes and info
layout, and the same episodes bit for bit (it *is* a ``SyncVectorEnv``, whose step runs
unchanged) -- but before that step applies every swimmer's action and advances all
simulations together with :func:`flagella_gym.simulation.batch.advance_all` (the compiled BDF
integrator over a stack of swimmers, threads across cores); each env's own step then only
computes its observation and reward.  The per-swimmer
Python round trips (one per decoupled sub-step of 0.01 τ) disappear, and the swimmers share
the cores.  Simulations on ``integrator="ida"`` still work, advanced one by one.
"""

from __future__ import annotations

import inspect
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import iterate

from gymnasium.envs.registration import load_env_creator

from ..rungs import get_rung
from ..simulation.batch import advance_all
from .base import SwimmerEnv

__all__ = ["BatchedSwimmerEnv", "vector_env", "chemotaxis_vector_env", "swim_vector_env"]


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
        self._episode_over = np.zeros(num_envs, dtype=bool)   # which envs next-step resets

    def reset(self, *, seed=None, options=None):
        """As ``SyncVectorEnv.reset``."""
        result = super().reset(seed=seed, options=options)
        self._episode_over = np.zeros(self.num_envs, dtype=bool)
        return result

    def step(self, actions):
        """As ``SyncVectorEnv.step``, whose own logic (autoreset modes, info layout) runs
        unchanged: first every swimmer that this step advances applies its action
        (:meth:`~.base.SwimmerEnv.begin_step`), all of them are advanced in one compiled call,
        and each env is told (:meth:`~.base.SwimmerEnv.set_advanced`) so that its ``step``
        only finishes."""
        # In next-step mode an env whose episode ended last step is reset, not stepped.
        skip = (self._episode_over if self.autoreset_mode == AutoresetMode.NEXT_STEP
                else np.zeros(self.num_envs, dtype=bool))
        moving = []
        for i, action in enumerate(iterate(self.action_space, actions)):
            if skip[i]:
                continue
            unit = self.envs[i].unwrapped
            failure = unit.begin_step(action)
            if failure:
                unit.set_advanced(failure)
            else:
                moving.append(unit)
        reasons = advance_all([u.simulation for u in moving], [u.target_time() for u in moving])
        for unit, reason in zip(moving, reasons):
            unit.set_advanced(reason)
        result = super().step(actions)
        self._episode_over = np.logical_or(result[2], result[3])
        return result


def vector_env(env_id: str, num_envs: int = 1, **kwargs: Any):
    """The vector env of ``env_id`` on the rung ``model`` names (the class its ``vector_env``
    entry point names: the batched SyncVectorEnv above for the mechanistic rungs, arrays for
    the phase rung)."""
    model = kwargs.get("model", inspect.signature(SwimmerEnv).parameters["model"].default)
    make = load_env_creator(get_rung(model).vector_env)
    return make(env_id, num_envs, model=model,
                **{k: v for k, v in kwargs.items() if k != "model"})


def chemotaxis_vector_env(num_envs: int = 1, **kwargs: Any):
    """Vector entry point of ``flagella_gym/Chemotaxis-v0``."""
    return vector_env("flagella_gym/Chemotaxis-v0", num_envs, **kwargs)


def swim_vector_env(num_envs: int = 1, **kwargs: Any):
    """Vector entry point of ``flagella_gym/Swim-v0``."""
    return vector_env("flagella_gym/Swim-v0", num_envs, **kwargs)
