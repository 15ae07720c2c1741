"""Chemotaxis-v0: reach the source of a chemoattractant by steering the beat.

## Description
A free-swimming sperm (chemoEH, decoupled or phase-reduced model: the rungs of
:mod:`flagella_gym.rungs`) in a chemoattractant field senses the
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
from .fields import (Field, GaussianBlob, LinearGradient, PointSource, gaussian_concentration,
                     linear_concentration, point_source_concentration)
from .task import planar_norm

__all__ = ["ChemotaxisEnv", "ChemotaxisTask", "FIELD_KINDS"]

FIELD_KINDS = ("point", "gaussian", "linear")

#: core radius of the point source (L): the source's own size, inside which c = 1
POINT_CORE = 0.5


class ChemotaxisTask:
    """Chemotaxis-v0's task over N swimmers (:class:`~.task.Task`): one source per swimmer,
    placed at reset at a random bearing and distance from its head; the field of its kind
    around it; what its head senses; progress toward it.  Arguments as ChemotaxisEnv's."""

    extra_size = 2

    def __init__(self, n: int, field: str, source_distance: tuple[float, float],
                 source_radius: float, domain_radius: float, success_bonus: float,
                 energy_cost: float, sensing_noise: float):
        self.kind, self.source_distance = field, source_distance
        self.source_radius, self.domain_radius = source_radius, domain_radius
        self.success_bonus, self.energy_cost = success_bonus, energy_cost
        self.sensing_noise = sensing_noise
        self.source = np.zeros((n, 2))       # L
        self.start = np.zeros((n, 2))        # head at reset, L
        self.width = np.ones(n)              # Gaussian width, L
        self.slope = np.zeros((n, 2))        # linear gradient, 1/L
        self.sensed = np.ones(n)             # last sensed concentration
        self.has_sensed = np.zeros(n, bool)  # False until the first observation

    def reset(self, idx, heads, headings, rngs) -> None:
        # per swimmer, in the single env's order: bearing, then distance
        draws = np.array([(rng.uniform(-math.pi, math.pi), rng.uniform(*self.source_distance))
                          for rng in rngs]).reshape(len(idx), 2)
        bearing, distance = headings + draws[:, 0], draws[:, 1]
        source = heads + distance[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], 1)
        self.source[idx], self.start[idx] = source, heads
        self.width[idx] = distance / 2.0
        self.slope[idx] = 0.5 / distance[:, None] * (source - heads) / distance[:, None]
        self.has_sensed[idx] = False   # the first observation has no "before"

    def concentration(self, idx, points: np.ndarray) -> np.ndarray:
        """True concentration (k,) at points (k, 2) in the fields of swimmers ``idx``."""
        if self.kind == "point":
            return point_source_concentration(points, self.source[idx], POINT_CORE)
        if self.kind == "gaussian":
            return gaussian_concentration(points, self.source[idx], self.width[idx])
        return linear_concentration(points, self.slope[idx], self.start[idx])

    def sense(self, c: np.ndarray, rngs) -> np.ndarray:
        """What heads sense where the concentration is ``c`` (k,): c itself, or with
        ``sensing_noise`` σ > 0 a receptor count of Berg–Purcell form, relative standard
        deviation σ/√c (σ: at c = 1): c + σ√c·ξ, ξ ~ N(0, 1) one draw per swimmer from its
        ``rngs`` entry, floored at 1e-12."""
        if self.sensing_noise == 0.0:
            return c
        xi = np.array([rng.standard_normal() for rng in rngs], float)
        return np.maximum(c + self.sensing_noise * np.sqrt(c) * xi, 1e-12)

    def extra_obs(self, idx, heads, rngs) -> np.ndarray:
        """(k, 2): log(c)/5 and 10·Δlog c since the previous observation, c sensed."""
        c = self.sense(self.concentration(idx, heads), rngs)
        previous = np.where(self.has_sensed[idx], self.sensed[idx], c)
        self.sensed[idx], self.has_sensed[idx] = c, True
        log_c = np.log(np.maximum(c, 1e-12))
        return np.stack([log_c / 5.0, 10.0 * (log_c - np.log(np.maximum(previous, 1e-12)))], 1)

    def distance(self, idx, heads) -> np.ndarray:
        return planar_norm(heads - self.source[idx])

    def reward(self, idx, before, after, mu_a, mu_a_base, interval):
        if self.kind == "linear":
            progress = (self.concentration(idx, after) - self.concentration(idx, before)) \
                / planar_norm(self.slope[idx])
        else:
            progress = self.distance(idx, before) - self.distance(idx, after)
        bonus = np.where(self.terminated(idx, after), self.success_bonus, 0.0)
        energy = -self.energy_cost * mu_a / mu_a_base * interval
        return progress + bonus + energy, {"progress": progress, "bonus": bonus,
                                           "energy": energy}

    def terminated(self, idx, heads) -> np.ndarray:
        if self.kind == "linear":
            return np.zeros(len(idx), bool)
        return self.distance(idx, heads) < self.source_radius

    def out_of_bounds(self, idx, heads) -> np.ndarray:
        return planar_norm(heads - self.start[idx]) > self.domain_radius

    def info(self, idx, heads) -> dict:
        return {"concentration": self.concentration(idx, heads),
                "source": self.source[idx].copy(),
                "distance_to_source": self.distance(idx, heads)}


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
        self.field_kind, self.source_distance = field, (float(lo), float(hi))
        self.source_radius, self.domain_radius = source_radius, domain_radius
        self.success_bonus, self.energy_cost = success_bonus, energy_cost
        super().__init__(actions=actions, max_time=max_time, max_curvature=max_curvature, **kwargs)

    def make_task(self, n: int) -> ChemotaxisTask:
        return ChemotaxisTask(n, self.field_kind, self.source_distance, self.source_radius,
                              self.domain_radius, self.success_bonus, self.energy_cost,
                              self.sensing_noise)

    @property
    def source(self) -> np.ndarray:
        """The source of this episode (2,), L."""
        return self._task.source[0].copy()

    @property
    def field(self) -> Field:
        """The chemoattractant field of this episode."""
        t = self._task
        source = (float(t.source[0, 0]), float(t.source[0, 1]))
        if self.field_kind == "point":
            return PointSource(source=source, core=POINT_CORE)
        if self.field_kind == "gaussian":
            return GaussianBlob(source=source, width=float(t.width[0]))
        return LinearGradient(slope=(float(t.slope[0, 0]), float(t.slope[0, 1])),
                              reference=(float(t.start[0, 0]), float(t.start[0, 1])))

    def concentration(self, point: np.ndarray) -> float:
        """Field concentration at ``point`` (2,)."""
        return float(self._task.concentration(self._ONE, np.asarray(point, float)[None])[0])

    def sense(self, c: float) -> float:
        """The concentration the head senses where it is ``c`` (:meth:`ChemotaxisTask.sense`,
        drawing from this env's ``np_random``)."""
        return float(self._task.sense(np.array([c], float), [self.np_random])[0])
