"""The mechanistic rungs ("chemoeh", "decoupled": any registered model that swims): a
:class:`~flagella_gym.simulation.Simulation` started from cached limit-cycle states
(:mod:`flagella_gym.simulation.limit_cycle`), within the action spans where the models were
measured well posed (:mod:`.spans`)."""

from __future__ import annotations

from ..parameters import SwimmerParams
from ..simulation.driver import Simulation
from ..simulation.limit_cycle import limit_cycle, place
from ..simulation.options import SolverOptions
from .protocol import START_PHASES
from .spans import check_spans

__all__ = ["MechanisticRung"]


class MechanisticRung:
    """A registered swimming model (chemoEH, decoupled, ...) integrated as a Simulation from
    cached limit-cycle states; many are stepped in one compiled solver call by the batched
    SyncVectorEnv (:mod:`flagella_gym.envs.batched`)."""

    vector_env = "flagella_gym.envs.batched:BatchedSwimmerEnv"

    def __init__(self, name: str):
        self.name = name

    def prepare(self, params: SwimmerParams, options: SolverOptions,
                spans: tuple[float, float, float],
                actions: tuple[str, ...] = ("activity", "viscosity", "asymmetry")) -> None:
        """Spans within the documented maxima (:mod:`.spans`; ValueError naming the span
        otherwise; checked whatever the actions); the limit cycle is computed (and cached)
        on demand."""
        check_spans(*spans, model=self.name)

    def start(self, params: SwimmerParams, options: SolverOptions,
              spans: tuple[float, float, float], phase: int, heading: float,
              actions: tuple[str, ...] = ("activity", "viscosity", "asymmetry")) -> Simulation:
        cycle = limit_cycle(self.name, params, options, phases=START_PHASES)
        return Simulation.restore(place(cycle.snapshots[phase], 0.0, 0.0, heading))

    def restore(self, snapshot) -> Simulation:
        return Simulation.restore(snapshot)
