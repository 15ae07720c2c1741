"""The fidelity ladder behind the envs, registered in one place: ``get_rung(name)``.

* ``"chemoeh"``, ``"decoupled"`` -- the mechanistic rungs (:mod:`.mechanistic`): every
  registered model that swims is one, started from its cached limit cycle;
* ``"phase"`` -- the phase-reduced swimmer (:mod:`.phase`, the model in
  :mod:`flagella_gym.phase`);
* ``"surrogate"`` -- the learned surrogate of the decoupled swimmer (:mod:`.surrogate`, the
  model in :mod:`flagella_gym.surrogate`).

Each implements :class:`~.protocol.Rung` and returns :class:`~.protocol.Swimmer` objects; a new
rung is one module with such a class, registered with :func:`register_rung`.  How far each
rung's actions may reach: :mod:`.spans`.
"""

from __future__ import annotations

from ..models import get_model, model_names
from ..parameters import SwimmerParams
from ..registry import Registry
from .mechanistic import MechanisticRung
from .phase import PhaseRung
from .protocol import START_PHASES, Rung, Swimmer
from . import surrogate as _surrogate
from .surrogate import SurrogateRung

__all__ = ["Swimmer", "Rung", "MechanisticRung", "PhaseRung", "SurrogateRung", "register_rung", "get_rung",
           "rung_names", "START_PHASES"]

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


register_rung(PhaseRung())
register_rung(_surrogate.REGISTERED)
