"""Many BDF solvers advanced in one compiled call, spread over cores (numba ``prange``).

Each swimmer keeps its own adaptive step, order and Jacobian; batching removes the Python
round trip per swimmer and per decoupled sub-step, and runs the swimmers on all cores.  The
arrays of :mod:`.bdf_kernel` are stacked along a leading swimmer axis (all swimmers of one
stack share the model and the number of unknowns).

A rigid body's pose (the decoupled swimmer) is integrated here exactly as
:meth:`flagella_gym.models.bodies.RigidBody.advance` does in Python -- sub-steps of ``body_dt``,
trapezoid rule on head-frame velocities from the same compiled functions -- so a batched
swimmer follows the same trajectory bit for bit.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..physics.rigid_body import body_velocity, pose_step
from . import bdf_kernel as kernel
from .bdf_kernel import BDFConfig, BDFState

__all__ = ["advance_stack", "BodyStack", "B_T", "B_VALID", "B_STEPS", "BODY_STATE"]

# body state: time of the cached velocity, (U_x, U_y, Ω) there, cache valid (1/0), sub-steps
# completed in this call (each is one output of the swimmer's solver).
B_T, B_VALID, B_STEPS = 0, 4, 5
BODY_STATE = 6


class BodyStack(NamedTuple):
    """The bodies of a stack of k swimmers: ``rigid`` (k,) marks the rigid bodies the kernel
    moves (the others ride on their integrator); their drag coefficients (k, 5), lab poses
    (k, 3) and velocity caches (k, BODY_STATE) -- see
    :class:`flagella_gym.models.bodies.RigidBody`."""

    rigid: np.ndarray
    coefficients: np.ndarray
    pose: np.ndarray
    state: np.ndarray


@numba.njit(cache=True)
def _advance_rigid(cfg, st, coefficients, y_now, yp_now, y_out, yp_out, pose, body, t_out,
                   body_dt):
    """Sub-steps of ``body_dt`` to ``t_out``: BDF for the beat, trapezoid rule for the pose.

    After each completed sub-step (y_now, yp_now), ``pose`` and ``body`` describe the swimmer
    at ``body[B_T]``; on a failure they stay at the last completed sub-step.
    """
    if body[B_VALID] == 0.0:
        body[1:4] = body_velocity(y_now, cfg.params, coefficients)
        body[B_VALID] = 1.0
    while body[B_T] < t_out - 1e-12:
        t_prev = body[B_T]
        t_next = min(t_out, t_prev + body_dt)
        status = kernel.advance(cfg, st, t_next, y_out, yp_out)
        if status != kernel.OK:
            return status
        after = body_velocity(y_out, cfg.params, coefficients)
        pose_step(pose, body[1:4], after, t_next - t_prev)
        body[1:4] = after
        body[B_T] = t_next
        body[B_STEPS] += 1.0
        y_now[:] = y_out
        yp_now[:] = yp_out
    return kernel.OK


@numba.njit(cache=True)
def _advance_one(i, model, P, atol, rtol, max_steps, algebraic, nonneg, bands, plan, D, fy, fyp,
                 lu, piv, sc, cnt, y_now, yp_now, y_out, yp_out, rigid, coefficients, pose,
                 body_state, t_out, body_dt, stiff_kh):
    """Swimmer i of the stack (the arrays of a BDFStack and a BodyStack) to ``t_out``;
    returns its status."""
    # Private copies of the small per-swimmer rows: the counters change on every residual
    # call, and neighbouring swimmers' rows share cache lines (false sharing).
    sc_i, cnt_i = sc[i].copy(), cnt[i].copy()
    pose_i, body_i = pose[i].copy(), body_state[i].copy()
    cfg = BDFConfig(model, P[i], atol[i], rtol[i], algebraic, nonneg, bands[0], bands[1], plan,
                    max_steps[i], stiff_kh)
    st = BDFState(D[i], fy[i], fyp[i], lu[i], piv[i], sc_i, cnt_i)
    if rigid[i]:
        status = _advance_rigid(cfg, st, coefficients[i], y_now[i], yp_now[i], y_out[i],
                                yp_out[i], pose_i, body_i, t_out, body_dt)
    else:
        status = kernel.advance(cfg, st, t_out, y_out[i], yp_out[i])
    sc[i], cnt[i], pose[i], body_state[i] = sc_i, cnt_i, pose_i, body_i
    return status


@numba.njit(cache=True, parallel=True)
def advance_stack(stack, bodies, t_out, body_dt):
    """Advance swimmer i of the :class:`~.bdf_stack.BDFStack` ``stack`` (with its row of the
    :class:`BodyStack` ``bodies``) to ``t_out[i]`` (k,); returns the statuses (k,).

    Rigid bodies move in sub-steps of ``body_dt`` and leave their state in ``y_now``; the
    others receive the state at t_out in ``y_out``.
    """
    # numba's parallel loops take arrays, not tuples: unpack the stacks' fields first.
    s = stack.state
    D, fy, fyp, lu, piv, sc, cnt = s.D, s.fy, s.fyp, s.lu, s.piv, s.sc, s.cnt
    P, atol, rtol, max_steps = stack.params, stack.atol, stack.rtol, stack.max_steps
    model, algebraic, nonneg, bands, plan = (stack.model, stack.algebraic, stack.nonneg,
                                             stack.bands, stack.plan)
    y_now, yp_now, y_out, yp_out = stack.y_now, stack.yp_now, stack.y_out, stack.yp_out
    stiff_kh = stack.stiff_kh
    rigid, coefficients, pose, body_state = (bodies.rigid, bodies.coefficients, bodies.pose,
                                             bodies.state)
    k = t_out.shape[0]
    status = np.zeros(k, dtype=np.int64)
    for i in numba.prange(k):
        status[i] = _advance_one(i, model, P, atol, rtol, max_steps, algebraic, nonneg, bands,
                                 plan, D, fy, fyp, lu, piv, sc, cnt, y_now, yp_now, y_out,
                                 yp_out, rigid, coefficients, pose, body_state, t_out[i],
                                 body_dt, stiff_kh)
    return status
