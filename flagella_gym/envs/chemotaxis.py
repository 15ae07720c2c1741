"""Chemotaxis-v0: reach the source of a chemoattractant by steering the beat.

## Description
A free-swimming sperm (chemoEH, decoupled or phase-reduced model: the rungs of
:mod:`flagella_gym.envs.rungs`) in a chemoattractant field senses the
concentration at its head.  A symmetric beat swims straight, so steering needs the asymmetry
action (static curvature C); the default actions are ``("activity", "asymmetry")``.

## Action space
``Box(-1, 1, (k,), float32)``; default μa = μa_base·1.5^a0, C = 1.0·a1 (``max_curvature`` 1:
at C = ±1 the bull-sperm swimmer turns at ≈ 0.05 rad/τ, a path radius of ≈ 0.5 L).

## Observation space
``Box(-5, 5, (n,), float32)``: γ/2 at ``sensors`` points, optionally n±, the applied action,
then ``log(c)/5`` at the head (c ∈ (0, 1]) and ``10·Δlog c`` over the last interval, with c
the sensed concentration: exact, or with ``sensing_noise`` σ > 0 receptor noise of Berg–Purcell
form, relative standard deviation σ/√c (:meth:`ChemotaxisEnv.sense`; ``info["concentration"]``
stays the true value).  Egocentric: no position or bearing of the source.

## Rewards
* progress toward the source per step (L): d_before − d_after (``"gaussian"``, ``"point"``);
  up the gradient for ``"linear"``: (c_after − c_before)/|∇c|;
* ``success_bonus`` (default 10) on reaching the source;
* minus ``energy_cost · (μa/μa_base) · control_interval`` (off by default).

## Starting state
Cached limit-cycle state at a random beat phase, head at the origin, random heading; the source
at a random bearing and a distance drawn from ``source_distance`` (L).  The bull-sperm swimmer
makes ~0.027 L/τ, so the defaults (2-4 L, ``max_time`` 400 τ) leave room to search.

## Episode end
Terminated when the head is within ``source_radius`` of the source (not for ``"linear"``).
Truncated after ``max_time`` τ, beyond ``domain_radius`` from the start, or on a solver failure
(``info["solver_failed"]``).

## Arguments
``gym.make("flagella_gym/Chemotaxis-v0", model=..., field="point"|"gaussian"|"linear",
source_distance=(2, 4), source_radius=0.5, domain_radius=15.0, success_bonus=10.0,
energy_cost=0.0, max_time=400.0, max_curvature=1.0, sensing_noise=0.0, **base_options)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..parameters import check_range
from .base import SwimmerEnv
from .fields import Field, GaussianBlob, LinearGradient, PointSource

__all__ = ["ChemotaxisEnv", "FIELD_KINDS"]

FIELD_KINDS = ("point", "gaussian", "linear")


class ChemotaxisEnv(SwimmerEnv):
    """Reach the chemoattractant source (see module docstring)."""

    def __init__(self, field: str = "point", source_distance: tuple[float, float] = (2.0, 4.0),
                 source_radius: float = 0.5, domain_radius: float = 15.0,
                 success_bonus: float = 10.0, energy_cost: float = 0.0,
                 actions=("activity", "asymmetry"), max_time: float = 400.0,
                 max_curvature: float = 1.0, sensing_noise: float = 0.0, **kwargs):
        if field not in FIELD_KINDS:
            raise ValueError(f"field must be one of {FIELD_KINDS}, got {field!r}")
        lo, hi = source_distance
        check_range("source_distance[0]", lo, low=0.0, low_open=True)
        check_range("source_distance[1]", hi, low=lo)
        check_range("source_radius", source_radius, low=0.0, low_open=True)
        check_range("domain_radius", domain_radius, low=hi, low_open=True)
        check_range("success_bonus", success_bonus, low=0.0)
        check_range("energy_cost", energy_cost, low=0.0)
        check_range("sensing_noise", sensing_noise, low=0.0)
        self.sensing_noise = float(sensing_noise)
        self._c_prev: float | None = None
        self.field_kind, self.source_distance = field, (float(lo), float(hi))
        self.source_radius, self.domain_radius = source_radius, domain_radius
        self.success_bonus, self.energy_cost = success_bonus, energy_cost
        self.field: Field = PointSource()
        self.source = np.zeros(2)
        super().__init__(actions=actions, max_time=max_time, max_curvature=max_curvature, **kwargs)

    def _extra_size(self) -> int:
        return 2

    def concentration(self, point: np.ndarray) -> float:
        """Field concentration at ``point`` (2,)."""
        return float(self.field.concentration(point))

    def sense(self, c: float) -> float:
        """The concentration the head senses where it is ``c``: c itself, or with
        ``sensing_noise`` σ > 0 a receptor count of Berg–Purcell form, relative standard
        deviation σ/√c (σ: at c = 1), c + σ√c·ξ with ξ ~ N(0, 1) from the env's
        ``np_random`` (one draw per observation, so every rung draws alike), floored at
        1e-12."""
        if self.sensing_noise == 0.0:
            return c
        xi = float(self.np_random.standard_normal())
        return max(c + self.sensing_noise * math.sqrt(c) * xi, 1e-12)

    def _extra_obs(self) -> list[float]:
        c = self.sense(self.concentration(self.head_state()["head"]))
        previous = c if self._c_prev is None else self._c_prev
        self._c_prev = c  # the next observation's "before": what was sensed
        c, previous = max(c, 1e-12), max(previous, 1e-12)
        return [math.log(c) / 5.0, 10.0 * (math.log(c) - math.log(previous))]

    def _on_reset(self) -> None:
        state = self.head_state()
        bearing = state["heading"] + float(self.np_random.uniform(-math.pi, math.pi))
        distance = float(self.np_random.uniform(*self.source_distance))
        self.source = state["head"] + distance * np.array([math.cos(bearing), math.sin(bearing)])
        self._start = state["head"].copy()
        source = (float(self.source[0]), float(self.source[1]))
        if self.field_kind == "point":
            self.field = PointSource(source=source, core=0.5)
        elif self.field_kind == "gaussian":
            self.field = GaussianBlob(source=source, width=distance / 2.0)
        else:
            slope = 0.5 / distance * (self.source - state["head"]) / distance
            self.field = LinearGradient(slope=(float(slope[0]), float(slope[1])),
                                        reference=(float(state["head"][0]),
                                                   float(state["head"][1])))
        self._c_prev = None   # the first observation has no "before"

    def _distance(self, head: np.ndarray) -> float:
        return float(np.linalg.norm(head - self.source))

    def _reward(self, before: dict, after: dict) -> tuple[float, dict]:
        if self.field_kind == "linear":
            g = np.linalg.norm(self.field.slope)
            progress = (self.concentration(after["head"]) - self.concentration(before["head"])) / g
        else:
            progress = self._distance(before["head"]) - self._distance(after["head"])
        bonus = self.success_bonus if self._terminated(after) else 0.0
        energy = -self.energy_cost * self._sim.params.mu_a / self.base_params.mu_a \
            * self.control_interval
        return progress + bonus + energy, {"progress": progress, "bonus": bonus,
                                           "energy": energy}

    def _terminated(self, after: dict) -> bool:
        return self.field_kind != "linear" and self._distance(after["head"]) < self.source_radius

    def _out_of_bounds(self, after: dict) -> bool:
        return float(np.linalg.norm(after["head"] - self._start)) > self.domain_radius

    def _info(self, state: dict, solver_failed: bool) -> dict:
        info = super()._info(state, solver_failed)
        info["concentration"] = self.concentration(state["head"])
        info["source"] = self.source.copy()
        info["distance_to_source"] = self._distance(state["head"])
        return info
