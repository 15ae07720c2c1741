"""The BDF corrector: Newton's method on the step's implicit equations, and its matrix.

A step to t + h of order k with predictor y⁽⁰⁾ solves for the correction d

    F(t + h, y⁽⁰⁾ + d, (d + ψ)/c) = 0,    c = h/α_k

(ψ: the history part of h y', see :func:`.bdf_kernel._predict`) by Newton with the banded
matrix A = ∂F/∂y + (1/c) ∂F/∂y'.  As IDA:

* convergence test ss·‖Δ‖ ≤ 0.33 in units of the error tolerance, ss = ρ/(1 − ρ) from the
  observed contraction rate ρ, remembered across steps and voided when c changes; ρ > 0.9 or
  a fourth iteration is a failure (:func:`_newton_iterations`);
* a factored matrix is kept while c stays within a factor ~1.6 of the c it was built for, the
  corrections scaled by 2/(1 + c_lu/c) instead (:func:`solve_corrector`);
* the two Jacobian halves are kept apart, so a new c only refactors.  They are difference
  quotients over the column groups of :mod:`.sparsity` (:func:`_difference_jacobian`), or a
  model's exact Jacobian (RD), which is cheap enough to be re-evaluated with every new
  factorisation (:func:`_evaluate_jacobian`).

Arrays: n unknowns, band (l, u); the Jacobian halves in band storage (n, l + u + 1), the LU
factors (n, 2l + u + 1) (see :class:`~.bdf_state.BDFState`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..physics.residuals import model_has_jacobian, model_jacobian, model_residual
from .banded import band_factor, band_solve
from .bdf_state import C_JAC, C_LU, C_RES

__all__ = ["solve_corrector", "NEWTON_MAXITER"]

NEWTON_MAXITER = 4
NEWTON_TOL = 0.33   # IDA's epsNewt, in units of the error tolerance
RATE_MAX = 0.9
#: Keep the factored matrix while c_lu/c stays in this range (IDA's).
LU_RATIO_MIN, LU_RATIO_MAX = 0.6, 1.67
#: Relative increment of a difference quotient (square root of the machine epsilon).
SRUR = math.sqrt(np.finfo(float).eps)


@numba.njit(cache=True)
def _rms_all(x: np.ndarray, scale: np.ndarray) -> float:
    """sqrt(mean of (x/scale)²) over all n entries."""
    acc = 0.0
    for i in range(x.size):
        v = x[i] / scale[i]
        acc += v * v
    return math.sqrt(acc / x.size)


@numba.njit(cache=True)
def _difference_jacobian(model, p, t, y, yp, r0, h, scale, uband, plan, fy, fyp, cnt, scratch):
    """Difference-quotient band Jacobians ∂F/∂y (into fy) and ∂F/∂y' (into fyp) at (t, y, y')
    with F(t, y, y') = ``r0`` (n,), stored by column: ``fy[j, uband + i − j] = ∂F_i/∂y_j``.

    Column j is perturbed by max(√ε·max(|y_j|, |h y'_j|), scale_j) in y, that over h in y';
    columns are perturbed in the groups of ``plan`` (see :mod:`.sparsity`), one residual call
    per group; entries outside a column's rows are never written (they stay zero).
    ``scratch`` (4, n) holds the perturbed y, y', residual and increments; ``cnt`` counts."""
    n = y.size
    yw, ypw, rw, inc = scratch[0], scratch[1], scratch[2], scratch[3]
    yw[:] = y
    ypw[:] = yp
    for j in range(n):
        inc[j] = max(SRUR * max(abs(y[j]), abs(h * yp[j])), scale[j])
    for half in range(2):
        out = fy if half == 0 else fyp
        groups = plan[half]
        starts, cols = groups[1:], groups[n + 2:2 * n + 2]
        first, last = groups[2 * n + 2:3 * n + 2], groups[3 * n + 2:4 * n + 2]
        for g in range(groups[0]):
            for q in range(starts[g], starts[g + 1]):
                j = cols[q]
                if half == 0:
                    yw[j] = y[j] + inc[j]
                else:
                    ypw[j] = yp[j] + inc[j] / h
            model_residual(model, t, yw, ypw, rw, p)
            cnt[C_RES] += 1
            for q in range(starts[g], starts[g + 1]):
                j = cols[q]
                step = inc[j] if half == 0 else inc[j] / h
                for i in range(first[j], last[j] + 1):
                    out[j, uband + i - j] = (rw[i] - r0[i]) / step
                yw[j] = y[j]
                ypw[j] = yp[j]
    cnt[C_JAC] += 1


@numba.njit(cache=True)
def _evaluate_jacobian(cfg, st, w, t_new, y_init, c):
    """∂F/∂y into ``st.fy`` and ∂F/∂y' into ``st.fyp`` at the corrector's start (t_new,
    y_init, y' = (y_init − y⁽⁰⁾ + ψ)/c): the model's exact Jacobian where it has one
    (:func:`~flagella_gym.physics.residuals.model_jacobian`), else difference quotients
    (:func:`_difference_jacobian`, with c as the step of their y' increments).  Overwrites
    ``w.yp``, ``w.r`` and ``w.jac_scratch``."""
    yp, y_pred, psi = w.yp, w.y_pred, w.psi
    for i in range(y_init.size):
        yp[i] = (y_init[i] - y_pred[i] + psi[i]) / c
    if model_jacobian(cfg.model, t_new, y_init, yp, cfg.params, cfg.uband, st.fy, st.fyp):
        st.cnt[C_JAC] += 1
        return
    model_residual(cfg.model, t_new, y_init, yp, w.r, cfg.params)
    st.cnt[C_RES] += 1
    _difference_jacobian(cfg.model, cfg.params, t_new, y_init, yp, w.r, c, w.scale, cfg.uband,
                         cfg.plan, st.fy, st.fyp, st.cnt, w.jac_scratch)


@numba.njit(cache=True)
def _factor(fy, fyp, c, lband, uband, lu, piv, cnt) -> int:
    """LU of the Newton matrix A = ∂F/∂y + ∂F/∂y' / c (band storage) into (lu, piv); returns
    :func:`~.banded.band_factor`'s status (0, or the 1-based column of a zero pivot)."""
    width = lband + uband + 1
    n = fy.shape[0]
    inv_c = 1.0 / c
    for j in range(n):
        for k in range(width):
            lu[j, lband + k] = fy[j, k] + fyp[j, k] * inv_c
    cnt[C_LU] += 1
    return band_factor(lu, lband, uband, piv)


@numba.njit(cache=True)
def _newton_iterations(cfg, st, w, t_new, c, y_init, dy_scale):
    """Corrector iterations with IDA's convergence test; returns (converged, iterations).

    Starts from ``y_init`` (n,) -- the predictor ``w.y_pred``, or a guess for the same BDF
    equations -- with the factored matrix of ``st``; each correction is scaled by
    ``dy_scale`` (2/(1 + c_lu/c) for a matrix built at another c).  Converged when
    ss·‖Δ‖ ≤ NEWTON_TOL (norm in units of the error weights ``w.scale``), with ss = ρ/(1 − ρ)
    from the observed contraction rate ρ (``st.sc`` keeps it across steps); diverged when
    ρ > RATE_MAX, after NEWTON_MAXITER iterations, or on a non-finite residual.  On exit
    w.y = y⁽⁰⁾ + w.d and w.yp = (w.d + ψ)/c.
    """
    s = st.sc[0]
    y_pred, psi, scale, y, yp, d, r, dy = w.y_pred, w.psi, w.scale, w.y, w.yp, w.d, w.r, w.dy
    model, params, lband, uband = cfg.model, cfg.params, cfg.lband, cfg.uband
    lu, piv, cnt = st.lu, st.piv, st.cnt
    n = y.size
    for i in range(n):
        d[i] = y_init[i] - y_pred[i]
    y[:] = y_init
    first_norm = 1.0
    converged = False
    k = 0
    for k in range(NEWTON_MAXITER):
        for i in range(n):
            yp[i] = (d[i] + psi[i]) / c
        model_residual(model, t_new, y, yp, r, params)
        cnt[C_RES] += 1
        finite = True
        for i in range(n):
            if not math.isfinite(r[i]):
                finite = False
                break
        if not finite:
            break
        for i in range(n):
            dy[i] = -r[i]
        band_solve(lu, lband, uband, piv, dy)
        for i in range(n):
            dy[i] *= dy_scale
            y[i] += dy[i]
            d[i] += dy[i]
        dy_norm = _rms_all(dy, scale)
        if k == 0:
            first_norm = dy_norm
            if dy_norm <= 1e-4 * NEWTON_TOL:
                converged = True
                break
        else:
            rate = (dy_norm / first_norm) ** (1.0 / k)
            if rate > RATE_MAX:
                break
            s.newton_ss = rate / (1.0 - rate)
        if s.newton_ss * dy_norm <= NEWTON_TOL:
            converged = True
            break
    for i in range(n):
        yp[i] = (d[i] + psi[i]) / c
    return converged, k + 1


@numba.njit(cache=True, inline="always")
def solve_corrector(cfg, st, w, t_new, c, y_init, current_jac):
    """Solve the BDF equations of a try to ``t_new`` (c = h/α_k) from ``y_init`` (n,),
    keeping, refactoring or re-evaluating the Newton matrix as needed.

    ``current_jac``: the Jacobian halves were evaluated during this step already.  Returns
    (converged, Newton iterations, current_jac).  A failure with a Jacobian from an earlier
    step is retried once with a fresh one; a failure with a current one is the caller's (the
    step is cut).  On exit the iterate is in ``w.y``, ``w.yp``, ``w.d``.
    """
    s = st.sc[0]
    converged = False
    n_iter = 0
    while not converged:
        # As IDA: keep the factored matrix while c stays within a factor ~1.6 of the c it
        # was built for, and scale the Newton corrections by 2/(1 + c_lu/c) instead.
        ratio = s.c_lu / c
        refactor = ratio < LU_RATIO_MIN or ratio > LU_RATIO_MAX
        # A model's exact Jacobian costs a fraction of the factorisation it goes into: it is
        # refreshed with every new matrix (at the motors' fronts a stale one made Newton
        # fail; docs/model.md §7.3).  Difference quotients are refreshed as in IDA.
        if not s.jac_valid or (refactor and not current_jac and model_has_jacobian(cfg.model)):
            _evaluate_jacobian(cfg, st, w, t_new, y_init, c)
            s.jac_valid = True
            current_jac = True
            refactor = True
        if refactor:
            _factor(st.fy, st.fyp, c, cfg.lband, cfg.uband, st.lu, st.piv, st.cnt)
            s.c_lu = c
            s.newton_ss = 20.0
            ratio = 1.0
        if c != s.c_last:
            s.newton_ss = 100.0     # as IDA: a new c voids the remembered contraction rate
            s.c_last = c
        converged, n_iter = _newton_iterations(cfg, st, w, t_new, c, y_init,
                                               2.0 / (1.0 + ratio))
        if not converged:
            if current_jac:
                break
            s.jac_valid = False     # stale Jacobian: refresh and retry at this step size
    return converged, n_iter, current_jac
