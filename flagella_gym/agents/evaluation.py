"""Run policies on held-out seeds and tabulate chemotaxis outcomes.

A *policy* is anything with SB3's ``predict(obs, state, episode_start, deterministic)``: a
trained SB3 model or a scripted controller from :mod:`.controllers`.  Episodes use seeds
``seed, seed + 1, …`` so every policy meets the same starting states.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable, Sequence

import gymnasium as gym
import numpy as np

__all__ = ["EpisodeOutcome", "run_episode", "evaluate_policy", "summarize_outcomes",
           "format_table"]


@dataclass(frozen=True)
class EpisodeOutcome:
    """One episode: reached the source?, simulated time (τ), final distance (L), return."""

    seed: int
    success: bool
    time: float
    final_distance: float
    episode_return: float
    steps: int
    solver_failed: bool


def run_episode(env: gym.Env, policy, seed: int, deterministic: bool = True,
                on_step: Callable[[np.ndarray, np.ndarray, float, dict], None] | None = None
                ) -> EpisodeOutcome:
    """Play one episode of ``env`` from ``reset(seed=seed)`` with ``policy``.

    ``on_step(obs, action, reward, info)`` is called after every step (for recording).
    """
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total, steps, done = 0.0, 0, False
    episode_start = np.array([True])
    while not done:
        action, _ = policy.predict(obs, episode_start=episode_start, deterministic=deterministic)
        episode_start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        done = terminated or truncated
        if on_step is not None:
            on_step(obs, np.asarray(action), float(reward), info)
    return EpisodeOutcome(seed=seed, success=bool(terminated), time=float(info["time"]),
                          final_distance=float(info.get("distance_to_source", np.nan)),
                          episode_return=total, steps=steps,
                          solver_failed=bool(info["solver_failed"]))


def evaluate_policy(make_env: Callable[[], gym.Env], policy, episodes: int, seed: int = 0,
                    deterministic: bool = True) -> list[EpisodeOutcome]:
    """``episodes`` episodes of a fresh env from ``make_env`` on seeds ``seed …``."""
    env = make_env()
    try:
        return [run_episode(env, policy, seed + i, deterministic) for i in range(episodes)]
    finally:
        env.close()


def summarize_outcomes(outcomes: Sequence[EpisodeOutcome]) -> dict[str, float]:
    """success_rate, mean_time (τ, over successful episodes; NaN if none), mean_final_distance
    (L), mean_return, episodes, solver_failures."""
    ok = [o for o in outcomes if o.success]
    return {"success_rate": len(ok) / len(outcomes),
            "mean_time": float(np.mean([o.time for o in ok])) if ok else float("nan"),
            "mean_final_distance": float(np.mean([o.final_distance for o in outcomes])),
            "mean_return": float(np.mean([o.episode_return for o in outcomes])),
            "episodes": len(outcomes),
            "solver_failures": sum(o.solver_failed for o in outcomes)}


def format_table(rows: dict[str, dict[str, float]]) -> str:
    """A Markdown table: one row per policy name."""
    lines = ["| policy | success rate | time to source (τ) | final distance (L) | mean return |",
             "|---|---|---|---|---|"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['success_rate']:.2f} | {r['mean_time']:.0f} | "
                     f"{r['mean_final_distance']:.2f} | {r['mean_return']:.2f} |")
    return "\n".join(lines)


def outcome_dicts(outcomes: Sequence[EpisodeOutcome]) -> list[dict]:
    """Plain dicts (for JSON)."""
    return [asdict(o) for o in outcomes]
