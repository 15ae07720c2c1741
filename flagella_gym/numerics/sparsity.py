"""Which rows each unknown reaches, and the column groups of a difference-quotient Jacobian.

A difference-quotient Jacobian perturbs several columns at once when no row sees two of them
(Curtis, Powell & Reid 1974; scipy's ``group_columns`` does the same for ``solve_ivp``).  The
declared half-bandwidths give ``lband + uband + 1`` groups; the rows an unknown actually
reaches are fewer -- a bound fraction reaches its own node only, and y' enters each node's
rows alone -- so a chemoEH Jacobian takes 17 residual calls instead of 34 (RD: 6, not 9).

Each column's rows are summed up as one interval [first, last], found by perturbing every
unknown at random near-uniform states of several sizes, at parameters with every coupling on;
columns whose intervals do not overlap share a group.  The plan is a flat int64 array per Jacobian
(∂F/∂y, ∂F/∂y'), stacked as ``(2, 4 n + 2)``::

    [g, start_0 … start_g, columns (n, grouped), first rows (n), last rows (n), padding]
"""

from __future__ import annotations

import numba
import numpy as np

from ..physics.residuals import model_residual

__all__ = ["row_ranges", "group_columns", "jacobian_plan", "plan_groups"]

#: Random states probed per level; a dependence that vanishes by coincidence at one is seen
#: at another.
_PROBES = 2
#: Sizes of the unknowns at the probed states (see :func:`row_ranges`).
_LEVELS = (1e-6, 1e-4, 1e-2, 0.3)


@numba.njit(cache=True)
def _reached(model: int, p: np.ndarray, y: np.ndarray, yp: np.ndarray, wrt_yp: bool,
             first: np.ndarray, last: np.ndarray) -> None:
    """Widen [first[j], last[j]] to the rows whose residual changes when unknown j (of y, or
    of y' if ``wrt_yp``) is perturbed at (y, y')."""
    n = y.size
    r0 = np.empty(n)
    r = np.empty(n)
    model_residual(model, 0.0, y, yp, r0, p)
    for j in range(n):
        x = yp if wrt_yp else y
        keep = x[j]
        x[j] = keep + 1e-6 * (1.0 + abs(keep))
        model_residual(model, 0.0, y, yp, r, p)
        x[j] = keep
        for i in range(n):
            if r[i] != r0[i]:
                first[j] = min(first[j], i)
                last[j] = max(last[j], i)


def row_ranges(model: int, params: np.ndarray, n: int,
               seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """First and last row reached by each unknown: two int64 arrays (2, n), for ∂F/∂y (row 0)
    and ∂F/∂y' (row 1).  A column that reaches no row gets the empty interval [j, j − 1].

    The union over random near-uniform states at several levels (``_LEVELS``), at
    ``params``: a dependence through a term far below its row's size is lost in rounding
    (a motor rate e^{f*(1 ± ζV)} that underflows where the shear rate V is large -- next to
    γ(0) ≡ 0 at a fine grid, V ~ γ/Δs²), so no single state sees every coupling.
    """
    rng = np.random.default_rng(seed)
    first = np.full((2, n), n, dtype=np.int64)
    last = np.full((2, n), -1, dtype=np.int64)
    r = np.empty(n)
    for level in _LEVELS:
        for _ in range(_PROBES):
            y = level * (1.0 + 0.01 * rng.standard_normal(n))
            yp = level * rng.standard_normal(n)
            model_residual(model, 0.0, y, yp, r, params)
            if not np.all(np.isfinite(r)):
                continue        # an overflowing rate: this state shows nothing reliable
            for half in range(2):
                _reached(model, params, y, yp, half == 1, first[half], last[half])
    if np.all(last < 0):
        raise ValueError("the residual is not finite at any structure probe")
    empty = last < 0
    cols = np.broadcast_to(np.arange(n), (2, n))
    first[empty], last[empty] = cols[empty], cols[empty] - 1
    return first, last


def group_columns(first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Group index (n,) per column, columns in one group reaching disjoint row intervals.

    Greedy by first row, which is optimal for intervals: as few groups as the most intervals
    that share one row.
    """
    n = first.size
    group = np.empty(n, dtype=np.int64)
    ends: list[int] = []            # last row taken so far, per group
    for j in np.argsort(first, kind="stable"):
        for g, end in enumerate(ends):
            if end < first[j]:
                group[j], ends[g] = g, int(last[j])
                break
        else:
            group[j] = len(ends)
            ends.append(int(last[j]))
    return group


def _pack(first: np.ndarray, last: np.ndarray) -> np.ndarray:
    n = first.size
    group = group_columns(first, last)
    count = int(group.max()) + 1 if n else 0
    order = np.argsort(group, kind="stable")
    starts = np.searchsorted(group[order], np.arange(count + 1))
    plan = np.zeros(4 * n + 2, dtype=np.int64)
    plan[0] = count
    plan[1:count + 2] = starts
    plan[n + 2:2 * n + 2] = order
    plan[2 * n + 2:3 * n + 2] = first
    plan[3 * n + 2:4 * n + 2] = last
    return plan


_PLANS: dict[tuple, np.ndarray] = {}


def _plan(model: int, params: np.ndarray, n: int, lband: int, uband: int) -> np.ndarray:
    first, last = row_ranges(model, params, n)
    cols = np.arange(n)
    reached = last >= first
    if np.any(reached & ((cols - first > uband) | (last - cols > lband))):
        raise ValueError(f"model {model} reaches rows outside its declared half-bandwidths "
                         f"({lband}, {uband})")
    plan = np.stack([_pack(first[0], last[0]), _pack(first[1], last[1])])
    plan.setflags(write=False)
    return plan


def jacobian_plan(model: int, params: np.ndarray, n: int, lband: int, uband: int) -> np.ndarray:
    """The column groups of ∂F/∂y and ∂F/∂y' for model ``model`` with n unknowns, as the
    (2, 4n + 2) plan of the module docstring, probed at ``params`` (see :func:`row_ranges`;
    the simulation driver passes a set with every coupling on, so one plan per model and
    size serves every run); cached.  Grouping does not change a single bit of the Jacobian:
    a row is computed alike whatever happens to the unknowns it does not read.
    """
    params = np.asarray(params, dtype=float)
    key = (model, n, lband, uband, params.tobytes())
    if key not in _PLANS:
        _PLANS[key] = _plan(model, params, n, lband, uband)
    return _PLANS[key]


def plan_groups(plan: np.ndarray) -> int:
    """Residual calls a plan's Jacobian takes (groups of ∂F/∂y plus of ∂F/∂y')."""
    return int(plan[0, 0] + plan[1, 0])
