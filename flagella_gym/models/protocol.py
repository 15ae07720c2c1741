"""The two roles a swimmer model plays, written down as protocols.

A **model** is a banded DAE F(t, y, y') = 0 over ``points`` arclength nodes: its compiled
residual and band, which unknowns are algebraic, bound fractions or shape, a starting state,
and how raw states become named fields.  A **body** says where that state is in the lab: a
fixed frame (the RD model's head frame), a pose carried inside the state (chemoEH: base point
and head angle are unknowns of the DAE), or a rigid body moved beside the DAE (the decoupled
swimmer: resistive-force theory turns each shape into a rigid-body velocity).

:class:`~flagella_gym.simulation.Simulation` is (model, body, integrator) and never asks which
model it runs; a new model is one module with a class implementing :class:`Model` (and, if
none of :mod:`.bodies` fits, a :class:`Body`), registered with
:func:`flagella_gym.models.register`.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..numerics.solver import ResidualFn
from ..parameters import MotorParams

__all__ = ["Model", "Body", "Integrator", "BodyRow"]


class BodyRow(NamedTuple):
    """What the batched kernel needs of a rigid body (see
    :mod:`flagella_gym.numerics.batch_kernel`): drag coefficients (5,), lab pose
    (x0, y0, θ0) (3,), the cached velocity state (BODY_STATE,) and the pose sub-step dt (τ)."""

    coefficients: np.ndarray
    pose: np.ndarray
    state: np.ndarray
    dt: float


@runtime_checkable
class Integrator(Protocol):
    """What a body needs of the integrator it rides on (both :class:`~flagella_gym.numerics.
    bdf.BDFSolver` and :class:`~flagella_gym.numerics.ida.DAESolver` are one)."""

    t: float
    params: np.ndarray

    @property
    def y(self) -> np.ndarray: ...

    @property
    def yp(self) -> np.ndarray: ...

    def advance(self, t: float) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class Body(Protocol):
    """Where a model's state is in the lab frame, and how that pose moves.

    Attributes:
        steps_with_solver: True if advancing the body is advancing the integrator (the pose is
            fixed or part of y), so whole runs may go through the integrator's fast path.
    """

    steps_with_solver: bool

    def place_start(self, y: np.ndarray, pose: np.ndarray) -> None:
        """Put a fresh state y (n,) at the lab pose (x0, y0, θ0) (in y, or in the body)."""

    def pose(self, y: np.ndarray) -> np.ndarray:
        """Lab pose (x0, y0, θ0) of the base point and head angle for state y, (3,)."""

    def advance(self, solver: Integrator, t: float) -> None:
        """Integrate ``solver`` (and the pose) to time ``t``; raises SolverFailure."""

    def set_params(self, params: MotorParams) -> None:
        """New physical parameters (e.g. Sp changed by a controller)."""

    def to_lab(self, fields: dict[str, np.ndarray], poses: np.ndarray) -> dict[str, np.ndarray]:
        """The model's fields (arrays (n_t, m) and (n_t,)) in the lab frame, with ``theta``,
        ``x``, ``y``, ``x0``, ``y0``, ``theta0`` where the body swims; ``poses`` (n_t, 3)."""

    def head_frame_velocity(self, solver: Integrator) -> np.ndarray:
        """Velocity (U_x, U_y, Ω) (3,) of the base in the head frame (L/τ, rad/τ) at the
        integrator's current state (the phase rung tabulates it along limit cycles)."""

    def place(self, state: np.ndarray, rate: np.ndarray, pose: np.ndarray,
              to: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A consistent (y, y', pose) moved rigidly so that the base is at (x, y) and the head
        angle is θ0, ``to`` = (x, y, θ0); copies."""

    def save(self) -> Any:
        """A picklable copy of what the body keeps beside its pose (caches), for snapshots."""

    def load(self, pose: np.ndarray, saved: Any) -> None:
        """Continue at the lab ``pose`` (3,) with :meth:`save`'s output (None: nothing saved);
        a body whose pose is part of y (or fixed) takes it from there instead."""

    def batch_row(self, t: float) -> BodyRow | None:
        """This body's row of a batched kernel call at time t, or None if the integrator
        alone moves it (``steps_with_solver``)."""

    def take_batch_row(self, row: BodyRow) -> None:
        """Continue from a row the batched kernel advanced."""


@runtime_checkable
class Model(Protocol):
    """A banded DAE model of the flagellum (see the module docstring).

    Attributes:
        name: the registry key (``simulate(name, ...)``, ``SolverOptions``-independent).
        summary: one line for help texts.
        params_type: :class:`MotorParams` or a subclass the model needs (e.g. SwimmerParams).
        residual: compiled ``residual(t, y, yp, r, p)``.
        lband, uband: half-bandwidths of ∂F/∂y + c ∂F/∂y'.

    Optional: ``unpack(states)``, the unknowns of states (..., n) by name without derived
    fields; :meth:`Simulation.sensed <flagella_gym.simulation.Simulation.sensed>` reads the
    env's sensors from it where a model has it (the package's models do), else from
    :meth:`fields`.
    """

    name: str
    summary: str
    params_type: type
    residual: ResidualFn
    lband: int
    uband: int

    def pack_params(self, params: MotorParams, points: int) -> np.ndarray:
        """The residual's parameter vector p."""

    def algebraic_mask(self, points: int) -> np.ndarray:
        """Boolean mask (n,) of the algebraic unknowns."""

    def motor_mask(self, points: int) -> np.ndarray:
        """Boolean mask (n,) of the bound fractions (kept ≥ 0)."""

    def shape_mask(self, points: int) -> np.ndarray:
        """Boolean mask (n,) of the shape (and position) unknowns."""

    def start(self, params: MotorParams, points: int) -> np.ndarray:
        """The paper's starting state y (n,) at t = 0 (algebraic parts are guesses; the driver
        makes the state consistent)."""

    def fields(self, states: np.ndarray, params: MotorParams,
               s: np.ndarray) -> dict[str, np.ndarray]:
        """Named arrays of ``states`` (n_t, n): (n_t, m) along s and (n_t,) scalars, in the
        model's own frame."""

    def structure_params(self, points: int) -> np.ndarray:
        """Parameter vector at which the Jacobian's sparsity is probed."""

    def atol(self, points: int, shape: float, motors: float, algebraic: float) -> np.ndarray:
        """Absolute tolerances per unknown (n,)."""

    def consistent(self, t: float, y: np.ndarray, yp: np.ndarray, params: MotorParams,
                   points: int) -> tuple[np.ndarray, np.ndarray]:
        """Copies (y, y') with F = 0: y's differential unknowns kept, the algebraic ones and
        y' solved for (after a start, a parameter change or a restore)."""

    def new_body(self, params: MotorParams) -> Body:
        """A body for one simulation of this model at ``params``."""
