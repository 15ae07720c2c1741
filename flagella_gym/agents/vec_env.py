"""A Gymnasium vector env as a stable-baselines3 ``VecEnv``, without a Python env per swimmer.

SB3 trains on its own ``VecEnv`` API (``reset() -> obs``, ``step -> (obs, rewards, dones,
infos)``, auto-reset with ``infos[i]["terminal_observation"]``).  :class:`SB3VecEnv` adapts any
Gymnasium ``VectorEnv`` in same-step autoreset mode -- e.g. ``gym.make_vec(id, num_envs=N,
model="phase", autoreset_mode="SameStep")``, the phase rung's array env -- to it directly:
one vector step per SB3 step, per-env dicts only for the envs whose episode ended::

    venv = SB3VecEnv(gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=256, model="phase",
                                  autoreset_mode=AutoresetMode.SAME_STEP))
    PPO("MlpPolicy", VecMonitor(venv)).learn(100_000)

``infos[i]`` of a finished episode holds ``terminal_observation``, ``TimeLimit.truncated``
(truncated, not terminated), ``is_success`` (terminated) and the entries ``info_keys`` of the
vector env's final info; other envs' ``infos[i]`` are empty.
"""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """``env`` (a Gymnasium VectorEnv with same-step autoreset) as an SB3 VecEnv.

    Args:
        env: the vector env.
        info_keys: scalar keys of its final info to copy into a finished env's ``infos[i]``
            (e.g. ``("distance_to_source",)``).
    """

    def __init__(self, env: gym.vector.VectorEnv, info_keys: Sequence[str] = ()):
        mode = env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"env must autoreset in the same step (autoreset_mode="
                             f"AutoresetMode.SAME_STEP) for SB3, got {mode!r}")
        self.env = env
        self.info_keys = tuple(info_keys)
        self._actions: np.ndarray | None = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, _ = self.env.reset(seed=seeds)
        self._reset_seeds()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.env.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            final = info["final_info"]
            infos[i] = {"terminal_observation": info["final_obs"][i],
                        "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                        "is_success": bool(terminated[i]),
                        **{k: final[k][i].item() for k in self.info_keys}}
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.env.close()

    # -- per-env access: one env id, one set of attributes for all swimmers ------------
    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = (self.env.render_mode if attr_name == "render_mode"
                 else getattr(getattr(self.env, "template", self.env), attr_name))
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"SB3VecEnv cannot set {attr_name!r} per env: make the vector "
                             "env with the value instead")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"SB3VecEnv has no per-env {method_name!r}: the swimmers are "
                             "arrays of one vector env")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]
