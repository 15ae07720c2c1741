"""The fidelity ladder behind the envs: what an env needs of the swimmer it steps, and how each
rung starts one.

A **rung** (:class:`Rung`) starts a swimmer on its beat's limit cycle at one of ``phases``
starting phases and a heading, and restores one from a snapshot; the **swimmer** it returns
(:class:`Swimmer`) is advanced, re-parametrised and observed by the env.  The mechanistic rungs
("chemoeh", "decoupled": any registered model that swims) run a
:class:`~flagella_gym.simulation.Simulation` from cached limit-cycle states
(:class:`MechanisticRung`); a new rung is one module with a class implementing :class:`Rung`,
registered with :func:`register_rung`.  Every rung draws its start from the same numbers
(phase index, heading), so one seed starts the same episode on each.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..models import get_model, model_names
from ..parameters import SwimmerParams
from ..registry import Registry
from ..simulation import Simulation, SolverOptions
from .limit_cycle import limit_cycle, place
from .spans import check_spans

__all__ = ["Swimmer", "Rung", "MechanisticRung", "register_rung", "get_rung", "rung_names",
           "START_PHASES"]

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

    name: str

    def prepare(self, params: SwimmerParams, options: SolverOptions,
                spans: tuple[float, float, float]) -> None:
        """Check, when an env is made, that this rung can serve its base ``params``,
        ``options`` and action ``spans`` (activity_span, viscosity_span, max_curvature);
        ValueError saying what is missing (and what to run) if not."""

    def start(self, params: SwimmerParams, options: SolverOptions,
              spans: tuple[float, float, float], phase: int, heading: float) -> Swimmer:
        """A swimmer at ``params`` on its limit cycle at starting phase ``phase`` (of
        :data:`START_PHASES`), base at the origin, head angle ``heading``."""

    def restore(self, snapshot: Any) -> Swimmer:
        """The swimmer a :meth:`Swimmer.snapshot` was taken of, continuing identically."""

    def vector_env(self, env_id: str, num_envs: int, **kwargs: Any) -> Any:
        """``gym.make_vec(env_id, num_envs, model=name, **kwargs)``: a Gymnasium VectorEnv of
        ``num_envs`` swimmers on this rung, equal to ``SyncVectorEnv`` over single envs."""


class MechanisticRung:
    """A registered swimming model (chemoEH, decoupled, ...) integrated as a Simulation from
    cached limit-cycle states (:mod:`.limit_cycle`)."""

    def __init__(self, name: str):
        self.name = name

    def prepare(self, params: SwimmerParams, options: SolverOptions,
                spans: tuple[float, float, float]) -> None:
        """Spans within the documented maxima (:mod:`.spans`; ValueError naming the span
        otherwise); the limit cycle is computed (and cached) on demand."""
        check_spans(*spans)

    def start(self, params: SwimmerParams, options: SolverOptions,
              spans: tuple[float, float, float], phase: int, heading: float) -> Simulation:
        cycle = limit_cycle(self.name, params, options, phases=START_PHASES)
        return Simulation.restore(place(cycle.snapshots[phase], 0.0, 0.0, heading))

    def restore(self, snapshot) -> Simulation:
        return Simulation.restore(snapshot)

    def vector_env(self, env_id: str, num_envs: int, **kwargs: Any):
        """The batched SyncVectorEnv (:mod:`.batched`): one compiled solver call for all."""
        from .batched import BatchedSwimmerEnv
        return BatchedSwimmerEnv(env_id, num_envs, **kwargs)


_RUNGS: Registry[Rung] = Registry("model", Rung)

#: Make a rung available to the envs as ``model=rung.name``; returns it.
register_rung = _RUNGS.register


def rung_names() -> tuple[str, ...]:
    """The envs' models: every swimming registered model, then the other rungs."""
    swimmers = tuple(n for n in model_names()
                     if issubclass(get_model(n).params_type, SwimmerParams))
    return swimmers + tuple(n for n in _RUNGS.names() if n not in swimmers)


def get_rung(name: str) -> Rung:
    """The rung ``name`` (ValueError naming the valid ones)."""
    if name in _RUNGS:
        return _RUNGS.get(name)
    if name in rung_names():
        return MechanisticRung(name)
    raise ValueError(f"model must be one of {rung_names()}, got {name!r}")


def _register_package_rungs() -> None:
    from ..phase.rung import PhaseRung
    register_rung(PhaseRung())


_register_package_rungs()
