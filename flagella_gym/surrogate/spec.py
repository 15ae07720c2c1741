"""What a learned surrogate of the decoupled swimmer is built from: :class:`SurrogateSpec`
(its hash is the weights' key).

The surrogate (docs/surrogate.md) is a flow map on the leading principal components of the
decoupled model's RD state (γ, n⁺, n⁻ at every node), learned from the decoupled model's own
responses to random switches of (activity, asymmetry).  A spec names the swimmer and spans the
data came from, the data's protocol (sequences, holds, seeds), the map's size and its training;
two builds from one spec give the same weights bit for bit.

Controls are normalised (a, c) ∈ [-1, 1]²: μa = μa_base·activity_span^a, C = max_curvature·c
(the env's action map).  The decoupled beat does not depend on Sp, so neither does the
surrogate.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

from ..parameters import SwimmerParams, check_range, default_swimmer_params
from ..simulation.options import SolverOptions

__all__ = ["FORMAT", "SurrogateSpec", "StaleSurrogateError"]

#: bump when the stored layout or the way weights are computed changes
FORMAT = 1


class StaleSurrogateError(ValueError):
    """Weights built from other parameters, spans, data or format than asked for."""


@dataclass(frozen=True)
class SurrogateSpec:
    """Everything a surrogate is built from (its hash is the weights' key).

    Attributes:
        params: base swimmer parameters (actions 0).
        points: arclength nodes m of the decoupled solver (the env's ``points``).
        rtol: the decoupled solver's relative tolerance.
        activity_span: factor of the log-scaled activity range (> 1).
        max_curvature: |C| at asymmetry ±1 (> 0).
        step: τ per step of the learned map; control intervals are multiples of it.
        latent: principal components kept (the map's state size).
        width: units in each of the map's two hidden layers.
        sequences: decoupled switch sequences generated; the last ``validation`` of them are
            only scored, never trained on.
        validation: sequences held back from training (≥ 1).
        duration: τ per sequence.
        holds: hold times (τ, multiples of ``step``) a sequence's controls are held for, one
            drawn per sequence (repeats weight the draw).
        first_seed: seed of the first sequence (the bench's held-out sequences start at 1000).
        iterations: optimiser steps of the training.
        rollout: (steps, fraction) stages of the training's curriculum: rollouts of ``steps``
            map steps until that fraction of the iterations.
        seed: the training's torch seed.
    """

    params: SwimmerParams = field(default_factory=default_swimmer_params)
    points: int = 51
    rtol: float = 1e-6
    activity_span: float = 1.5
    max_curvature: float = 1.0
    step: float = 0.1
    latent: int = 24
    width: int = 160
    sequences: int = 300
    validation: int = 20
    duration: float = 100.0
    holds: tuple[float, ...] = (0.5, 1.0, 2.0, 2.0, 2.0, 4.0, 10.0, 25.0)
    first_seed: int = 20000
    iterations: int = 36000
    rollout: tuple[tuple[int, float], ...] = ((8, 0.25), (32, 0.5), (64, 1.0))
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.params, SwimmerParams):
            raise ValueError(f"params must be SwimmerParams, got {type(self.params).__name__}")
        check_range("activity_span", self.activity_span, low=1.0, low_open=True)
        check_range("max_curvature", self.max_curvature, low=0.0, low_open=True)
        check_range("step", self.step, low=0.0, low_open=True)
        check_range("duration", self.duration, low=0.0, low_open=True)
        for name, low in (("points", 5), ("latent", 1), ("width", 1), ("sequences", 2),
                          ("validation", 1), ("iterations", 1)):
            value = getattr(self, name)
            if not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an integer in [{low}, inf), got {value!r}")
        if self.validation >= self.sequences:
            raise ValueError(f"validation must be an integer in [1, {self.sequences - 1}] "
                             f"(fewer than sequences), got {self.validation!r}")
        holds = tuple(float(h) for h in self.holds)
        if not holds or any(not math.isfinite(h) or h <= 0
                            or abs(h / self.step - round(h / self.step)) > 1e-9 for h in holds):
            raise ValueError(f"holds must be positive multiples of step={self.step:g} τ, got "
                             f"{self.holds!r}")
        object.__setattr__(self, "holds", holds)
        stages = tuple((int(k), float(f)) for k, f in self.rollout)
        shortest = min(round(max(1, round(self.duration / h)) * h / self.step) for h in holds)
        if (not stages or stages[-1][1] != 1.0 or any(k < 1 or k >= shortest for k, _ in stages)
                or any(b[1] <= a[1] for a, b in zip(stages, stages[1:]))):
            raise ValueError(f"rollout must be (steps in [1, {shortest - 1}], fraction) stages "
                             f"with rising fractions ending at 1.0 (a rollout fits in the "
                             f"shortest sequence, {shortest} steps), got {self.rollout!r}")
        object.__setattr__(self, "rollout", stages)

    def options(self) -> SolverOptions:
        """The decoupled solver's options the data is generated with."""
        return SolverOptions(points=self.points, rtol=self.rtol)

    def point_params(self, a: float, c: float) -> SwimmerParams:
        """Swimmer parameters at normalised control (a, c) (the env's action map)."""
        p = self.params
        return p.replace(mu_a=p.mu_a * self.activity_span ** float(a),
                         curvature=self.max_curvature * float(c))

    def training_seeds(self) -> list[int]:
        """Seeds of the sequences the map is trained on."""
        return list(range(self.first_seed, self.first_seed + self.sequences - self.validation))

    def validation_seeds(self) -> list[int]:
        """Seeds of the sequences held back from training."""
        return list(range(self.first_seed + self.sequences - self.validation,
                          self.first_seed + self.sequences))

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["params"] = self.params.as_dict()
        d["holds"] = list(self.holds)
        d["rollout"] = [list(s) for s in self.rollout]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "SurrogateSpec":
        d = dict(d)
        d["params"] = SwimmerParams(**d["params"])
        d["holds"] = tuple(d["holds"])
        d["rollout"] = tuple(tuple(s) for s in d["rollout"])
        return cls(**d)

    def data_key(self) -> str:
        """Hash of what the switch data depends on (not the map's size or training)."""
        d = self.as_dict()
        blob = json.dumps({k: d[k] for k in ("params", "points", "rtol", "activity_span",
                                              "max_curvature", "step", "duration", "holds")},
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]

    def key(self) -> str:
        """Hash of the spec and the weights' format (identifies a surrogate)."""
        blob = json.dumps({"format": FORMAT, **self.as_dict()}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]
