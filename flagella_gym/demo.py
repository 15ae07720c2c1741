"""The main job (``flagella-gym demo``): one chemotaxis episode, recorded and drawn.

The shipped PPO policy steers when it is installed, else the scripted curvature-modulation
controller; the episode is recorded to rerun (``chemotaxis-0000.rrd``) and drawn
(``chemotaxis.png``: the head path over the concentration field, and distance to the source
against time).
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np

from .agents.evaluation import build_policy, run_episode
from .agents.training import SHIPPED_POLICY, policy_config
from .figures.chemotaxis_episode import plot_chemotaxis_episode
from .recording import RecordEpisode

__all__ = ["run_demo"]


def run_demo(out: str, model: str = "decoupled", seed: int = 10_000,
             log=print) -> dict:
    """Run, record and draw one episode into folder ``out``; returns the summary."""
    import flagella_gym  # noqa: F401
    shipped = os.path.exists(SHIPPED_POLICY)
    config = policy_config(SHIPPED_POLICY) if shipped else None
    env_kwargs = dict(config.env_kwargs if config else {"control_interval": 2.0}, model=model)
    env = RecordEpisode(gym.make("flagella_gym/Chemotaxis-v0", **env_kwargs), out,
                        name_prefix="chemotaxis")
    policy = build_policy(("shipped", SHIPPED_POLICY) if shipped else ("scripted", None), env)
    name = "shipped PPO policy" if shipped else "scripted curvature controller"
    log(f"Chemotaxis-v0 ({model} swimmer, bull-sperm beat, Sp = 1), steered by the {name}, "
        f"seed {seed} ...")
    distances: list[tuple[float, float]] = []
    outcome = run_episode(env, policy, seed, on_step=lambda o, a, r, info: distances.append(
        (info["time"], info["distance_to_source"])))
    unwrapped = env.unwrapped
    png = os.path.join(out, "chemotaxis.png")
    plot_chemotaxis_episode(unwrapped, np.array(distances), png, name)
    env.close()
    summary = {"policy": name, "model": model, "seed": seed, "success": outcome.success,
               "time": outcome.time, "final_distance": outcome.final_distance,
               "return": outcome.episode_return, "steps": outcome.steps,
               "solver_failed": outcome.solver_failed,
               "rerun": os.path.abspath(env.paths[0]), "plot": os.path.abspath(png)}
    verdict = "reached the source" if outcome.success else "did not reach the source"
    log(f"{verdict} after {outcome.time:.0f} τ ({outcome.steps} steps), final distance "
        f"{outcome.final_distance:.2f} L, return {outcome.episode_return:.2f}; wrote "
        f"{env.paths[0]} and {png}")
    return summary
