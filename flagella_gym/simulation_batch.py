"""Advance many :class:`~flagella_gym.simulation.Simulation` objects in one compiled call.

Used by the batched vector environment.  Simulations on the compiled BDF integrator are
grouped by model and size, their integrator arrays stacked, advanced together by
:func:`flagella_gym.numerics.batch_kernel.advance_stack` (threads over swimmers) and written
back.  A swimmer whose step size collapses (the rare case the BDF hands to IDA) finishes its
interval through its own :meth:`Simulation.advance`, exactly as it would have alone; so every
swimmer ends where a lone ``Simulation.advance`` would have taken it, bit for bit.
"""

from __future__ import annotations

import time as _time
from collections import defaultdict
from typing import Sequence

import numpy as np

from .numerics import bdf_kernel as kernel
from .numerics.batch_kernel import B_T, B_VALID, advance_stack
from .numerics.bdf import BDFSolver
from .numerics.solver import SolverFailure
from .physics.decoupled import body_vector
from .physics.residuals import model_number

__all__ = ["advance_all"]

_STACKED = ("D", "fy", "fyp", "lu", "piv", "sc", "cnt")


def _sub_steps(t_from: float, t_to: float, dt: float) -> int:
    """Number of decoupled body sub-steps Simulation.advance takes from t_from to t_to."""
    count = 0
    while t_from < t_to - 1e-12:
        t_from = min(t_to, t_from + dt)
        count += 1
    return count


def _advance_group(sims: list, t_out: np.ndarray) -> list[str]:
    """One stack of same-model, same-size BDF simulations; returns failure reasons."""
    solvers: list[BDFSolver] = [sim._solver for sim in sims]
    first = solvers[0]
    k, n = len(sims), first._y.size
    decoupled = np.array([sim.model == "decoupled" for sim in sims])
    stack = {name: np.stack([s.arrays[name] for s in solvers]) for name in _STACKED}
    params = np.stack([s.params for s in solvers])
    atol = np.stack([s.atol for s in solvers])
    rtol = np.array([s.rtol for s in solvers])
    y_now = np.stack([s._y for s in solvers])
    yp_now = np.stack([s._yp for s in solvers])
    y_out, yp_out = np.empty((k, n)), np.empty((k, n))
    pose = np.stack([sim._pose for sim in sims])
    body = np.zeros((k, 5))
    body_state = np.zeros((k, 5))
    for i, sim in enumerate(sims):
        body_state[i, B_T] = solvers[i].t
        if decoupled[i]:
            body[i] = body_vector(sim.params)
            cache = sim._body_cache
            if cache is not None and cache[0] == solvers[i].t:
                body_state[i, 1:4] = cache[1]
                body_state[i, B_VALID] = 1.0
    bands = np.array([first.lband, first.uband, *first.yp_band], dtype=np.int64)
    start = _time.perf_counter()
    status = advance_stack(first._model, decoupled, params, body, stack["D"], stack["fy"],
                           stack["fyp"], stack["lu"], stack["piv"], stack["sc"], stack["cnt"],
                           atol, rtol, first.algebraic, first.nonnegative, bands,
                           first.max_steps, y_now, yp_now, y_out, yp_out, pose, body_state,
                           t_out, sims[0].body_dt)
    wall = (_time.perf_counter() - start) / k
    reasons = []
    for i, (sim, solver) in enumerate(zip(sims, solvers)):
        for name in _STACKED:
            solver.arrays[name][...] = stack[name][i]
        solver.stats.wall_time_s += wall
        reached = body_state[i, B_T] if decoupled[i] else (t_out[i] if status[i] == 0
                                                             else solver.t)
        if decoupled[i]:
            solver.stats.outputs += _sub_steps(solver.t, reached, sim.body_dt)
            solver._y[:], solver._yp[:] = y_now[i], yp_now[i]
            sim._pose[:] = pose[i]
            sim._body_cache = (float(reached), body_state[i, 1:4].copy())
        elif status[i] == kernel.OK:
            solver._y[:], solver._yp[:] = y_out[i], yp_out[i]
            solver.stats.outputs += 1
        solver.t = float(reached)
        reasons.append("")
        if status[i] != kernel.OK:
            # Finish as a lone swimmer would: its next kernel call is the one that failed.
            solver.pending_status = int(status[i])
            try:
                sim.advance(float(t_out[i]))
            except (SolverFailure, RuntimeError) as exc:
                reasons[i] = str(exc)
    return reasons


def advance_all(sims: Sequence, t_out: Sequence[float]) -> list[str]:
    """Advance ``sims[i]`` to ``t_out[i]``; returns a failure reason per simulation ('' if it
    got there).  Simulations not on the BDF integrator, or inside an IDA hand-over window,
    are advanced one by one."""
    reasons = [""] * len(sims)
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, sim in enumerate(sims):
        solver = sim._solver
        if isinstance(solver, BDFSolver) and not solver.in_ida_window:
            groups[(model_number(solver.residual), solver._y.size)].append(i)
        else:
            try:
                sim.advance(float(t_out[i]))
            except (SolverFailure, RuntimeError) as exc:
                reasons[i] = str(exc)
    for members in groups.values():
        times = np.array([float(t_out[i]) for i in members])
        for i, reason in zip(members, _advance_group([sims[i] for i in members], times)):
            reasons[i] = reason
    return reasons
