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
from .numerics.batch_kernel import B_STEPS, B_T, B_VALID, BODY_STATE, advance_stack
from .numerics.bdf import BDFSolver
from .physics.residuals import model_number

__all__ = ["advance_all"]

_STACKED = ("D", "fy", "fyp", "lu", "piv", "sc", "cnt")


def _gather(sims: list) -> dict[str, np.ndarray]:
    """Stack the integrator arrays, states, poses and body caches of ``sims``."""
    solvers: list[BDFSolver] = [sim._solver for sim in sims]
    k, n = len(sims), solvers[0]._y.size
    g = {name: np.stack([s.arrays[name] for s in solvers]) for name in _STACKED}
    g["decoupled"] = np.array([sim.model == "decoupled" for sim in sims])
    g["params"] = np.stack([s.params for s in solvers])
    g["atol"] = np.stack([s.atol for s in solvers])
    g["rtol"] = np.array([s.rtol for s in solvers])
    g["max_steps"] = np.array([s.max_steps for s in solvers], dtype=np.int64)
    g["y_now"] = np.stack([s._y for s in solvers])
    g["yp_now"] = np.stack([s._yp for s in solvers])
    g["y_out"], g["yp_out"] = np.empty((k, n)), np.empty((k, n))
    g["pose"] = np.stack([sim._pose for sim in sims])
    g["body"], g["body_state"] = np.zeros((k, 5)), np.zeros((k, BODY_STATE))
    for i, (sim, solver) in enumerate(zip(sims, solvers)):
        g["body_state"][i, B_T] = solver.t
        if sim.model == "decoupled":
            g["body"][i] = sim._body
            cache = sim._body_cache
            if cache is not None and cache[0] == solver.t:
                g["body_state"][i, 1:4] = cache[1]
                g["body_state"][i, B_VALID] = 1.0
    return g


def _scatter(sims: list, g: dict[str, np.ndarray], status: np.ndarray,
             t_out: np.ndarray, wall: float) -> list[str]:
    """Write the stack back; a swimmer whose kernel call failed finishes its interval through
    its own Simulation.advance, whose next kernel call is the one that failed."""
    reasons = []
    for i, sim in enumerate(sims):
        solver: BDFSolver = sim._solver
        for name in _STACKED:
            solver.arrays[name][...] = g[name][i]
        solver.stats.wall_time_s += wall
        if g["decoupled"][i]:
            reached = float(g["body_state"][i, B_T])
            solver.stats.outputs += int(g["body_state"][i, B_STEPS])
            solver._y[:], solver._yp[:] = g["y_now"][i], g["yp_now"][i]
            sim._pose[:] = g["pose"][i]
            sim._body_cache = (reached, g["body_state"][i, 1:4].copy())
        elif status[i] == kernel.OK:
            reached = float(t_out[i])
            solver._y[:], solver._yp[:] = g["y_out"][i], g["yp_out"][i]
            solver.stats.outputs += 1
        else:
            reached = solver.t
        solver.t = reached
        reasons.append("")
        if status[i] != kernel.OK:
            solver.pending_status = int(status[i])
            reasons[i] = sim.try_advance(float(t_out[i]))
    return reasons


def _advance_group(sims: list, t_out: np.ndarray) -> list[str]:
    """One stack of same-model, same-size BDF simulations; returns failure reasons."""
    first: BDFSolver = sims[0]._solver
    g = _gather(sims)
    bands = np.array([first.lband, first.uband], dtype=np.int64)
    start = _time.perf_counter()
    status = advance_stack(first._model, g["decoupled"], g["params"], g["body"], g["D"],
                           g["fy"], g["fyp"], g["lu"], g["piv"], g["sc"], g["cnt"], g["atol"],
                           g["rtol"], first.algebraic, first.nonnegative, bands, first.plan,
                           g["max_steps"], g["y_now"], g["yp_now"], g["y_out"], g["yp_out"],
                           g["pose"], g["body_state"], t_out, sims[0].body_dt)
    wall = (_time.perf_counter() - start) / len(sims)
    return _scatter(sims, g, status, t_out, wall)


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
            reasons[i] = sim.try_advance(float(t_out[i]))
    for members in groups.values():
        times = np.array([float(t_out[i]) for i in members])
        for i, reason in zip(members, _advance_group([sims[i] for i in members], times)):
            reasons[i] = reason
    return reasons
