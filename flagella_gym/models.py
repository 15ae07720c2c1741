"""Model adapters: what the generic simulation driver needs to know about each DAE model.

An adapter bundles a model's compiled residual, its band, which unknowns are algebraic or
bound fractions, its tolerances, a starting state, and how to turn raw states into named
fields.  The RD and chemoEH models have adapters; the decoupled swimmer runs the RD adapter
and adds rigid-body motion (see :mod:`flagella_gym.simulation`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .parameters import MotorParams, SwimmerParams
from .physics import chemoeh, rd
from .results import head_frame_centreline

__all__ = ["ModelAdapter", "RD", "CHEMOEH", "adapter", "MODEL_NAMES"]

MODEL_NAMES = ("rd", "chemoeh", "decoupled")


@dataclass(frozen=True)
class ModelAdapter:
    """Static description of one DAE model.

    Attributes:
        name: model name.
        residual: compiled ``residual(t, y, yp, r, p)``.
        lband, uband: half-bandwidths of dF/dy + c dF/dy'.
        pack_params: (params, points) -> parameter vector.
        algebraic_mask, motor_mask, shape_mask: points -> boolean masks over the unknowns.
        start: (params, points) -> state with the paper's perturbation (algebraic parts are
            guesses; the driver makes the state consistent).
        fields: (states (n, N), params, s) -> named arrays on (time, s) and (time,).
        generic: parameters with every coupling on, for :meth:`structure_params`.
    """

    name: str
    residual: Callable
    lband: int
    uband: int
    pack_params: Callable[[MotorParams, int], np.ndarray]
    algebraic_mask: Callable[[int], np.ndarray]
    motor_mask: Callable[[int], np.ndarray]
    shape_mask: Callable[[int], np.ndarray]
    start: Callable[[MotorParams, int], np.ndarray]
    fields: Callable[[np.ndarray, MotorParams, np.ndarray], dict[str, np.ndarray]]
    generic: MotorParams

    def structure_params(self, points: int) -> np.ndarray:
        """Parameter vector at which the residual's sparsity is probed: every coupling on and
        every term of order one (at a strongly driven state a motor rate e^{f*(1 ± ζV)}
        underflows, and the unknowns it couples become invisible to a probe)."""
        return self.pack_params(self.generic, points)

    def atol(self, points: int, shape: float, motors: float, algebraic: float) -> np.ndarray:
        """Absolute tolerances per unknown (angles, bound fractions, algebraic forces)."""
        atol = np.full(self.shape_mask(points).shape[0], shape)
        atol[self.motor_mask(points)] = motors
        atol[self.algebraic_mask(points)] = algebraic
        return atol


def _rd_start(params: MotorParams, points: int) -> np.ndarray:
    return rd.initial_state(params, points)[0]


def _rd_shape_mask(points: int) -> np.ndarray:
    mask = np.zeros((points, rd.NV), dtype=bool)
    mask[:, 0] = True
    return mask.ravel()


def _rd_fields(states: np.ndarray, params: MotorParams, s: np.ndarray) -> dict[str, np.ndarray]:
    f = rd.unpack(states)
    f["shear_rate"] = rd.shear_rate(f["gamma"], f["n_plus"], f["n_minus"], params)
    f["x"], f["y"] = head_frame_centreline(f["gamma"], s)
    return f


def _chemoeh_fields(states: np.ndarray, params: SwimmerParams,
                    s: np.ndarray) -> dict[str, np.ndarray]:
    f = chemoeh.unpack(states)
    x, y = head_frame_centreline(f["theta"], s)
    f["x"] = x + f["x0"][..., None]
    f["y"] = y + f["y0"][..., None]
    return f


#: Every coupling on (motors, internal viscosity, curvature, sliding feedback), terms of order one.
_GENERIC = dict(mu=1.0, mu_a=1.0, eta=0.5, zeta=0.5, f_star=1.0, lam=1.0, curvature=0.1,
                feedback=True)

RD = ModelAdapter("rd", rd.residual, rd.LOWER_BANDWIDTH, rd.UPPER_BANDWIDTH, rd.pack_params,
                  rd.algebraic_mask, rd.motor_mask, _rd_shape_mask, _rd_start, _rd_fields,
                  MotorParams(**_GENERIC))
CHEMOEH = ModelAdapter("chemoeh", chemoeh.residual, chemoeh.LOWER_BANDWIDTH,
                       chemoeh.UPPER_BANDWIDTH, chemoeh.pack_params, chemoeh.algebraic_mask,
                       chemoeh.motor_mask, chemoeh.shape_mask, chemoeh.paper_start,
                       _chemoeh_fields, SwimmerParams(**_GENERIC, sp=1.0))


def adapter(model: str) -> ModelAdapter:
    """The DAE adapter that integrates ``model`` (decoupled runs on the RD adapter)."""
    if model not in MODEL_NAMES:
        raise ValueError(f"model must be one of {MODEL_NAMES}, got {model!r}")
    return CHEMOEH if model == "chemoeh" else RD
