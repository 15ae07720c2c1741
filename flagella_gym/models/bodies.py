"""The three bodies a model can have (see :class:`~.protocol.Body`).

* :class:`FixedFrame` -- the RD model's head frame: nothing moves, the pose is the origin.
* :class:`PoseInState` -- chemoEH: the base point (x0, y0) and the head angle θ0 are unknowns
  of the DAE itself, so the integrator moves them.
* :class:`RigidBody` -- the decoupled swimmer: the RD beat in the head frame, moved as a rigid
  body whose velocity follows from zero force and torque under RFT
  (:mod:`flagella_gym.physics.rigid_body`), integrated beside the DAE by the trapezoid rule in
  sub-steps of ``dt``.
"""

from __future__ import annotations

import numpy as np

from ..numerics.batch_kernel import B_T, B_VALID, BODY_STATE
from ..parameters import SwimmerParams
from ..physics.rigid_body import body_vector, body_velocity, pose_step
from .protocol import BodyRow, Integrator

__all__ = ["FixedFrame", "PoseInState", "RigidBody", "rigid_to_lab"]


def rigid_to_lab(fields: dict[str, np.ndarray], poses: np.ndarray) -> dict[str, np.ndarray]:
    """Head-frame fields (``gamma``, centreline ``x``, ``y``: (n_t, m)) of a rigid body at lab
    poses (n_t, 3) in the lab frame, with ``theta`` and ``x0``, ``y0``, ``theta0`` (n_t,)."""
    theta0 = poses[:, 2]
    fields["theta"] = fields["gamma"] + theta0[:, None]
    x, y = fields.pop("x"), fields.pop("y")  # head frame -> lab frame
    c, sn = np.cos(theta0)[:, None], np.sin(theta0)[:, None]
    fields["x"] = poses[:, 0:1] + c * x - sn * y
    fields["y"] = poses[:, 1:2] + sn * x + c * y
    fields["x0"], fields["y0"], fields["theta0"] = poses[:, 0], poses[:, 1], theta0
    return fields


class FixedFrame:
    """The head frame of the RD model: the pose is (0, 0, 0) and the fields are the model's."""

    steps_with_solver = True

    def place_start(self, y: np.ndarray, pose: np.ndarray) -> None:
        """Nothing to place: the head frame has no pose."""

    def pose(self, y: np.ndarray) -> np.ndarray:
        return np.zeros(3)

    def advance(self, solver: Integrator, t: float) -> None:
        solver.advance(t)

    def set_params(self, params) -> None:
        """The frame does not depend on the parameters."""

    def to_lab(self, fields: dict[str, np.ndarray], poses: np.ndarray) -> dict[str, np.ndarray]:
        return fields

    def head_frame_velocity(self, solver: Integrator) -> np.ndarray:
        """The head frame does not move: (0, 0, 0)."""
        return np.zeros(3)

    def place(self, state, rate, pose, to):
        return state.copy(), rate.copy(), np.array(to, dtype=float)

    def save(self) -> None:
        return None

    def load(self, pose: np.ndarray, saved) -> None:
        """The pose is fixed (or in y): nothing to load."""

    def batch_row(self, t: float) -> None:
        return None

    def take_batch_row(self, row: BodyRow) -> None:
        """Never handed a row."""


class PoseInState(FixedFrame):
    """A pose carried by the DAE's own unknowns: indices ``x0``, ``y0``, ``theta0`` of y.

    Args:
        x0, y0, theta0: indices of the base point and head angle in the state vector; the
            base velocity's components in y' are ``x0`` and ``y0`` too.
    """

    def __init__(self, x0: int, y0: int, theta0: int):
        self.index = (x0, y0, theta0)

    def place_start(self, y: np.ndarray, pose: np.ndarray) -> None:
        y[list(self.index)] = pose

    def pose(self, y: np.ndarray) -> np.ndarray:
        return np.array([y[i] for i in self.index])

    def head_frame_velocity(self, solver: Integrator) -> np.ndarray:
        """(U_x, U_y, Ω) of the base in the head frame from the pose's rates in y', (3,)."""
        ix, iy, it = self.index
        y, yp = solver.y, solver.yp
        c, s = np.cos(y[it]), np.sin(y[it])
        return np.array([c * yp[ix] + s * yp[iy], -s * yp[ix] + c * yp[iy], yp[it]])

    def place(self, state, rate, pose, to):
        """Rigid motion of the whole swimmer: internal forces and shear are frame-invariant;
        only the pose and the base velocity rotate."""
        ix, iy, it = self.index
        state, rate = state.copy(), rate.copy()
        turn = to[2] - state[it]
        c, s = np.cos(turn), np.sin(turn)
        state[ix], state[iy], state[it] = to
        rate[ix], rate[iy] = c * rate[ix] - s * rate[iy], s * rate[ix] + c * rate[iy]
        return state, rate, np.array(to, dtype=float)


