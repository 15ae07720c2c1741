"""Scripted controllers for the swimmer envs, with stable-baselines3's ``predict`` interface.

Each controller is built for one env's action names (``env.unwrapped.action_names``) and maps
an observation (``Box`` float32, layout in :mod:`flagella_gym.envs.base`) to an action in
[-1, 1]^k.  ``predict(obs, state, episode_start, deterministic) -> (action, state)`` matches
SB3's ``BasePolicy.predict``, so evaluation code treats scripted and trained policies alike.
The chemotaxis controller keeps a filter state; it resets when ``episode_start`` is true or
:meth:`reset` is called.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..parameters import check_range

__all__ = ["ConstantController", "RandomController", "CurvatureChemotaxisController",
           "CurvatureGains", "SpeedLookupController"]


class _Controller:
    """Common ``predict`` plumbing: single observations (n,) or batches (b, n)."""

    def __init__(self, action_names: Sequence[str]):
        self.action_names = tuple(action_names)

    def reset(self) -> None:
        """Forget any internal state (start of an episode)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: ``(action float32 (k,) or (b, k), None)``."""
        obs = np.asarray(observation, dtype=float)
        if episode_start is not None and np.any(episode_start):
            self.reset()
        if obs.ndim == 2:
            if obs.shape[0] != 1:
                raise ValueError("scripted controllers keep one filter state; pass one env")
            return self.act(obs[0])[None].astype(np.float32), None
        return self.act(obs).astype(np.float32), None


class ConstantController(_Controller):
    """Hold one action: ``values`` maps action names to [-1, 1] (missing names: 0)."""

    def __init__(self, action_names: Sequence[str], values: dict[str, float] | None = None):
        super().__init__(action_names)
        values = values or {}
        for name, v in values.items():
            if name not in self.action_names:
                raise ValueError(f"values: unknown action {name!r}, env has {self.action_names}")
            check_range(f"values[{name!r}]", v, low=-1.0, high=1.0)
        self._action = np.array([values.get(n, 0.0) for n in self.action_names])

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._action.copy()


class RandomController(_Controller):
    """Uniform random actions in [-1, 1]^k from its own seeded generator."""

    def __init__(self, action_names: Sequence[str], seed: int | None = None):
        super().__init__(action_names)
        self._rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, len(self.action_names))


class SpeedLookupController(_Controller):
    """Swim-v0's speed task with a target range: hold, each episode, the viscosity action
    whose limit cycle swims at the observed target -- the open-loop answer a speed curve gives.

    ``actions`` (n,) and ``speeds`` (n,) (L/τ) tabulate the cycle speed against the viscosity
    action on a branch where it falls with the action (past the decoupling region); the
    target is read from the observation's last entry (target / ``target_high``).  Targets
    outside the curve's speeds get its ends."""

    def __init__(self, action_names: Sequence[str], actions: Sequence[float],
                 speeds: Sequence[float], target_high: float):
        super().__init__(action_names)
        if self.action_names != ("viscosity",):
            raise ValueError(f"action_names must be ('viscosity',), got {self.action_names}")
        a, v = np.asarray(actions, float), np.asarray(speeds, float)
        if a.ndim != 1 or a.shape != v.shape or a.size < 2 or np.any(np.diff(a) <= 0):
            raise ValueError("actions must be increasing, with one speed each (n ≥ 2)")
        check_range("target_high", target_high, low=0.0, low_open=True)
        # increasing speeds for np.interp: the curve read from its fast end, kept monotone
        self._speeds = np.minimum.accumulate(v)[::-1]
        self._actions = a[::-1]
        self._high = float(target_high)

    def act(self, obs: np.ndarray) -> np.ndarray:
        target = float(obs[-1]) * self._high
        return np.array([np.interp(target, self._speeds, self._actions)])


@dataclass(frozen=True)
class CurvatureGains:
    """Gains of :class:`CurvatureChemotaxisController`.

    c0: resting asymmetry (action units, C = c0·max_curvature): the swimmer circles.
    gain: asymmetry change per unit of the filtered signal (of opposite sign to c0: straighten
        when the concentration rises).

    The defaults were tuned on Chemotaxis-v0 (decoupled, control interval 2 τ, 8 seeds per
    setting): C < 0 turns the bull-sperm swimmer faster (0.066 rad/τ at C = −1) than C > 0
    (0.044 rad/τ at C = +1), so the controller turns counter-clockwise at full asymmetry while
    the concentration falls and swims straight while it rises.  Success 5/8 against 0/8 for
    random actions; c0 = ±0.3 (turning at C = 0.6) reached 1/8.
    filter_time: τ, time constant of the first-order filter on d log c/dt.
    signal_scale: 1/τ; the signal enters as tanh(ṡ/signal_scale), which makes the response
        independent of the field's absolute gradient (adaptation, as in sperm chemotaxis).
    """

    c0: float = -0.5
    gain: float = 0.5
    filter_time: float = 2.0
    signal_scale: float = 1e-3


class CurvatureChemotaxisController(_Controller):
    """Friedrich & Jülicher (2007)-style steering by modulating the beat's asymmetry.

    C(t) = C0 + k·tanh(ṡ(t)/σ), ṡ the first-order-filtered d log c/dt at the head.  With C0 ≠ 0
    the swimmer swims in circles; a rising concentration straightens the path (k of opposite
    sign to C0), a falling one tightens it, so the circles drift up the gradient.  Needs an env whose
    observation ends with the chemotaxis extras (log c / 5, 10·Δlog c) and whose actions
    include ``asymmetry``; other actions are held at 0.

    Args:
        action_names: the env's action names.
        control_interval: τ per env step (the env's ``control_interval``).
        gains: :class:`CurvatureGains`.
    """

    def __init__(self, action_names: Sequence[str], control_interval: float,
                 gains: CurvatureGains = CurvatureGains()):
        super().__init__(action_names)
        if "asymmetry" not in self.action_names:
            raise ValueError(f"action_names must include 'asymmetry', got {self.action_names}")
        check_range("control_interval", control_interval, low=0.0, low_open=True)
        check_range("gains.filter_time", gains.filter_time, low=0.0, low_open=True)
        check_range("gains.signal_scale", gains.signal_scale, low=0.0, low_open=True)
        self.control_interval, self.gains = float(control_interval), gains
        self._index = self.action_names.index("asymmetry")
        self.reset()

    def reset(self) -> None:
        self._signal = 0.0

    def act(self, obs: np.ndarray) -> np.ndarray:
        rate = float(obs[-1]) / 10.0 / self.control_interval  # d log c/dt, 1/τ
        alpha = 1.0 - math.exp(-self.control_interval / self.gains.filter_time)
        self._signal += alpha * (rate - self._signal)
        g = self.gains
        action = np.zeros(len(self.action_names))
        action[self._index] = np.clip(g.c0 + g.gain * math.tanh(self._signal / g.signal_scale),
                                      -1.0, 1.0)
        return action
