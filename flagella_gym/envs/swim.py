"""Swim-v0: swim as far as possible along the initial heading, or hold a target speed.

## Description
A free-swimming sperm (chemoEH, decoupled or phase-reduced model: the rungs of
:mod:`flagella_gym.rungs`; bull-sperm parameters at Sp = 1 by default)
starts on its beat's limit cycle at a random beat phase and heading.  The agent modulates motor
activity (and optionally viscosity and beat asymmetry) once per control interval.

## Action space
``Box(-1, 1, (k,), float32)``, k = len(actions); default ``("activity",)``: μa = μa_base·1.5^a.
See :mod:`flagella_gym.envs.base` for every action's mapping.

## Observation space
``Box(-5, 5, (n,), float32)``: γ/2 at ``sensors`` points, optionally n±, and the applied action.

## Rewards
* ``task="distance"`` (default): progress of the head along the initial heading per step (L).
* ``task="speed"``: −|v − target_speed| with v the progress per τ of that step.
* minus ``energy_cost · (μa/μa_base) · control_interval`` (off by default).

## Starting state
A cached limit-cycle state (random beat phase), head at the origin, random heading.

## Episode end
Truncated after ``max_time`` τ (default 100) or on a solver failure
(``info["solver_failed"]``, last finite observation returned).  Never terminated.

## Arguments
``gym.make("flagella_gym/Swim-v0", model="chemoeh"|"decoupled"|"phase", task="distance"|"speed",
target_speed=0.02, energy_cost=0.0, **base_options)`` -- base options in
:class:`flagella_gym.envs.base.SwimmerEnv`.
"""

from __future__ import annotations

import numpy as np

from ..parameters import check_range
from .base import SwimmerEnv

__all__ = ["SwimEnv", "SwimTask"]


class SwimTask:
    """Swim-v0's task over N swimmers (:class:`~.task.Task`): progress along each swimmer's
    initial heading, or the miss of a target speed; never terminated."""

    extra_size = 0

    def __init__(self, n: int, task: str, target_speed: float, energy_cost: float):
        self.task, self.target_speed, self.energy_cost = task, target_speed, energy_cost
        self.direction = np.zeros((n, 2))   # unit vector of each swimmer's initial heading

    def reset(self, idx, heads, headings, rngs) -> None:
        self.direction[idx] = np.stack([np.cos(headings), np.sin(headings)], axis=1)

    def extra_obs(self, idx, heads, rngs) -> np.ndarray:
        return np.zeros((len(idx), 0))

    def reward(self, idx, before, after, mu_a, mu_a_base, interval):
        d, u = after - before, self.direction[idx]
        progress = d[:, 0] * u[:, 0] + d[:, 1] * u[:, 1]
        if self.task == "distance":
            task_term = progress
        else:
            task_term = -np.abs(progress / interval - self.target_speed)
        energy = -self.energy_cost * mu_a / mu_a_base * interval
        return task_term + energy, {"task": task_term, "energy": energy, "progress": progress}

    def terminated(self, idx, heads) -> np.ndarray:
        return np.zeros(len(idx), bool)

    def out_of_bounds(self, idx, heads) -> np.ndarray:
        return np.zeros(len(idx), bool)

    def info(self, idx, heads) -> dict:
        return {}


class SwimEnv(SwimmerEnv):
    """Swim along the initial heading (see module docstring)."""

    def __init__(self, task: str = "distance", target_speed: float = 0.02,
                 energy_cost: float = 0.0, **kwargs):
        if task not in ("distance", "speed"):
            raise ValueError(f"task must be 'distance' or 'speed', got {task!r}")
        check_range("target_speed", target_speed, low=0.0)
        check_range("energy_cost", energy_cost, low=0.0)
        self.task, self.target_speed, self.energy_cost = task, target_speed, energy_cost
        super().__init__(**kwargs)

    def make_task(self, n: int) -> SwimTask:
        return SwimTask(n, self.task, self.target_speed, self.energy_cost)
