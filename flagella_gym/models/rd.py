"""The RD model of the beat (head frame, fixed): :mod:`flagella_gym.physics.rd_dae` as a
:class:`~.protocol.Model`."""

from __future__ import annotations

import numpy as np

from ..parameters import MotorParams
from ..physics import rd_dae
from ..physics.geometry import head_frame_centreline
from .bodies import FixedFrame
from .dae import BandedDAE

__all__ = ["RDModel", "rd_fields"]


def rd_fields(states: np.ndarray, params: MotorParams, s: np.ndarray) -> dict[str, np.ndarray]:
    """γ, n±, the shear rate γ_t and the head-frame centreline x, y of RD states (n_t, 3m)."""
    f = rd_dae.unpack(states)
    f["shear_rate"] = rd_dae.shear_rate(f["gamma"], f["n_plus"], f["n_minus"], params)
    f["x"], f["y"] = head_frame_centreline(f["gamma"], s)
    return f


class RDModel(BandedDAE, physics=rd_dae):
    """γ, n⁺, n⁻ per node, interleaved; band (5, 3)."""

    name = "rd"
    summary = "RD beat model (head frame)"
    params_type = MotorParams
    fields = staticmethod(rd_fields)

    @staticmethod
    def shape_mask(points: int) -> np.ndarray:
        """γ at every node."""
        mask = np.zeros((points, rd_dae.NV), dtype=bool)
        mask[:, 0] = True
        return mask.ravel()

    @staticmethod
    def start(params: MotorParams, points: int) -> np.ndarray:
        """The paper's Gaussian perturbation of γ, n± = n0."""
        return rd_dae.initial_state(params, points)[0]

    def new_body(self, params: MotorParams) -> FixedFrame:
        return FixedFrame()
