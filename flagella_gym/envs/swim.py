"""Swim-v0: swim as far as possible along the initial heading, or hold a target speed.

## Description
A free-swimming sperm (chemoEH, decoupled or phase-reduced model: the rungs of
:mod:`flagella_gym.rungs`; bull-sperm parameters at Sp = 1 by default)
starts on its beat's limit cycle at a random beat phase and heading.  The agent modulates motor
activity (and optionally viscosity and beat asymmetry) once per control interval.

**Sperm number as the control** (``task="speed"`` with a ``target_speed`` range,
``actions=("viscosity",)``, ``viscosity_span=8``, ``control_interval=8``): each episode asks
for a speed drawn from the range, and the only way to slow the swimmer down is to thicken the
fluid past the decoupling region, where the beat slows and its wave shortens (Sp 3-8; the
paper's Fig. 5).  Below Sp ≈ 3 the viscosity barely changes the speed; between Sp 5 and 7 it
falls fivefold, so a target between those speeds needs its own Sp and no constant action
serves every episode.  Valid on chemoEH and on the phase rung (its chemoEH viscosity table);
the decoupled rung refuses the span, its beat ignores Sp.  The recipe and its measured
policy: agents/swim-speed-viscosity-ppo.yml, docs/training.md.

## Action space
``Box(-1, 1, (k,), float32)``, k = len(actions); default ``("activity",)``: μa = μa_base·1.5^a.
See :mod:`flagella_gym.envs.base` for every action's mapping.

## Observation space
``Box(-5, 5, (n,), float32)``: γ/2 at ``sensors`` points, optionally n±, and the applied action;
with a ``target_speed`` range, last, the episode's target over the range's upper end.

## Rewards
* ``task="distance"`` (default): progress of the head along the initial heading per step (L).
* ``task="speed"``: −|v − target| with v the progress per τ of that step (L/τ); the target is
  ``target_speed``, or with a range (low, high) one drawn uniformly per episode
  (``info["target_speed"]``).  A control interval of a beat or more (4-8 τ) keeps v the
  beats' mean speed rather than a phase of the stroke.
* minus ``energy_cost · (μa/μa_base) · control_interval`` (off by default).

## Starting state
A cached limit-cycle state (random beat phase), head at the origin, random heading.

## Episode end
Truncated after ``max_time`` τ (default 100) or on a solver failure
(``info["solver_failed"]``, last finite observation returned).  Never terminated.

## Arguments
``gym.make("flagella_gym/Swim-v0", model="chemoeh"|"decoupled"|"phase", task="distance"|"speed",
target_speed=0.02 | (low, high), energy_cost=0.0, **base_options)`` -- base options in
:class:`flagella_gym.envs.base.SwimmerEnv`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..parameters import check_range
from .base import SwimmerEnv

__all__ = ["SwimEnv", "SwimTask"]


class SwimTask:
    """Swim-v0's task over N swimmers (:class:`~.task.Task`): progress along each swimmer's
    initial heading, or the miss of a target speed (fixed, or drawn per episode from a range
    and observed); never terminated."""

    def __init__(self, n: int, task: str, target_speed: float | tuple[float, float],
                 energy_cost: float):
        self.task, self.energy_cost = task, energy_cost
        self.target_range = target_speed if isinstance(target_speed, tuple) else None
        self.extra_size = 1 if self.target_range else 0
        self.target = np.full(n, self.target_range[0] if self.target_range else target_speed)
        self.direction = np.zeros((n, 2))   # unit vector of each swimmer's initial heading

    def reset(self, idx, heads, headings, rngs) -> None:
        self.direction[idx] = np.stack([np.cos(headings), np.sin(headings)], axis=1)
        if self.target_range:   # one draw per swimmer, in the single env's order
            self.target[idx] = [rng.uniform(*self.target_range) for rng in rngs]

    def extra_obs(self, idx, heads, rngs) -> np.ndarray:
        if not self.target_range:
            return np.zeros((len(idx), 0))
        return (self.target[idx] / self.target_range[1])[:, None]

    def reward(self, idx, before, after, mu_a, mu_a_base, interval):
        d, u = after - before, self.direction[idx]
        progress = d[:, 0] * u[:, 0] + d[:, 1] * u[:, 1]
        if self.task == "distance":
            task_term = progress
        else:
            task_term = -np.abs(progress / interval - self.target[idx])
        energy = -self.energy_cost * mu_a / mu_a_base * interval
        return task_term + energy, {"task": task_term, "energy": energy, "progress": progress}

    def terminated(self, idx, heads) -> np.ndarray:
        return np.zeros(len(idx), bool)

    def out_of_bounds(self, idx, heads) -> np.ndarray:
        return np.zeros(len(idx), bool)

    def info(self, idx, heads) -> dict:
        return {"target_speed": self.target[idx].copy()} if self.task == "speed" else {}


def _target_speed(value: float | Sequence[float]) -> float | tuple[float, float]:
    """``target_speed`` checked: a speed ≥ 0 (L/τ) or a range (low, high), 0 ≤ low < high."""
    if isinstance(value, (int, float, np.floating, np.integer)):
        check_range("target_speed", value, low=0.0)
        return float(value)
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
        low, high = (float(v) for v in value)
        check_range("target_speed[0]", low, low=0.0)
        check_range("target_speed[1]", high, low=low, low_open=True)
        return low, high
    raise ValueError(f"target_speed must be a speed in [0, inf) L/τ or a range (low, high) "
                     f"with 0 ≤ low < high, got {value!r}")


class SwimEnv(SwimmerEnv):
    """Swim along the initial heading, or at a target speed (see module docstring)."""

    def __init__(self, task: str = "distance",
                 target_speed: float | tuple[float, float] = 0.02,
                 energy_cost: float = 0.0, **kwargs):
        if task not in ("distance", "speed"):
            raise ValueError(f"task must be 'distance' or 'speed', got {task!r}")
        target_speed = _target_speed(target_speed)
        if isinstance(target_speed, tuple) and task != "speed":
            raise ValueError(f"target_speed: a range needs task='speed', got task={task!r}")
        check_range("energy_cost", energy_cost, low=0.0)
        self.task, self.target_speed, self.energy_cost = task, target_speed, energy_cost
        super().__init__(**kwargs)

    def make_task(self, n: int) -> SwimTask:
        return SwimTask(n, self.task, self.target_speed, self.energy_cost)
