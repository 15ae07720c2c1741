"""The chemoEH free swimmer: :mod:`flagella_gym.physics.chemoeh_dae` as a
:class:`~.protocol.Model` whose pose (base point, head angle) is part of the state."""

from __future__ import annotations

import numpy as np

from ..parameters import SwimmerParams
from ..physics import chemoeh_dae
from ..physics.geometry import head_frame_centreline
from .bodies import PoseInState
from .dae import BandedDAE

__all__ = ["ChemoEHModel"]


class ChemoEHModel(BandedDAE, physics=chemoeh_dae):
    """Head (x0, y0) and 7 unknowns per node, stored tip first; band (12, 9)."""

    name = "chemoeh"
    summary = "chemoEH free swimmer (full elastohydrodynamics)"
    params_type = SwimmerParams
    shape_mask = staticmethod(chemoeh_dae.shape_mask)
    start = staticmethod(chemoeh_dae.paper_start)

    @staticmethod
    def fields(states: np.ndarray, params: SwimmerParams,
               s: np.ndarray) -> dict[str, np.ndarray]:
        """chemoEH's unknowns by name and the lab-frame centreline x, y."""
        f = chemoeh_dae.unpack(states)
        x, y = head_frame_centreline(f["theta"], s)
        f["x"] = x + f["x0"][..., None]
        f["y"] = y + f["y0"][..., None]
        return f

    def new_body(self, params: SwimmerParams) -> PoseInState:
        return PoseInState(chemoeh_dae.X0, chemoeh_dae.Y0, chemoeh_dae.THETA0)
