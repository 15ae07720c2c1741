"""The decoupled swimmer: the RD beat (:class:`~.rd.RDModel`'s DAE) moved as a rigid body by
resistive-force theory (:class:`~.bodies.RigidBody`).  Valid in the decoupling region
(Ĥ < 5 %), where viscous moments barely shape the beat.

Sp is inert here: the RD beat has no viscous term, and every drag of the rigid-body balance
(flagellum and head) scales with Sp⁴, so the zero-force, zero-torque velocities of a given beat
do not depend on it.  The envs therefore refuse a viscosity span that leaves the decoupling
region on this rung (:mod:`flagella_gym.rungs.spans`); chemoEH is the rung where Sp acts."""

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
