"""Models of the flagellum and its body, by name: ``get_model("rd" | "chemoeh" |
"decoupled")``.

Each model implements :class:`~.protocol.Model` and brings a :class:`~.protocol.Body`; a new
one is a module with such a class, registered with :func:`register` -- nothing else changes.
"""

from __future__ import annotations

from .bodies import FixedFrame, PoseInState, RigidBody
from .chemoeh import ChemoEHModel
from .decoupled import DecoupledModel
from .protocol import Body, BodyRow, Integrator, Model
from .rd import RDModel

__all__ = ["Model", "Body", "BodyRow", "Integrator", "FixedFrame", "PoseInState", "RigidBody",
           "register", "unregister", "get_model", "model_names", "MODEL_NAMES"]

_REGISTRY: dict[str, Model] = {}


def register(model: Model) -> Model:
    """Make ``model`` available by its name to simulations, sweeps and the CLI; returns it."""
    if not isinstance(model, Model):
        raise TypeError(f"{model!r} does not implement flagella_gym.models.Model")
    _REGISTRY[model.name] = model
    return model


def unregister(name: str) -> None:
    """Remove the model ``name`` (registered with :func:`register`)."""
    get_model(name)
    del _REGISTRY[name]


def model_names() -> tuple[str, ...]:
    """Registered model names, in registration order."""
    return tuple(_REGISTRY)


def get_model(name: str) -> Model:
    """The registered model ``name`` (ValueError naming the valid ones)."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"model must be one of {model_names()}, got {name!r}") from None


for _model in (RDModel(), ChemoEHModel(), DecoupledModel()):
    register(_model)

#: The package's own models (``model_names()`` also lists registered ones).
MODEL_NAMES = model_names()
