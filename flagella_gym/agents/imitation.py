"""Warm-starting a policy by behaviour cloning of the scripted chemotaxis controller.

PPO from scratch spends most of a one-hour budget discovering that a falling concentration
calls for a turn.  Cloning the scripted controller first (maximum likelihood of its actions
under the policy's Gaussian) gives PPO a start at the controller's level, which it then
improves on with the env's reward.  Only the action mean is fitted; the policy keeps its
configured exploration noise (log_std) so that PPO still explores.
"""

from __future__ import annotations

import multiprocessing as mp
import os

import gymnasium as gym
import numpy as np

__all__ = ["collect_demonstrations", "clone_into"]


def _demo_episode(task: tuple[str, dict, int]) -> tuple[np.ndarray, np.ndarray]:
    env_id, env_kwargs, seed = task
    os.environ["OMP_NUM_THREADS"] = "1"
    import flagella_gym  # noqa: F401
    from .controllers import CurvatureChemotaxisController
    env = gym.make(env_id, **env_kwargs)
    ctrl = CurvatureChemotaxisController(env.unwrapped.action_names,
                                         env.unwrapped.control_interval)
    obs, _ = env.reset(seed=seed)
    observations, actions, done = [], [], False
    while not done:
        action, _ = ctrl.predict(obs)
        observations.append(obs)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
    env.close()
    return np.array(observations), np.array(actions)


def collect_demonstrations(env_id: str, env_kwargs: dict, episodes: int, seed: int,
                           workers: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """(observations (n, obs_dim), actions (n, k)) of the scripted controller over
    ``episodes`` episodes on seeds ``seed …``."""
    tasks = [(env_id, env_kwargs, seed + i) for i in range(episodes)]
    if workers > 1:
        with mp.get_context("forkserver").Pool(workers) as pool:
            parts = pool.map(_demo_episode, tasks)
    else:
        parts = [_demo_episode(t) for t in tasks]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def clone_into(policy, observations: np.ndarray, actions: np.ndarray, epochs: int = 300,
               learning_rate: float = 3e-3, seed: int = 0) -> float:
    """Fit the action mean of an SB3 ``ActorCriticPolicy`` to (observations, actions): mean
    squared error, full batch, Adam; returns the final error per sample."""
    import torch
    torch.manual_seed(seed)
    obs = torch.as_tensor(observations, dtype=torch.float32)
    act = torch.as_tensor(actions, dtype=torch.float32)
    parameters = [p for name, p in policy.named_parameters() if name != "log_std"]
    optimiser = torch.optim.Adam(parameters, lr=learning_rate)
    loss = torch.zeros(())
    policy.set_training_mode(True)
    for _ in range(epochs):
        mean = policy.get_distribution(obs).distribution.mean
        loss = ((mean - act) ** 2).sum(dim=1).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    policy.set_training_mode(False)
    return float(loss.detach())
