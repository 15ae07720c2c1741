"""The phase rung (``model="phase"``): one phase-reduced swimmer
(:class:`~flagella_gym.phase.swimmer.PhaseSwimmers` with N = 1) behind the
:class:`~.protocol.Swimmer` protocol, started from the same draws as the mechanistic rungs; many
are stepped as arrays by :class:`flagella_gym.envs.phase_vector.PhaseVectorEnv`.

The tables come from :func:`~flagella_gym.phase.cache.tables_for` for the env's base parameters,
nodes and action spans (:func:`table_spec_for`): within the decoupling region
(``viscosity_span`` ≤ 2) the decoupled cycles with the shipped table's chemoEH viscosity axis
(:func:`~flagella_gym.phase.table_spec.default_spec`); beyond it, where the fluid shapes the
beat and no decoupled cycle stands for it, chemoEH's own cycles
(:func:`~flagella_gym.phase.table_spec.viscosity_spec`, shipped for envs whose only action is
the viscosity).  A shipped table where it covers them, a cached one, or a clear error naming
the command that builds one.  Starting phase k of 16 is the phase of the table model's base
cycle's cached snapshot k (decoupled; chemoEH for chemoEH's own cycles), so ``reset(seed=s)``
starts the same beat at the same pose on the phase rung and the rung its table comes from.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..parameters import SwimmerParams
from ..phase.cache import tables_for
from ..phase.table_spec import TableSpec, default_spec, viscosity_spec
from ..phase.swimmer import PhaseSwimmers
from ..phase.table import PhaseTables
from ..simulation.options import SolverOptions
from .array_swimmer import ArraySwimmer

__all__ = ["PhaseRung", "PhaseSwimmer", "PhaseSnapshot", "table_spec_for", "ALL_ACTIONS"]

#: the env's action names (flagella_gym.envs.base.ACTION_NAMES; the rung sits below the envs)
ALL_ACTIONS = ("activity", "viscosity", "asymmetry")


def table_spec_for(params: SwimmerParams, options: SolverOptions,
                   spans: tuple[float, float, float],
                   actions: tuple[str, ...] = ALL_ACTIONS) -> TableSpec:
    """The spec of the table an env needs: its base ``params``, nodes and tolerance
    (``options``), action ``spans`` (activity_span, viscosity_span, max_curvature) and the
    ``actions`` it takes.

    A viscosity span within the default table's (2: the decoupling region) gets
    :func:`~flagella_gym.phase.table_spec.default_spec`; a wider one on an env that acts on the
    viscosity gets chemoEH's own cycles (:func:`~flagella_gym.phase.table_spec.viscosity_spec`),
    with one-point activity and asymmetry axes where the env does not act on them (so one
    shipped table serves every env whose only action is the viscosity)."""
    common = {"params": params, "points": options.points, "rtol": options.rtol}
    if "viscosity" not in actions or spans[1] <= default_spec().viscosity_span + 1e-12:
        return default_spec(**common, activity_span=spans[0], viscosity_span=spans[1],
                            max_curvature=spans[2])
    changes = {"viscosity_span": spans[1]}
    if "activity" in actions:
        changes.update(n_activity=default_spec().n_activity, activity_span=spans[0])
    if "asymmetry" in actions:
        changes.update(n_asymmetry=default_spec().n_asymmetry, max_curvature=spans[2])
    return dataclasses.replace(viscosity_spec(**common), **changes)


@dataclass(frozen=True)
class PhaseSnapshot:
    """A phase swimmer's state (picklable): the spec of its tables, its parameters, the model's
    state arrays and its step count."""

    spec: TableSpec
    params: SwimmerParams
    state: dict
    steps: int


class PhaseSwimmer(ArraySwimmer):
    """One phase-reduced swimmer with the env-facing interface of a Simulation."""

    def __init__(self, tables: PhaseTables, params: SwimmerParams):
        super().__init__(PhaseSwimmers(tables, 1), tables.spec.points)
        self.tables = tables
        self.set_params(params)

    def start(self, phase: float, pose: np.ndarray) -> None:
        """On the current control's cycle at phase φ ∈ [0, 1), base pose (x0, y0, θ0)."""
        self._model.reset(np.ones(1, bool), np.array([phase]), pose[None, :], self._controls)

    def set_params(self, params: SwimmerParams) -> None:
        """New controls (μa, Sp, C); ValueError naming the control if the table does not
        reach it."""
        controls = np.array([[params.mu_a, params.sp, params.curvature]])
        self._normalised = self._model.normalise(controls)   # checked once, used each step
        self._controls, self.params = controls, params

    def try_advance(self, t: float) -> str:
        self._model.step_normalised(self._normalised, t - self.t)
        self.steps += 1
        return ""

    def statistics(self) -> dict:
        return {"phase_steps": self.steps}

    def snapshot(self) -> PhaseSnapshot:
        return PhaseSnapshot(self.tables.spec, self.params, self._model.get_state(), self.steps)

    @classmethod
    def restore(cls, tables: PhaseTables, snapshot: PhaseSnapshot) -> "PhaseSwimmer":
        """The swimmer ``snapshot`` was taken of (on ``tables``), continuing identically."""
        swimmer = cls(tables, snapshot.params)
        swimmer._continue_from(snapshot.state, snapshot.steps)
        return swimmer


class PhaseRung:
    """``model="phase"``: the phase-reduced decoupled swimmer, chemoEH's Sp dependence on its
    viscosity axis; beyond the decoupling region chemoEH's own cycles (module docstring)."""

    name = "phase"
    vector_env = "flagella_gym.envs.phase_vector:PhaseVectorEnv"

    def __init__(self):
        self._tables: dict[str, PhaseTables] = {}

    def tables(self, params: SwimmerParams, options: SolverOptions,
               spans: tuple[float, float, float],
               actions: tuple[str, ...] = ALL_ACTIONS) -> PhaseTables:
        """The table for an env at ``params``, ``options``, ``spans`` (activity_span,
        viscosity_span, max_curvature) and ``actions`` (:func:`table_spec_for`);
        StaleTableError (a ValueError) saying what to run if none serves (e.g. a
        viscosity_span beyond 2 on an env that also acts on the activity)."""
        spec = table_spec_for(params, options, spans, tuple(actions))
        if spec.key() not in self._tables:
            self._tables[spec.key()] = tables_for(spec)
        return self._tables[spec.key()]

    def prepare(self, params, options, spans, actions=ALL_ACTIONS) -> None:
        self.tables(params, options, spans, actions)

    def start(self, params, options, spans, phase: int, heading: float,
              actions=ALL_ACTIONS) -> PhaseSwimmer:
        tables = self.tables(params, options, spans, actions)
        swimmer = PhaseSwimmer(tables, params)
        phi = tables.snapshot_phases(tables.base_index())[phase]
        swimmer.start(float(phi), np.array([0.0, 0.0, heading]))
        return swimmer

    def restore(self, snapshot: PhaseSnapshot) -> PhaseSwimmer:
        tables = self._tables.get(snapshot.spec.key()) or tables_for(snapshot.spec)
        return PhaseSwimmer.restore(tables, snapshot)
