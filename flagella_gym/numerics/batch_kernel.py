"""Many BDF solvers advanced in one compiled call, spread over cores (numba ``prange``).

Each swimmer keeps its own adaptive step, order and Jacobian; batching removes the Python
round trip per swimmer and per decoupled sub-step, and runs the swimmers on all cores.  The
arrays of :mod:`.bdf_kernel` are stacked along a leading swimmer axis (all swimmers of one
stack share the model and the number of unknowns).

The decoupled swimmer's pose is integrated here exactly as
:meth:`flagella_gym.simulation.Simulation.advance` does in Python -- sub-steps of ``body_dt``,
trapezoid rule on head-frame velocities from the same compiled functions -- so a batched
swimmer follows the same trajectory bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

from ..physics.decoupled import body_velocity, pose_step
from . import bdf_kernel as kernel

__all__ = ["advance_stack", "B_T", "B_VALID", "B_STEPS", "BODY_STATE"]

# body_state: time of the cached velocity, (U_x, U_y, Ω) there, cache valid (1/0), sub-steps
# completed in this call (each is one output of the swimmer's solver).
B_T, B_VALID, B_STEPS = 0, 4, 5
BODY_STATE = 6


@numba.njit(cache=True)
def _advance_decoupled(model, p, body, D, fy, fyp, lu, piv, sc, cnt, atol, rtol, algebraic,
                       nonneg, bands, plan, max_steps, y_now, yp_now, y_out, yp_out, pose,
                       body_state, t_out, body_dt):
    """Sub-steps of ``body_dt`` to ``t_out``: BDF for the beat, trapezoid rule for the pose.

    After each completed sub-step (y_now, yp_now), ``pose`` and ``body_state`` describe the
    swimmer at ``body_state[B_T]``; on a failure they stay at the last completed sub-step.
    """
    if body_state[B_VALID] == 0.0:
        v = body_velocity(y_now, p, body)
        body_state[1:4] = v
        body_state[B_VALID] = 1.0
    while body_state[B_T] < t_out - 1e-12:
        t_prev = body_state[B_T]
        t_next = min(t_out, t_prev + body_dt)
        status = kernel.advance(model, p, t_next, D, fy, fyp, lu, piv, sc, cnt, atol, rtol,
                                algebraic, nonneg, bands[0], bands[1], plan, max_steps,
                                y_out, yp_out)
        if status != kernel.OK:
            return status
        after = body_velocity(y_out, p, body)
        pose_step(pose, body_state[1:4], after, t_next - t_prev)
        body_state[1:4] = after
        body_state[B_T] = t_next
        body_state[B_STEPS] += 1.0
        y_now[:] = y_out
        yp_now[:] = yp_out
    return kernel.OK


@numba.njit(cache=True, parallel=True)
def advance_stack(model, decoupled, P, body, D, fy, fyp, lu, piv, sc, cnt, atol, rtol,
                  algebraic, nonneg, bands, plan, max_steps, y_now, yp_now, y_out, yp_out,
                  pose, body_state, t_out, body_dt):
    """Advance swimmer i of the stack to ``t_out[i]``; returns the statuses (k,).

    Shapes: P (k, n_params), body (k, 5), D (k, 8, n), fy/fyp (k, n, w), lu (k, n, w'),
    piv (k, 3, n), sc (k, 9), cnt (k, 6), atol/y_now/yp_now/y_out/yp_out (k, n), rtol (k,),
    max_steps (k,),
    pose (k, 3), body_state (k, BODY_STATE), t_out (k,); algebraic, nonneg (n,), bands (2,)
    and the Jacobian plan (2, 4n + 2) shared.
    For the others y_out, yp_out receive the state at t_out.
    """
    k = P.shape[0]
    status = np.zeros(k, dtype=np.int64)
    for i in numba.prange(k):
        # Private copies of the small per-swimmer rows: the counters change on every residual
        # call, and neighbouring swimmers' rows share cache lines (false sharing).
        sc_i, cnt_i = sc[i].copy(), cnt[i].copy()
        pose_i, body_i = pose[i].copy(), body_state[i].copy()
        if decoupled[i]:
            status[i] = _advance_decoupled(model, P[i], body[i], D[i], fy[i], fyp[i], lu[i],
                                           piv[i], sc_i, cnt_i, atol[i], rtol[i], algebraic,
                                           nonneg, bands, plan, max_steps[i], y_now[i],
                                           yp_now[i],
                                           y_out[i], yp_out[i], pose_i, body_i, t_out[i],
                                           body_dt)
        else:
            status[i] = kernel.advance(model, P[i], t_out[i], D[i], fy[i], fyp[i], lu[i],
                                       piv[i], sc_i, cnt_i, atol[i], rtol[i], algebraic,
                                       nonneg, bands[0], bands[1], plan, max_steps[i],
                                       y_out[i], yp_out[i])
        sc[i], cnt[i], pose[i], body_state[i] = sc_i, cnt_i, pose_i, body_i
    return status
