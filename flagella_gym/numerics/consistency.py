"""Consistent initial states for index-1 DAEs: given the differential unknowns, find the
algebraic unknowns and all time derivatives so that F(t, y, y') = 0.

Needed whenever a state is set from outside the integrator (a start from rest, a changed
parameter between chunks, a restored snapshot that lost y').  scikits-odes only offers IDA's
own calculation inside ``init_step``, which may not be called twice, so it is done here: Newton
on z = (y'_differential, y_algebraic) with a banded difference-quotient Jacobian of the same
band as IDA's (``lband + uband + 1`` residual calls per Jacobian) and a banded LU solve.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.linalg import solve_banded

__all__ = ["consistent_state", "InconsistentState"]

ResidualFn = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]


class InconsistentState(RuntimeError):
    """Newton did not find a consistent state (the given differential state is unphysical)."""


def _split(z: np.ndarray, y: np.ndarray, yp: np.ndarray, algebraic: np.ndarray) -> None:
    yp[~algebraic] = z[~algebraic]
    y[algebraic] = z[algebraic]


def consistent_state(residual: ResidualFn, params: np.ndarray, t: float, y: np.ndarray,
                     yp: np.ndarray, algebraic: np.ndarray, lband: int, uband: int, *,
                     tol: float = 1e-10, max_iter: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Return consistent copies ``(y, yp)``; the differential entries of ``y`` are kept.

    Args:
        residual: ``residual(t, y, yp, r, p)`` as used by IDA.
        params: parameter vector ``p``.
        t: time.
        y, yp: state and derivative guesses, shape (n,).
        algebraic: boolean mask (n,) of algebraic unknowns.
        lband, uband: half-bandwidths of the Jacobian.
        tol: stop when max |F| < tol·(1 + max |F(initial)|).
    """
    y, yp = np.array(y, dtype=float), np.array(yp, dtype=float)
    n = y.shape[0]
    z = np.where(algebraic, y, yp)
    f = np.empty(n)
    f_pert = np.empty(n)
    width = lband + uband + 1
    rows = np.arange(n)

    def evaluate(zv: np.ndarray, out: np.ndarray) -> None:
        _split(zv, y, yp, algebraic)
        residual(t, y, yp, out, params)

    evaluate(z, f)
    scale = 1.0 + np.abs(f).max()
    for _ in range(max_iter):
        if np.abs(f).max() < tol * scale:
            _split(z, y, yp, algebraic)
            return y, yp
        ab = np.zeros((width, n))
        # Increment per column: relative to z, and large enough that rounding in huge
        # residual rows (e.g. a detachment rate e^{100} far from equilibrium) cannot hide it.
        f_band = np.abs(f)
        for shift in range(1, max(lband, uband) + 1):
            f_band[:-shift] = np.maximum(f_band[:-shift], np.abs(f[shift:]))
            f_band[shift:] = np.maximum(f_band[shift:], np.abs(f[:-shift]))
        for group in range(width):
            cols = np.arange(group, n, width)
            dz = np.maximum(1e-7 * np.maximum(1.0, np.abs(z[cols])), 1e-8 * f_band[cols])
            zp = z.copy()
            zp[cols] += dz
            evaluate(zp, f_pert)
            delta = f_pert - f
            # Row i belongs to the perturbed column j in its band: |i - j| within the band.
            for j, d in zip(cols, dz):
                lo, hi = max(0, j - uband), min(n, j + lband + 1)
                ab[uband + rows[lo:hi] - j, j] = delta[lo:hi] / d
        z = z - solve_banded((lband, uband), ab, f)
        evaluate(z, f)
    raise InconsistentState(f"no consistent state after {max_iter} Newton iterations "
                            f"(max |F| = {np.abs(f).max():.3g})")
