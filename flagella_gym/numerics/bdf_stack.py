"""Many :class:`~.bdf.BDFSolver` objects as one stack of arrays, for a batched kernel call.

:func:`gather` stacks the solvers' :class:`~.bdf_state.BDFState` and the per-solver fields of
their :class:`~.bdf_state.BDFConfig` (parameters, tolerances, step limit) along a leading axis;
the rest of the configuration (model, masks, band, column plan) must be the same for all (one
model, one size).  :func:`scatter` writes the advanced rows back through
:meth:`~.bdf.BDFSolver.take_batched`, so nothing outside :mod:`flagella_gym.numerics` touches a
solver's internals.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from .bdf import BDFSolver
from .bdf_kernel import BDFConfig, BDFState

__all__ = ["BDFStack", "gather", "scatter", "stack_key"]


class BDFStack(NamedTuple):
    """k solvers of one model and size n.

    Attributes:
        state: a :class:`BDFState` whose arrays have a leading axis k.
        config: a :class:`BDFConfig` whose per-solver fields have a leading axis k --
            ``params`` (k, n_p), ``atol`` (k, n), ``rtol`` (k,), ``max_steps`` (k,) -- and
            whose other fields (model, masks, band, column plan, ``stiff_kh``) are shared.
        y_now, yp_now (k, n): the solvers' current outputs; y_out, yp_out (k, n): buffers.
    """

    state: BDFState
    config: BDFConfig
    y_now: np.ndarray
    yp_now: np.ndarray
    y_out: np.ndarray
    yp_out: np.ndarray


def stack_key(solver: BDFSolver) -> tuple[int, int]:
    """Solvers with equal keys (model number, unknowns) can share a stack."""
    return solver.config.model, solver.state.D.shape[1]


def gather(solvers: Sequence[BDFSolver]) -> BDFStack:
    """Stack ``solvers`` (same :func:`stack_key`; none inside an IDA window)."""
    k, n = len(solvers), solvers[0].state.D.shape[1]
    state = BDFState(*(np.stack(rows) for rows in zip(*(s.state for s in solvers))))
    configs = [s.config for s in solvers]
    config = configs[0]._replace(
        params=np.stack([c.params for c in configs]), atol=np.stack([c.atol for c in configs]),
        rtol=np.array([c.rtol for c in configs]),
        max_steps=np.array([c.max_steps for c in configs], dtype=np.int64))
    return BDFStack(state, config, np.stack([s.y for s in solvers]),
                    np.stack([s.yp for s in solvers]), np.empty((k, n)), np.empty((k, n)))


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
