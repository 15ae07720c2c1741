"""The decoupled swimmer: the RD beat (:class:`~.rd.RDModel`'s DAE) moved as a rigid body by
resistive-force theory (:class:`~.bodies.RigidBody`).  Valid in the decoupling region
(Sp ≈ 1), where viscous moments barely shape the beat."""

from __future__ import annotations

from ..parameters import SwimmerParams
from .bodies import RigidBody
from .rd import RDModel

__all__ = ["DecoupledModel"]


class DecoupledModel(RDModel):
    """The RD model's residual, band, masks and fields, on a rigid body."""

    name = "decoupled"
    summary = "RD beat moved as a rigid body by RFT (cheap)"
    params_type = SwimmerParams

    def new_body(self, params: SwimmerParams) -> RigidBody:
        return RigidBody(params)
