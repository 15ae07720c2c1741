"""The wrapper that makes a single training env report ``info["is_success"]``.

SB3 logs ``rollout/success_rate`` from ``is_success`` in the info of the step that ends an
episode.  The phase rung's array env sets it (:class:`.vec_env.SB3VecEnv`); single envs on
SubprocVecEnv or Dask workers get it from this wrapper (:func:`.training._env_factory`).
"""

from __future__ import annotations

import gymnasium as gym

__all__ = ["SuccessInfo"]


class SuccessInfo(gym.Wrapper):
    """``info["is_success"] = terminated`` (the task was done) when an episode ends
    (terminated or truncated); the other steps' infos pass unchanged."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info = {**info, "is_success": bool(terminated)}
        return obs, reward, terminated, truncated, info
