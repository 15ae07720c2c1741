"""One swimmer of a rung whose model steps swimmers as arrays (the phase model, the surrogate),
behind the :class:`~.protocol.Swimmer` protocol: the arrays model with N = 1, read as one
swimmer.  A rung's swimmer subclasses :class:`ArraySwimmer` and adds what is its own: its
controls, its step, its snapshot."""

from __future__ import annotations

import numpy as np

from ..models.bodies import rigid_to_lab
from ..physics.geometry import uniform_centreline

__all__ = ["ArraySwimmer"]


class ArraySwimmer:
    """Time, pose, fields and sensors of swimmer 0 of an arrays model.

    Args:
        model: the arrays model with one swimmer: ``t`` (1,), ``pose`` (1, 3),
            ``fields(index)`` (γ, n⁺, n⁻ each (1, K)), ``get_state``/``set_state``.
        points: arclength nodes m of its fields.
    """

    def __init__(self, model, points: int):
        self._model = model
        self._s = np.linspace(0.0, 1.0, points)
        self._nodes = np.arange(points)
        self.steps = 0

    @property
    def t(self) -> float:
        return float(self._model.t[0])

    @property
    def pose(self) -> np.ndarray:
        return self._model.pose[0].copy()

    def fields(self) -> dict[str, np.ndarray]:
        """γ (head frame), n⁺, n⁻ and the lab centreline x, y (m,) of the current beat."""
        f = {k: v[0] for k, v in self._model.fields(self._nodes).items()}
        f["x"], f["y"] = uniform_centreline(f["gamma"], self._s[1] - self._s[0])
        lab = rigid_to_lab({k: v[None] for k, v in f.items()}, self.pose[None, :])
        return {k: np.asarray(v)[0] for k, v in lab.items()}

    def sensed(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """γ (head frame), n⁺, n⁻ at nodes ``index`` (K,), each (K,): the model's own
        look-up at those nodes only (node by node the same numbers as :meth:`fields`)."""
        return {k: v[0] for k, v in self._model.fields(index).items()}

    def _continue_from(self, state: dict, steps: int) -> None:
        """Take a snapshot's model state and step count (restore)."""
        self._model.set_state(state)
        self.steps = steps