class RigidBody:
    """The decoupled swimmer's rigid body: lab pose (x0, y0, θ0) of the base and head,
    advanced by the trapezoid rule on head-frame velocities (U_x, U_y, Ω) of the RD shape.

    The body-frame velocity depends on the shape only, so each sub-step evaluates it once and
    the next sub-step reuses it (``cache``: the time and velocity of the last evaluation).
    The batched kernel (:mod:`flagella_gym.numerics.batch_kernel`) runs the same loop
    compiled, bit for bit.

    Args:
        params: the swimmer's parameters (drag coefficients).
        dt: sub-step of the pose integration, τ.
    """

    steps_with_solver = False

    def __init__(self, params: SwimmerParams, dt: float = 0.01):
        self.dt = dt
        self.coefficients = body_vector(params)
        self.lab_pose = np.zeros(3)
        self.cache: tuple[float, np.ndarray] | None = None

    def place_start(self, y: np.ndarray, pose: np.ndarray) -> None:
        self.lab_pose[:] = pose

    def pose(self, y: np.ndarray) -> np.ndarray:
        return self.lab_pose.copy()

    def velocity(self, solver: Integrator, y: np.ndarray) -> np.ndarray:
        """Head-frame (U_x, U_y, Ω) for the RD state y (3m,)."""
        return body_velocity(y, solver.params, self.coefficients)

    def head_frame_velocity(self, solver: Integrator) -> np.ndarray:
        """Head-frame (U_x, U_y, Ω) of the current RD state, (3,)."""
        return np.asarray(self.velocity(solver, solver.y), float)

    def advance(self, solver: Integrator, t: float) -> None:
        if self.cache is None or self.cache[0] != solver.t:
            self.cache = (solver.t, self.velocity(solver, solver.y))
        while solver.t < t - 1e-12:
            t_prev, before = self.cache
            y, _ = solver.advance(min(t, t_prev + self.dt))
            after = self.velocity(solver, y)
            pose_step(self.lab_pose, before, after, solver.t - t_prev)
            self.cache = (solver.t, after)

    def set_params(self, params: SwimmerParams) -> None:
        self.coefficients = body_vector(params)
        self.cache = None     # the velocity of the current shape changes with Sp

    def to_lab(self, fields: dict[str, np.ndarray], poses: np.ndarray) -> dict[str, np.ndarray]:
        return rigid_to_lab(fields, poses)

    def place(self, state, rate, pose, to):
        """The head-frame beat is unchanged; only the pose moves."""
        return state.copy(), rate.copy(), np.array(to, dtype=float)

    def save(self) -> tuple[float, np.ndarray] | None:
        return None if self.cache is None else (self.cache[0], self.cache[1].copy())

    def load(self, pose: np.ndarray, saved: tuple[float, np.ndarray] | None) -> None:
        self.lab_pose[:] = pose
        self.cache = None if saved is None else (saved[0], saved[1].copy())

    def batch_row(self, t: float) -> BodyRow:
        state = np.zeros(BODY_STATE)
        state[B_T] = t
        if self.cache is not None and self.cache[0] == t:
            state[1:4] = self.cache[1]
            state[B_VALID] = 1.0
        return BodyRow(self.coefficients, self.lab_pose.copy(), state, self.dt)

    def take_batch_row(self, row: BodyRow) -> None:
        self.lab_pose[:] = row.pose
        self.cache = (float(row.state[B_T]), row.state[1:4].copy())
