"""The BDF integrator's data: what it carries between steps, what it is told, its scratch.

Three NamedTuples of arrays, which numba passes into cached compiled functions as they are:

* :class:`BDFState` -- the step history (modified divided differences ``D``), the Jacobian
  halves and the LU factors of the Newton matrix, the scalars ``sc`` (a one-row record array of
  dtype :data:`SCALARS`, read by field name: ``s = st.sc[0]; s.h``) and the counters ``cnt``
  (int64, indexed by the ``C_*`` names of :data:`COUNTER_NAMES`);
* :class:`BDFConfig` -- model, parameters, tolerances, masks, band, Jacobian column plan;
* :class:`BDFWork` -- scratch for one :func:`~.bdf_kernel.advance` call (:func:`new_work`):
  the stepping loop allocates nothing, because allocations contend between the threads of a
  batched call (:mod:`.batch_kernel`).

A Python object (:class:`~.bdf.BDFSolver`) owns a state and a configuration; a stack of them
(:mod:`.bdf_stack`) has the same fields with a leading swimmer axis.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .banded import pivots

__all__ = ["BDFState", "BDFConfig", "BDFWork", "SCALARS", "MAX_ORDER", "new_state", "new_work",
           "S_T", "S_H", "S_ORDER", "S_NEQ", "S_LU_C", "S_JAC", "S_START", "S_SS", "S_C_LAST",
           "N_SCALARS", "COUNTER_NAMES", "C_STEPS", "C_RES", "C_JAC", "C_LU", "C_ERR",
           "C_NEWTON", "OK", "TOO_MANY_STEPS", "STEP_TOO_SMALL", "NON_FINITE",
           "STATUS_MESSAGES"]

#: Highest BDF order.
MAX_ORDER = 5

#: The integrator's scalars, one record per solver (``BDFState.sc`` has shape (1,)).
SCALARS = np.dtype([
    ("t", np.float64),              # internal time: that of the last accepted step, τ
    ("h", np.float64),              # step size of the next step, τ
    ("c_lu", np.float64),           # c = h/α_k the factored Newton matrix was built for (0: none)
    ("newton_ss", np.float64),      # Newton's remembered ρ/(1 − ρ) (ρ: contraction rate)
    ("c_last", np.float64),         # c of the last Newton solve
    ("order", np.int64),            # BDF order k (1 … MAX_ORDER) of the next step
    ("n_equal_steps", np.int64),    # steps accepted at this step size and order
    ("n_detached_fails", np.int64), # detached retries failing the error test since a clean step
    ("jac_valid", np.bool_),        # the Jacobian halves fy, fyp may be used
    ("start", np.bool_),            # the first step size is still to choose (after a restart)
], align=True)

#: Field names of :data:`SCALARS` (``state.sc[0][S_T]`` from Python).
S_T, S_H, S_ORDER, S_NEQ, S_LU_C, S_JAC, S_START, S_SS, S_C_LAST = (
    "t", "h", "order", "n_equal_steps", "c_lu", "jac_valid", "start", "newton_ss", "c_last")
N_SCALARS = len(SCALARS.names)

COUNTER_NAMES = ("steps", "residual_evals", "jacobian_evals", "lu_factorizations",
                 "error_test_fails", "newton_conv_fails")
#: Indices into ``BDFState.cnt`` (the counters stay an array: statistics zip it with the names).
C_STEPS, C_RES, C_JAC, C_LU, C_ERR, C_NEWTON = range(len(COUNTER_NAMES))

#: Statuses of :func:`~.bdf_kernel.advance` and of one step.
OK, TOO_MANY_STEPS, STEP_TOO_SMALL, NON_FINITE = 0, 1, 2, 3
STATUS_MESSAGES = {TOO_MANY_STEPS: "too many steps before the output time",
                   STEP_TOO_SMALL: "step size fell below the time resolution",
                   NON_FINITE: "non-finite state"}


class BDFState(NamedTuple):
    """Everything the integrator carries from step to step (n unknowns, band (l, u)).

    Attributes:
        D: modified divided differences (MAX_ORDER + 3, n); D[0] = y, D[1] = h y'.
        fy, fyp: ∂F/∂y and ∂F/∂y' in band storage (n, l + u + 1), by column:
            ``fy[j, u + i − j] = ∂F_i/∂y_j``.
        lu: LU factors of the Newton matrix (n, 2l + u + 1); piv: pivot record (3, n).
        sc: the scalars, a record array (1,) of dtype :data:`SCALARS`.
        cnt: counters (len(COUNTER_NAMES),) int64, indices C_*.
    """

    D: np.ndarray
    fy: np.ndarray
    fyp: np.ndarray
    lu: np.ndarray
    piv: np.ndarray
    sc: np.ndarray
    cnt: np.ndarray

    def copy(self) -> "BDFState":
        return BDFState(*(a.copy() for a in self))

    def assign(self, other: "BDFState") -> None:
        """Overwrite these arrays with ``other``'s values."""
        for mine, theirs in zip(self, other):
            mine[...] = theirs


