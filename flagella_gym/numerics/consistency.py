"""Consistent initial states for index-1 DAEs: given the differential unknowns, find the
algebraic unknowns and all time derivatives so that F(t, y, y') = 0.

Needed whenever a state is set from outside the integrator (a start from rest, a changed
parameter between chunks -- every env step whose action changed --, a restored snapshot that
lost y').  scikits-odes only offers IDA's own calculation inside ``init_step``, which may not be
called twice, so it is done here: Newton on z = (y'_differential, y_algebraic) with a banded
difference-quotient Jacobian (``lband + uband + 1`` residual calls) and the compiled banded
LU, all in one compiled call.
"""

from __future__ import annotations

import numba
import numpy as np

from ..physics.residuals import model_number, model_residual
from .banded import band_factor, band_solve, pivots
from .solver import ResidualFn

__all__ = ["consistent_state", "InconsistentState"]


class InconsistentState(RuntimeError):
    """Newton did not find a consistent state (the given differential state is unphysical)."""


@numba.njit(cache=True)
def _evaluate(model, p, t, z, y, yp, algebraic, r):
    for i in range(z.size):
        if algebraic[i]:
            y[i] = z[i]
        else:
            yp[i] = z[i]
    model_residual(model, t, y, yp, r, p)


@numba.njit(cache=True)
def _max_abs(r):
    out = 0.0
    for v in r:
        out = max(out, abs(v))
    return out


@numba.njit(cache=True)
def _newton(model, p, t, y, yp, algebraic, lband, uband, tol, max_iter):
    """Newton on z in place of (y, yp); returns (converged, max |F|)."""
    n = y.size
    width = lband + uband + 1
    z = np.where(algebraic, y, yp)
    r = np.empty(n)
    rw = np.empty(n)
    dz = np.empty(n)
    lu = np.zeros((n, 2 * lband + uband + 1))
    piv = pivots(n)
    _evaluate(model, p, t, z, y, yp, algebraic, r)
    scale = 1.0 + _max_abs(r)
    for _ in range(max_iter):
        if _max_abs(r) < tol * scale:
            return True, _max_abs(r)
        # Increment per column: relative to z, and large enough that rounding in the column's
        # own row cannot hide it when that row is huge (a bound fraction's rate n' against a
        # detachment rate e^{100} far from equilibrium).  Only its own row: scaled by the
        # largest row of its band, a shear-rate column got increments of ~1e120 next to a
        # team at the exponent cap (|F| ~ 1e129), and Newton never found the consistent state
        # that exists there (chemoEH at the spans' maxima, docs/wellposedness.md).
        for j in range(n):
            dz[j] = max(1e-7 * max(1.0, abs(z[j])), 1e-8 * abs(r[j]))
        for g in range(width):
            for j in range(g, n, width):
                z[j] += dz[j]
            _evaluate(model, p, t, z, y, yp, algebraic, rw)
            for j in range(g, n, width):
                z[j] -= dz[j]
                for i in range(max(0, j - uband), min(n, j + lband + 1)):
                    lu[j, lband + uband + i - j] = (rw[i] - r[i]) / dz[j]
        if band_factor(lu, lband, uband, piv) != 0:
            return False, _max_abs(r)
        band_solve(lu, lband, uband, piv, r)
        for j in range(n):
            z[j] -= r[j]
        _evaluate(model, p, t, z, y, yp, algebraic, r)
    return _max_abs(r) < tol * scale, _max_abs(r)


def consistent_state(residual: ResidualFn, params: np.ndarray, t: float, y: np.ndarray,
                     yp: np.ndarray, algebraic: np.ndarray, lband: int, uband: int, *,
                     tol: float = 1e-10, max_iter: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Return consistent copies ``(y, yp)``; the differential entries of ``y`` are kept.

    Args:
        residual: one of the package's residuals (``rd.residual``, ``chemoeh.residual``).
        params: parameter vector ``p``.
        t: time.
        y, yp: state and derivative guesses, shape (n,).
        algebraic: boolean mask (n,) of algebraic unknowns.
        lband, uband: half-bandwidths of the Jacobian.
        tol: stop when max |F| < tol·(1 + max |F(initial)|).

    Raises:
        InconsistentState: Newton did not converge in ``max_iter`` iterations.
    """
    y, yp = np.array(y, dtype=float), np.array(yp, dtype=float)
    ok, worst = _newton(model_number(residual), np.asarray(params, dtype=float), float(t), y,
                        yp, np.asarray(algebraic, dtype=np.bool_), int(lband), int(uband),
                        float(tol), int(max_iter))
    if not ok:
        raise InconsistentState(f"no consistent state after {max_iter} Newton iterations "
                                f"(max |F| = {worst:.3g})")
    return y, yp
