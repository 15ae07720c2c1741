"""Advance many :class:`~flagella_gym.simulation.Simulation` objects in one compiled call.

Used by the batched vector environment.  Simulations on the compiled BDF integrator are
grouped by model and size (:func:`~flagella_gym.numerics.bdf_stack.stack_key`), their
integrator states stacked (:mod:`flagella_gym.numerics.bdf_stack`) beside their bodies' rows
(:meth:`~flagella_gym.models.protocol.Body.batch_row`), advanced together by
:func:`flagella_gym.numerics.batch_kernel.advance_stack` (threads over swimmers) and handed
back.  A swimmer whose step size collapses (the rare case the BDF hands to IDA) finishes its
interval through its own :meth:`Simulation.advance`, exactly as it would have alone; so every
swimmer ends where a lone ``Simulation.advance`` would have taken it, bit for bit.
"""

from __future__ import annotations

import time as _time
from collections import defaultdict
from typing import Sequence

import numpy as np

from ..models import BodyRow
from ..numerics import bdf_kernel as kernel
from ..numerics import bdf_stack
from ..numerics.batch_kernel import B_STEPS, B_T, BODY_STATE, BodyStack, advance_stack
from ..numerics.bdf import BDFSolver

__all__ = ["advance_all"]


def _body_stack(rows: list[BodyRow | None]) -> tuple[BodyStack, float]:
    """The bodies' rows as one :class:`BodyStack` and the rigid bodies' common sub-step."""
    k = len(rows)
    stack = BodyStack(np.array([r is not None for r in rows]), np.zeros((k, 5)),
                      np.zeros((k, 3)), np.zeros((k, BODY_STATE)))
    steps = {r.dt for r in rows if r is not None}
    if len(steps) > 1:
        raise ValueError(f"rigid bodies of one batch must share their sub-step, got {steps}")
    for i, r in enumerate(rows):
        if r is not None:
            stack.coefficients[i], stack.pose[i], stack.state[i] = r.coefficients, r.pose, r.state
    return stack, steps.pop() if steps else 0.0


def _advance_group(sims: list, t_out: np.ndarray) -> list[str]:
    """One stack of same-model, same-size BDF simulations; returns failure reasons."""
    solvers = [sim.solver for sim in sims]
    stack = bdf_stack.gather(solvers)
    rows = [sim.body.batch_row(sim.t) for sim in sims]
    bodies, body_dt = _body_stack(rows)
    start = _time.perf_counter()
    status = advance_stack(stack, bodies, t_out, body_dt)
    wall = (_time.perf_counter() - start) / len(sims)
    ok = status == kernel.OK
    rigid = bodies.rigid
    # a rigid body reports its last completed sub-step; the others t_out, or no progress
    reached = np.where(rigid, bodies.state[:, B_T], np.where(ok, t_out, [s.t for s in sims]))
    outputs = np.where(rigid, bodies.state[:, B_STEPS], ok).astype(int)
    bdf_stack.scatter(stack, solvers, reached, ok & ~rigid, outputs,
                      np.where(ok, 0, status), wall)
    reasons = []
    for i, sim in enumerate(sims):
        if rigid[i]:
            sim.body.take_batch_row(BodyRow(bodies.coefficients[i], bodies.pose[i],
                                            bodies.state[i], rows[i].dt))
        if ok[i]:
            sim.forget_switch()
            reasons.append("")
        else:   # finishes as alone: a failure right after a switch is retried ramped there
            reasons.append(sim.try_advance(float(t_out[i])))
    return reasons


def advance_all(sims: Sequence, t_out: Sequence[float]) -> list[str]:
    """Advance ``sims[i]`` to ``t_out[i]``; returns a failure reason per simulation ('' if it
    got there).  Simulations not on the BDF integrator, inside an IDA hand-over window, or any
    other swimmer with a ``try_advance`` (an env's phase rung) are advanced one by one."""
    reasons = [""] * len(sims)
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, sim in enumerate(sims):
        solver = getattr(sim, "solver", None)   # swimmers without one advance on their own
        if isinstance(solver, BDFSolver) and not solver.in_ida_window:
            groups[bdf_stack.stack_key(solver)].append(i)
        else:
            reasons[i] = sim.try_advance(float(t_out[i]))
    for members in groups.values():
        times = np.array([float(t_out[i]) for i in members])
        for i, reason in zip(members, _advance_group([sims[i] for i in members], times)):
            reasons[i] = reason
    return reasons