class BDFConfig(NamedTuple):
    """What the integrator is told (n unknowns).

    Attributes:
        model: model number (:mod:`flagella_gym.physics.residuals`); params: its parameters.
        atol (n,), rtol: tolerances.
        algebraic (n,): the algebraic unknowns (left out of the error test, as IDA's
            ``suppressalg``); nonneg (n,): the unknowns kept ≥ 0.
        lband, uband: half-bandwidths of the Jacobian.
        plan: the Jacobian's column groups (:func:`~.sparsity.jacobian_plan`).
        max_steps: steps allowed per output.
        stiff_kh: the stiff-decay threshold on K·h (0: off; see :func:`.bdf_kernel._step`).
    """

    model: int
    params: np.ndarray
    atol: np.ndarray
    rtol: float
    algebraic: np.ndarray
    nonneg: np.ndarray
    lband: int
    uband: int
    plan: np.ndarray
    max_steps: int
    stiff_kh: float


class BDFWork(NamedTuple):
    """Scratch of one :func:`~.bdf_kernel.advance` call (:func:`new_work`), and the error
    test's mask.  All vectors (n,).

    Attributes:
        y_pred: the predictor y⁽⁰⁾ = Σ_{j ≤ k} D[j].
        psi: ψ = Σ_{1 ≤ j ≤ k} γ_j D[j] / α_k (the history part of h y').
        scale: the error weights atol + rtol |y| (at the prediction, then at the corrected y).
        y, yp, d: Newton's iterate y = y⁽⁰⁾ + d and y' = (d + ψ)/c.
        r, dy: a residual and a Newton correction.
        jac_scratch: (4, n) for difference-quotient Jacobians.
        rates: relaxation rates (the stiff-decay mask's, and the detached guess's scratch).
        guess: Newton's start for a detached retry.
        rates_last: relaxation rates at the last accepted state, evaluated at most once per
            step (``rates_last[0]`` NaN: not yet).
        stepmask: the error test's mask in a step with stiff unknowns (bool).
        errmask: the differential unknowns (bool); n_err: how many.
        small: (4, MAX_ORDER + 1, MAX_ORDER + 1) for the step-size change of ``D``.
    """

    y_pred: np.ndarray
    psi: np.ndarray
    scale: np.ndarray
    y: np.ndarray
    yp: np.ndarray
    d: np.ndarray
    r: np.ndarray
    dy: np.ndarray
    jac_scratch: np.ndarray
    rates: np.ndarray
    guess: np.ndarray
    rates_last: np.ndarray
    stepmask: np.ndarray
    errmask: np.ndarray
    n_err: int
    small: np.ndarray


def new_state(n: int, lband: int, uband: int) -> BDFState:
    """Zeroed integrator state for n unknowns (see :class:`BDFState`)."""
    width = lband + uband + 1
    return BDFState(np.zeros((MAX_ORDER + 3, n)), np.zeros((n, width)), np.zeros((n, width)),
                    np.zeros((n, 2 * lband + uband + 1)), pivots(n), np.zeros(1, SCALARS),
                    np.zeros(len(COUNTER_NAMES), dtype=np.int64))


@numba.njit(cache=True)
def new_work(algebraic: np.ndarray) -> BDFWork:
    """Scratch for one advance of a system whose algebraic unknowns are ``algebraic`` (n,).
    The vectors are rows of one (15, n) block."""
    n = algebraic.size
    errmask = np.empty(n, dtype=np.bool_)
    n_err = 0
    for i in range(n):
        errmask[i] = not algebraic[i]
        n_err += errmask[i]
    block = np.empty((15, n))
    stepmask = np.empty(n, dtype=np.bool_)
    small = np.empty((4, MAX_ORDER + 1, MAX_ORDER + 1))
    return BDFWork(block[0], block[1], block[2], block[3], block[4], block[5], block[6],
                   block[7], block[8:12], block[12], block[13], block[14], stepmask, errmask,
                   n_err, small)
