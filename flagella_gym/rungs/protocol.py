"""What a rung of the fidelity ladder is: the :class:`Rung` that starts swimmers and the
:class:`Swimmer` it returns, which an env advances, re-parametrises and observes.

A **rung** starts a swimmer on its beat's limit cycle at one of :data:`START_PHASES` starting
phases and a heading, and restores one from a snapshot.  Every rung draws its start from the
same numbers (phase index, heading), so one seed starts the same episode on each.  A rung names
the vector env that steps many of its swimmers at once by an entry point (``"module:Class"``,
as Gymnasium registers envs): the envs layer builds it, and this layer never imports the envs.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..parameters import SwimmerParams
from ..simulation.options import SolverOptions

__all__ = ["Swimmer", "Rung", "START_PHASES"]

#: Starting phases per beat period: a reset draws one of them (snapshot k at k/16 of a period
#: after the limit cycle's reference state).
START_PHASES = 16


@runtime_checkable
class Swimmer(Protocol):
    """What an env needs of the swimmer it steps (a Simulation is one)."""

    params: SwimmerParams

    @property
    def t(self) -> float:
        """Current time, τ."""

    @property
    def pose(self) -> np.ndarray:
        """Lab pose (x0, y0, θ0) of the base and head angle, (3,)."""

    def fields(self) -> dict[str, np.ndarray]:
        """The current state along the flagellum: at least ``gamma``, ``n_plus``, ``n_minus``
        and the lab centreline ``x``, ``y``, each (m,)."""

    def sensed(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """``gamma`` (rad, head frame), ``n_plus``, ``n_minus`` at nodes ``index`` (K,), each
        (K,): what the sensors read, the same numbers as ``fields()`` there (the fast rung
        serves them without the centreline)."""

    def set_params(self, params: SwimmerParams) -> None:
        """Continue with new physical parameters (an action changed)."""

    def try_advance(self, t: float) -> str:
        """Advance to time t; '' or the reason it could not."""

    def statistics(self) -> dict:
        """Counters of the integration so far (reproducible ones: no wall times needed)."""

    def snapshot(self) -> Any:
        """A picklable copy of the state, taken without disturbing the swimmer."""


@runtime_checkable
class Rung(Protocol):
    """One fidelity of the swimmer (see the module docstring)."""

    #: the envs' ``model=`` of this rung
    name: str
    #: entry point ``"module:Class"`` of the vector env ``gym.make_vec(env_id, num_envs,
    #: model=name, **kwargs)`` returns: ``Class(env_id, num_envs, model=name, **kwargs)``, a
    #: Gymnasium VectorEnv equal to ``SyncVectorEnv`` over single envs of this rung
    vector_env: str

    def prepare(self, params: SwimmerParams, options: SolverOptions,
                spans: tuple[float, float, float],
                actions: tuple[str, ...] = ("activity", "viscosity", "asymmetry")) -> None:
        """Check, when an env is made, that this rung can serve its base ``params``,
        ``options``, action ``spans`` (activity_span, viscosity_span, max_curvature) and the
        ``actions`` it takes (an action it does not take holds its base value); ValueError
        saying what is missing (and what to run) if not."""

    def start(self, params: SwimmerParams, options: SolverOptions,
              spans: tuple[float, float, float], phase: int, heading: float,
              actions: tuple[str, ...] = ("activity", "viscosity", "asymmetry")) -> Swimmer:
        """A swimmer at ``params`` on its limit cycle at starting phase ``phase`` (of
        :data:`START_PHASES`), base at the origin, head angle ``heading``, for an env taking
        ``actions``."""

    def restore(self, snapshot: Any) -> Swimmer:
        """The swimmer a :meth:`Swimmer.snapshot` was taken of, continuing identically."""
