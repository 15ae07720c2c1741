"""Many :class:`~.bdf.BDFSolver` objects as one stack of arrays, for a batched kernel call.

:func:`gather` stacks the solvers' :class:`~.bdf_kernel.BDFState` and per-solver
configuration (parameters, tolerances, step limit) along a leading axis; the rest of the
configuration (model, masks, band, column plan) must be the same for all (one model, one
size).  :func:`scatter` writes the advanced rows back through
:meth:`~.bdf.BDFSolver.take_batched`, so nothing outside :mod:`flagella_gym.numerics` touches a
solver's internals.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from .bdf import BDFSolver
from .bdf_kernel import BDFState

__all__ = ["BDFStack", "gather", "scatter", "stack_key"]


class BDFStack(NamedTuple):
    """k solvers of one model and size n.

    Attributes:
        state: a :class:`BDFState` whose arrays have a leading axis k.
        params (k, n_p), atol (k, n), rtol (k,), max_steps (k,): per-solver configuration.
        model, algebraic (n,), nonneg (n,), bands (2,), plan, stiff_kh: shared configuration.
        y_now, yp_now (k, n): the solvers' current outputs; y_out, yp_out (k, n): buffers.
    """

    state: BDFState
    params: np.ndarray
    atol: np.ndarray
    rtol: np.ndarray
    max_steps: np.ndarray
    model: int
    algebraic: np.ndarray
    nonneg: np.ndarray
    bands: np.ndarray
    plan: np.ndarray
    y_now: np.ndarray
    yp_now: np.ndarray
    y_out: np.ndarray
    yp_out: np.ndarray
    stiff_kh: float


def stack_key(solver: BDFSolver) -> tuple[int, int]:
    """Solvers with equal keys (model number, unknowns) can share a stack."""
    return solver.config.model, solver.state.D.shape[1]


def gather(solvers: Sequence[BDFSolver]) -> BDFStack:
    """Stack ``solvers`` (same :func:`stack_key`; none inside an IDA window)."""
    first = solvers[0].config
    k, n = len(solvers), solvers[0].state.D.shape[1]
    state = BDFState(*(np.stack(rows) for rows in zip(*(s.state for s in solvers))))
    configs = [s.config for s in solvers]
    return BDFStack(state, np.stack([c.params for c in configs]),
                    np.stack([c.atol for c in configs]), np.array([c.rtol for c in configs]),
                    np.array([c.max_steps for c in configs], dtype=np.int64), first.model,
                    first.algebraic, first.nonneg,
                    np.array([first.lband, first.uband], dtype=np.int64), first.plan,
                    np.stack([s.y for s in solvers]), np.stack([s.yp for s in solvers]),
                    np.empty((k, n)), np.empty((k, n)), first.stiff_kh)


def scatter(stack: BDFStack, solvers: Sequence[BDFSolver], reached: np.ndarray,
            from_out: np.ndarray, outputs: np.ndarray, status: np.ndarray,
            wall: float) -> None:
    """Hand row i back to ``solvers[i]``: its state, and as its output the state at
    ``reached[i]`` -- from ``y_out`` where ``from_out[i]``, else from ``y_now`` --,
    ``outputs[i]`` outputs done, a failed kernel ``status[i]`` left for its next advance, and a
    share ``wall`` of the call's wall time."""
    for i, solver in enumerate(solvers):
        y, yp = ((stack.y_out[i], stack.yp_out[i]) if from_out[i]
                 else (stack.y_now[i], stack.yp_now[i]))
        row = BDFState(*(a[i] for a in stack.state))
        solver.take_batched(row, float(reached[i]), y, yp, int(outputs[i]), int(status[i]),
                            wall)
