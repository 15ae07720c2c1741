"""Models of the flagellum and its body, by name: ``get_model("rd" | "chemoeh" |
"decoupled")``.

Each model implements :class:`~.protocol.Model` and brings a :class:`~.protocol.Body`; a new
one is a module with such a class, registered with :func:`register` -- nothing else changes.
"""

from __future__ import annotations

from ..registry import Registry
from .bodies import FixedFrame, PoseInState, RigidBody
from .chemoeh import ChemoEHModel
from .decoupled import DecoupledModel
from .protocol import Body, BodyRow, Integrator, Model
from .rd import RDModel

__all__ = ["Model", "Body", "BodyRow", "Integrator", "FixedFrame", "PoseInState", "RigidBody",
           "register", "unregister", "get_model", "model_names"]

_MODELS: Registry[Model] = Registry("model", Model)

#: Make a model available by its name to simulations, sweeps and the CLI; returns it.
register = _MODELS.register
#: Remove a registered model by name.
unregister = _MODELS.unregister
#: Registered model names, in registration order.
model_names = _MODELS.names
#: The registered model of a name (ValueError naming the valid ones).
get_model = _MODELS.get


for _model in (RDModel(), ChemoEHModel(), DecoupledModel()):
    register(_model)
