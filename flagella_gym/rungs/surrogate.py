"""The surrogate rung (``model="surrogate"``): one learned surrogate of the decoupled swimmer
(:class:`~flagella_gym.surrogate.swimmers.SurrogateSwimmers` with N = 1) behind the
:class:`~.protocol.Swimmer` protocol; many are stepped as arrays by
:class:`flagella_gym.envs.surrogate_vector.SurrogateVectorEnv`.

It starts from the decoupled model's own cached snapshots (encoded), so ``reset(seed=s)``
starts the same beat at the same pose here and on the decoupled rung.  The weights come from
:func:`~flagella_gym.surrogate.weights.weights_for`: the shipped surrogate serves envs with the
default swimmer, 51 nodes and spans within the ones it was trained on (activity_span ≤ 1.5,
max_curvature ≤ 1); any other env is refused with the command that builds one, and
:func:`use_weights` serves a built one.  The
viscosity action is taken and ignored, as on the decoupled rung (its beat does not depend on
Sp), within the decoupled rung's span.  What it promises, measured: docs/surrogate.md and
docs/benchmarks.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import SwimmerParams
from ..simulation.options import SolverOptions
from ..surrogate.spec import SurrogateSpec
from ..surrogate.swimmers import SurrogateSwimmers
from ..surrogate.weights import SurrogateWeights, default_weights, shared_weights, weights_for
from .array_swimmer import ArraySwimmer
from .spans import check_spans

__all__ = ["SurrogateRung", "SurrogateSwimmer", "SurrogateSnapshot", "REGISTERED",
           "use_weights"]


@dataclass(frozen=True)
class SurrogateSnapshot:
    """A surrogate swimmer's state (picklable): its weights' spec, parameters, state arrays
    and step count."""

    spec: SurrogateSpec
    params: SwimmerParams
    state: dict
    steps: int


class SurrogateSwimmer(ArraySwimmer):
    """One surrogate swimmer with the env-facing interface of a Simulation."""

    def __init__(self, weights: SurrogateWeights, params: SwimmerParams):
        super().__init__(SurrogateSwimmers(weights, 1), weights.spec.points)
        self.weights = weights
        self.set_params(params)

    def start(self, snapshot: int, pose: np.ndarray) -> None:
        """On the base cycle's cached snapshot ``snapshot`` (of 16), base pose (x0, y0, θ0)."""
        self._model.reset(np.ones(1, bool), np.array([snapshot]), pose[None, :])

    def set_params(self, params: SwimmerParams) -> None:
        """New controls (μa, Sp, C); ValueError naming the control outside the spans."""
        controls = np.array([[params.mu_a, params.sp, params.curvature]])
        self._normalised = self._model.normalise(controls)   # checked once, used each step
        self.params = params

    def try_advance(self, t: float) -> str:
        """Advance to t; a learned map that left the finite numbers is a failure (the env
        ends the episode, truncated and flagged), never a NaN handed out."""
        self._model.step_normalised(self._normalised, np.array([t - self.t]))
        self.steps += 1
        if not (np.all(np.isfinite(self._model.z)) and np.all(np.isfinite(self._model.pose))):
            return "the surrogate's state left the finite numbers"
        return ""

    def statistics(self) -> dict:
        return {"surrogate_steps": self.steps}

    def snapshot(self) -> SurrogateSnapshot:
        return SurrogateSnapshot(self.weights.spec, self.params, self._model.get_state(),
                                 self.steps)

    @classmethod
    def restore(cls, weights: SurrogateWeights,
                snapshot: SurrogateSnapshot) -> "SurrogateSwimmer":
        """The swimmer ``snapshot`` was taken of (on ``weights``), continuing identically."""
        swimmer = cls(weights, snapshot.params)
        swimmer._continue_from(snapshot.state, snapshot.steps)
        return swimmer


class SurrogateRung:
    """``model="surrogate"``: the learned surrogate of the decoupled swimmer (module
    docstring)."""

    name = "surrogate"
    vector_env = "flagella_gym.envs.surrogate_vector:SurrogateVectorEnv"

    def __init__(self, path: str | None = None):
        self.path = path

    def weights(self, params: SwimmerParams, options: SolverOptions,
                spans: tuple[float, float, float]) -> SurrogateWeights:
        """The surrogate for an env at ``params``, ``options`` and ``spans`` (activity_span,
        viscosity_span, max_curvature); ValueError saying what differs and what to run."""
        check_spans(*spans, model="decoupled")
        return weights_for(params, options.points, options.rtol, spans[0], spans[2],
                           path=self.path)

    def prepare(self, params, options, spans, actions=("activity", "viscosity",
                                                       "asymmetry")) -> None:
        self.weights(params, options, spans)

    def check_control_interval(self, control_interval: float) -> None:
        """ValueError unless ``control_interval`` (τ) is a whole number of the map's steps."""
        step = self._any_weights().spec.step
        if abs(control_interval / step - round(control_interval / step)) > 1e-6:
            raise ValueError(f"control_interval must be a whole multiple of {step:g} τ on "
                             f"model='surrogate' (the learned map's step), got "
                             f"{control_interval!r}")

    def _any_weights(self) -> SurrogateWeights:
        return default_weights() if self.path is None else shared_weights(self.path)

    def start(self, params, options, spans, phase: int, heading: float,
              actions=("activity", "viscosity", "asymmetry")) -> SurrogateSwimmer:
        swimmer = SurrogateSwimmer(self.weights(params, options, spans), params)
        swimmer.start(int(phase), np.array([0.0, 0.0, heading]))
        return swimmer

    def restore(self, snapshot: SurrogateSnapshot) -> SurrogateSwimmer:
        weights = self._any_weights()
        if weights.spec.key() != snapshot.spec.key():
            raise ValueError(f"the snapshot was taken on surrogate {snapshot.spec.key()}, this "
                             f"rung has {weights.spec.key()}")
        return SurrogateSwimmer.restore(weights, snapshot)


#: the rung the registry serves as ``model="surrogate"`` (``rungs/__init__.py`` registers it)
REGISTERED = SurrogateRung()


def use_weights(path: str | None) -> None:
    """Serve ``model="surrogate"`` from the weights in ``path`` (a file from
    ``flagella-gym surrogate-build --out``; None: the shipped ones) in this process, for the
    envs made from now on.  The file is read here, so a bad one fails now."""
    if path is not None:
        shared_weights(path)
    REGISTERED.path = path
