"""Many BDF solvers advanced in one compiled call, spread over cores (numba ``prange``).

Each swimmer keeps its own adaptive step, order and Jacobian; batching removes the Python
round trip per swimmer and per decoupled sub-step, and runs the swimmers on all cores.  A
:class:`~.bdf_stack.BDFStack` holds the solvers' :class:`~.bdf_state.BDFState` and
:class:`~.bdf_state.BDFConfig` with a leading swimmer axis (all swimmers of one stack share the
model and the number of unknowns), a :class:`BodyStack` their bodies; inside the parallel loop
each swimmer's own BDFState, BDFConfig and :class:`SwimmerRow` are gathered from them and
advanced as a lone solver's would be.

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

__all__ = ["advance_stack", "BodyStack", "SwimmerRow", "B_T", "B_VALID", "B_STEPS",
           "BODY_STATE"]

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


class SwimmerRow(NamedTuple):
    """One swimmer's rows of a :class:`~.bdf_stack.BDFStack`'s outputs and of a
    :class:`BodyStack`: its current output ``y_now``, ``yp_now`` (n,), the output buffers
    ``y_out``, ``yp_out`` (n,), and its body's drag ``coefficients`` (5,), ``pose`` (3,) and
    velocity cache ``body`` (BODY_STATE,)."""

    y_now: np.ndarray
    yp_now: np.ndarray
    y_out: np.ndarray
    yp_out: np.ndarray
    coefficients: np.ndarray
    pose: np.ndarray
    body: np.ndarray


@numba.njit(cache=True)
def _advance_rigid(cfg, st, row, t_out, body_dt):
    """Sub-steps of ``body_dt`` to ``t_out``: BDF for the beat, trapezoid rule for the pose.

    After each completed sub-step (``row.y_now``, ``row.yp_now``), ``row.pose`` and
    ``row.body`` describe the swimmer at ``row.body[B_T]``; on a failure they stay at the last
    completed sub-step.
    """
    body, pose = row.body, row.pose
    if body[B_VALID] == 0.0:
        body[1:4] = body_velocity(row.y_now, cfg.params, row.coefficients)
        body[B_VALID] = 1.0
    while body[B_T] < t_out - 1e-12:
        t_prev = body[B_T]
        t_next = min(t_out, t_prev + body_dt)
        status = kernel.advance(cfg, st, t_next, row.y_out, row.yp_out)
        if status != kernel.OK:
            return status
        after = body_velocity(row.y_out, cfg.params, row.coefficients)
        pose_step(pose, body[1:4], after, t_next - t_prev)
        body[1:4] = after
        body[B_T] = t_next
        body[B_STEPS] += 1.0
        row.y_now[:] = row.y_out
        row.yp_now[:] = row.yp_out
    return kernel.OK


@numba.njit(cache=True)
def _advance_one(cfg, st, row, rigid, t_out, body_dt):
    """One swimmer (its :class:`BDFConfig`, :class:`BDFState` and :class:`SwimmerRow`) to
    ``t_out``: in sub-steps with its pose if its body is ``rigid``, else straight to t_out
    (the state there into ``row.y_out``, ``row.yp_out``).  Returns its status."""
    if rigid:
        return _advance_rigid(cfg, st, row, t_out, body_dt)
    return kernel.advance(cfg, st, t_out, row.y_out, row.yp_out)


@numba.njit(cache=True)
def _put_back(i, st, row, sc, cnt, pose, body_state):
    """Write swimmer i's private rows (its scalars and counters in ``st``, pose and velocity
    cache in ``row``) back into the stacks' arrays.

    A call, not assignments in the parallel loop's body: numba's parfor passes drop such
    assignments into arrays taken from a tuple argument (seen with numba 0.68)."""
    sc[i], cnt[i], pose[i], body_state[i] = st.sc, st.cnt, row.pose, row.body


@numba.njit(cache=True, parallel=True)
def advance_stack(stack, bodies, t_out, body_dt):
    """Advance swimmer i of the :class:`~.bdf_stack.BDFStack` ``stack`` (with its row of the
    :class:`BodyStack` ``bodies``) to ``t_out[i]`` (k,); returns the statuses (k,).

    Rigid bodies move in sub-steps of ``body_dt`` and leave their state in ``y_now``; the
    others receive the state at t_out in ``y_out``.
    """
    # A parallel loop's body can use arrays and numbers from outside it, not tuples: take
    # the stacks' arrays out here, and gather each swimmer's NamedTuples inside the loop.
    s, c = stack.state, stack.config
    D, fy, fyp, lu, piv, sc, cnt = s.D, s.fy, s.fyp, s.lu, s.piv, s.sc, s.cnt
    model, params, atol, rtol, max_steps = c.model, c.params, c.atol, c.rtol, c.max_steps
    algebraic, nonneg, lband, uband, plan = c.algebraic, c.nonneg, c.lband, c.uband, c.plan
    stiff_kh = c.stiff_kh
    y_now, yp_now, y_out, yp_out = stack.y_now, stack.yp_now, stack.y_out, stack.yp_out
    rigid, coefficients, pose, body_state = (bodies.rigid, bodies.coefficients, bodies.pose,
                                             bodies.state)
    k = t_out.shape[0]
    status = np.zeros(k, dtype=np.int64)
    for i in numba.prange(k):
        # Private copies of the small per-swimmer rows: the counters change on every residual
        # call, and neighbouring swimmers' rows share cache lines (false sharing).
        st = BDFState(D[i], fy[i], fyp[i], lu[i], piv[i], sc[i].copy(), cnt[i].copy())
        cfg = BDFConfig(model, params[i], atol[i], rtol[i], algebraic, nonneg, lband, uband,
                        plan, max_steps[i], stiff_kh)
        row = SwimmerRow(y_now[i], yp_now[i], y_out[i], yp_out[i], coefficients[i],
                         pose[i].copy(), body_state[i].copy())
        status[i] = _advance_one(cfg, st, row, rigid[i], t_out[i], body_dt)
        _put_back(i, st, row, sc, cnt, pose, body_state)
    return status
