"""Compiled variable-order BDF steps for banded index-1 DAEs F(t, y, y') = 0 (the kernel).

The method is scipy's ``BDF`` (Shampine & Reichelt's quasi-constant-step NDF/BDF of orders
1–5, kept as a modified-divided-difference array ``D``), generalised from y' = f(y) to the
implicit form IDA solves, and written for numba so that whole chunks run without returning to
Python.  The corrector for a step to t + h with predictor y⁽⁰⁾ = Σ D[:k+1] solves

    F(t + h, y⁽⁰⁾ + d, (d + ψ)/c) = 0,    c = h/α_k,  ψ = Σ_j γ_j D[j] / α_k

by Newton with the banded matrix A = ∂F/∂y + (1/c) ∂F/∂y'.  From IDA it takes what made the
paper's fitted sets run: the Newton convergence test (ss·‖Δ‖ ≤ 0.33 in tolerance units, the
contraction rate remembered across steps and reset when c changes; ρ > 0.9 diverges), the
failure handling (cuts by 4 after repeated failures, order 1 after the third, a Jacobian
re-evaluated at the new step after a convergence failure) and the reuse of a factored matrix
while c stays within a factor ~1.6.  The two Jacobian halves are kept apart, so a new c only
refactors: difference quotients over the column groups of :mod:`.sparsity`, or a model's exact
Jacobian (RD), which is cheap enough to be re-evaluated with every new factorisation.  Algebraic
unknowns are excluded from the error test, as IDA's ``suppressalg``; with stiff decay
(``BDFConfig.stiff_kh``), so are, in a try that fails, the bound fractions the step has made
stiff, and such a try is repeated once from a detached start (see :func:`_step`).

The integrator's state is a :class:`BDFState` (named arrays: the difference array, the
Jacobian halves, the LU factors, scalars ``sc`` (indices ``S_*``) and counters ``cnt``
(indices ``C_*``)) and its configuration a :class:`BDFConfig` (model, parameters, tolerances,
masks, band, column plan); numba takes both NamedTuples in cached functions, so a Python object
(:mod:`.bdf`) can own them and a stack of them (:mod:`.bdf_stack`) can be advanced for many
swimmers at once (:mod:`.batch_kernel`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from ..physics.residuals import (model_has_jacobian, model_jacobian, model_relaxation,
                                 model_residual)
from .banded import band_factor, band_solve, pivots

__all__ = ["BDFState", "BDFConfig", "MAX_ORDER", "new_state", "advance", "advance_outputs",
           "interpolate", "S_T", "S_H",
           "S_ORDER", "COUNTER_NAMES", "OK", "TOO_MANY_STEPS", "STEP_TOO_SMALL", "NON_FINITE",
           "STATUS_MESSAGES"]

MAX_ORDER = 5
NEWTON_MAXITER = 4
MIN_FACTOR = 0.2
MAX_FACTOR = 2.0
NEWTON_TOL = 0.33   # IDA's epsNewt, in units of the error tolerance
RATE_MAX = 0.9
LU_RATIO_MIN, LU_RATIO_MAX = 0.6, 1.67
FIRST_STEP_MAX = 1e-3     # τ
#: Floor on the smallest step, τ: near t = 0 the time resolution is subnormal, and a step that
#: underflows to 0 would leave no derivative to hand over (y' = D[1]/h).
MIN_STEP = 1e-300
SRUR = math.sqrt(np.finfo(float).eps)

_KAPPA = np.array([0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0])
_GAMMA = np.concatenate((np.zeros(1), np.cumsum(1.0 / np.arange(1, MAX_ORDER + 1))))
_ALPHA = (1.0 - _KAPPA) * _GAMMA
_ERROR_CONST = _KAPPA * _GAMMA + 1.0 / np.arange(1, MAX_ORDER + 2)

# sc: internal time (the last accepted step), step size, order, steps at this size, c of the
# current LU (0 = none), Jacobian valid (1/0), initial step still to choose (1/0), Newton's
# remembered ρ/(1 − ρ), the c of the last Newton solve.
S_T, S_H, S_ORDER, S_NEQ, S_LU_C, S_JAC, S_START, S_SS, S_C_LAST = range(9)
N_SCALARS = 9
COUNTER_NAMES = ("steps", "residual_evals", "jacobian_evals", "lu_factorizations",
                 "error_test_fails", "newton_conv_fails")
C_STEPS, C_RES, C_JAC, C_LU, C_ERR, C_NEWTON = range(len(COUNTER_NAMES))

OK, TOO_MANY_STEPS, STEP_TOO_SMALL, NON_FINITE = 0, 1, 2, 3
STATUS_MESSAGES = {TOO_MANY_STEPS: "too many steps before the output time",
                   STEP_TOO_SMALL: "step size fell below the time resolution",
                   NON_FINITE: "non-finite state"}


class BDFState(NamedTuple):
    """Everything the integrator carries from step to step (n unknowns, band (l, u)).

    Attributes:
        D: modified divided differences (MAX_ORDER + 3, n); D[0] = y, D[1] = h y'.
        fy, fyp: ∂F/∂y and ∂F/∂y' in band storage (n, l + u + 1).
        lu: LU factors of the Newton matrix (n, 2l + u + 1); piv: pivot record (3, n).
        sc: scalars (N_SCALARS,), indices S_*; cnt: counters (len(COUNTER_NAMES),), C_*.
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
    """What the integrator is told: model number (:mod:`flagella_gym.physics.residuals`),
    parameter vector ``params``, tolerances (``atol`` (n,), ``rtol``), masks (n,) of the
    algebraic and the non-negative unknowns, half-bandwidths, the Jacobian's column plan
    (:func:`~.sparsity.jacobian_plan`), the steps allowed per output and the stiff-decay
    threshold ``stiff_kh`` (0: off; see :func:`_step`)."""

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


def new_state(n: int, lband: int, uband: int) -> BDFState:
    """Zeroed integrator state for n unknowns (see :class:`BDFState`)."""
    width = lband + uband + 1
    return BDFState(np.zeros((MAX_ORDER + 3, n)), np.zeros((n, width)), np.zeros((n, width)),
                    np.zeros((n, 2 * lband + uband + 1)), pivots(n), np.zeros(N_SCALARS),
                    np.zeros(len(COUNTER_NAMES), dtype=np.int64))


@numba.njit(cache=True)
def _rms(x: np.ndarray, scale: np.ndarray, mask: np.ndarray, count: int) -> float:
    """sqrt(mean over the masked entries of (x/scale)²)."""
    acc = 0.0
    for i in range(x.size):
        if mask[i]:
            v = x[i] / scale[i]
            acc += v * v
    return math.sqrt(acc / max(count, 1))


@numba.njit(cache=True)
def _rms_all(x: np.ndarray, scale: np.ndarray) -> float:
    """sqrt(mean of (x/scale)²)."""
    acc = 0.0
    for i in range(x.size):
        v = x[i] / scale[i]
        acc += v * v
    return math.sqrt(acc / x.size)


@numba.njit(cache=True)
def _change_d(D: np.ndarray, order: int, factor: float, small: np.ndarray) -> None:
    """Rescale the differences in D for a step size multiplied by ``factor`` (scipy's
    change_D: D[:k+1] ← (R U)ᵀ D[:k+1]); ``small`` (4, 6, 6) is scratch (no allocation in
    the stepping loop: allocations contend between the threads of a batched call)."""
    k = order + 1
    r, u, ru, col = small[0], small[1], small[2], small[3, 0]
    for j in range(k):
        r[0, j] = 1.0
        u[0, j] = 1.0
    for i in range(1, k):
        r[i, 0] = 0.0
        u[i, 0] = 0.0
        for j in range(1, k):
            r[i, j] = r[i - 1, j] * (i - 1 - factor * j) / i
            u[i, j] = u[i - 1, j] * (i - 1 - j) / i
    for i in range(k):
        for j in range(k):
            acc = 0.0
            for m in range(k):
                acc += r[i, m] * u[m, j]
            ru[i, j] = acc
    n = D.shape[1]
    for c in range(n):
        for i in range(k):
            acc = 0.0
            for m in range(k):
                acc += ru[m, i] * D[m, c]
            col[i] = acc
        for i in range(k):
            D[i, c] = col[i]


@numba.njit(cache=True)
def _jacobian(model, p, t, y, yp, r0, h, scale, uband, plan, fy, fyp, cnt, scratch):
    """Difference-quotient band Jacobians ∂F/∂y (into fy) and ∂F/∂y' (into fyp) at (t, y, y'),
    stored by column: ``fy[j, uband + i − j] = ∂F_i/∂y_j``.  Columns are perturbed in the
    groups of ``plan`` (see :mod:`.sparsity`), one residual call per group; entries outside a
    column's rows are never written (they stay zero).  ``scratch`` (4, n) holds the perturbed
    y, y', residual and increments."""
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
def _evaluate_jacobian(model, p, t_new, y_init, y_pred, psi, c, scale, uband, plan, fy, fyp,
                       cnt, yp, r, scratch):
    """∂F/∂y into fy and ∂F/∂y' into fyp at the corrector's start (t_new, y_init,
    y' = (y_init − y_pred + ψ)/c): the model's exact Jacobian where it has one
    (:func:`~flagella_gym.physics.residuals.model_jacobian`), else difference quotients
    (:func:`_jacobian`).  ``yp``, ``r`` (n,) and ``scratch`` (4, n) are overwritten."""
    for i in range(y_init.size):
        yp[i] = (y_init[i] - y_pred[i] + psi[i]) / c
    if model_jacobian(model, t_new, y_init, yp, p, uband, fy, fyp):
        cnt[C_JAC] += 1
        return
    model_residual(model, t_new, y_init, yp, r, p)
    cnt[C_RES] += 1
    _jacobian(model, p, t_new, y_init, yp, r, c, scale, uband, plan, fy, fyp, cnt, scratch)


@numba.njit(cache=True)
def _factor(fy, fyp, c, lband, uband, lu, piv, cnt) -> int:
    """LU of A = ∂F/∂y + ∂F/∂y' / c into (lu, piv)."""
    width = lband + uband + 1
    n = fy.shape[0]
    inv_c = 1.0 / c
    for j in range(n):
        for k in range(width):
            lu[j, lband + k] = fy[j, k] + fyp[j, k] * inv_c
    cnt[C_LU] += 1
    return band_factor(lu, lband, uband, piv)


@numba.njit(cache=True)
def _newton(model, p, t_new, y_pred, y_init, c, psi, lu, piv, lband, uband, scale, dy_scale,
            sc, y, yp, d, r, dy, cnt):
    """Corrector iterations with IDA's convergence test; returns (converged, iterations).

    Converged when ss·‖Δ‖ ≤ 0.33 (norm in units of the error tolerance), ss = ρ/(1 − ρ)
    from the observed contraction rate ρ (remembered across steps, 20 after a new matrix);
    diverged when ρ > 0.9 or after four iterations.  Starts from ``y_init`` (the predictor
    y⁽⁰⁾, or a guess for the same BDF equations); on exit y = y⁽⁰⁾ + d.
    """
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
        model_residual(model, t_new, y, yp, r, p)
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
            sc[S_SS] = rate / (1.0 - rate)
        if sc[S_SS] * dy_norm <= NEWTON_TOL:
            converged = True
            break
    for i in range(n):
        yp[i] = (d[i] + psi[i]) / c
    return converged, k + 1


#: A bound-constrained unknown whose relaxation rate at the prediction has K·h at least this is
#: a candidate for a detached start (see :func:`_detached_guess`).
RUNAWAY_KH = 0.01

#: At the time-resolution floor (h = 2 ulp(t)), the stiff-decay threshold on K·h (see _step).
FLOOR_KH = 1.0


@numba.njit(cache=True)
def _detached_guess(model, p, rates_last, y_pred, h, nonneg, errmask, stiff_kh, rates,
                    guess) -> int:
    """Newton's start for a retried step across a runaway collapse; returns how many unknowns
    it moves (0: no such start).

    A non-negative unknown with K·h ≥ RUNAWAY_KH at the last accepted state (its rates
    ``rates_last``) is put at its bound 0 in ``guess`` if
    its rate K there has K·h > ``stiff_kh``: the BDF equations then have a root on the stiff
    (quasi-steady) branch, which Newton started from the predictor does not reach when the
    fast unknown is on an unstable branch (a motor team whose detachment speeds up the shear
    rate that detaches it).  ``rates`` (n,) is scratch."""
    n = y_pred.size
    count = 0
    for i in range(n):
        guess[i] = y_pred[i]
        if nonneg[i] and errmask[i] and y_pred[i] != 0.0 and rates_last[i] * h >= RUNAWAY_KH:
            guess[i] = 0.0
            count += 1
    # Keep those stiff at the guess; twice, since each moved unknown changes its neighbours'
    # rates (a node's two teams both at 0 would leave no drag at all).
    for _ in range(2):
        if count == 0:
            return 0
        model_relaxation(model, guess, p, rates)
        count = 0
        for i in range(n):
            if guess[i] != y_pred[i]:
                if rates[i] * h > stiff_kh:
                    count += 1
                else:
                    guess[i] = y_pred[i]
    return count


@numba.njit(cache=True)
def _rates_at(model, p, y, rates):
    """The relaxation rates at y in ``rates``, evaluated once: ``rates[0]`` NaN means not yet
    (the model writes every entry)."""
    if math.isnan(rates[0]):
        model_relaxation(model, y, p, rates)
    return rates


@numba.njit(cache=True)
def _retry_detached(model, p, D, y_pred, h, nonneg, errmask, stiff_kh, work) -> bool:
    """Whether a failed try is to be retried from a detached start (written to work[13]):
    stiff decay is on and :func:`_detached_guess` moves some unknown (the rates at the last
    accepted state D[0] are evaluated once per step into work[14]; work[12] is scratch)."""
    return stiff_kh > 0.0 and _detached_guess(
        model, p, _rates_at(model, p, D[0], work[14]), y_pred, h, nonneg, errmask, stiff_kh,
        work[12], work[13]) > 0


@numba.njit(cache=True)
def _start(D, sc, atol, rtol, errmask, n_err, scale):
    """Choose the first step after a (re)start: IDA's rule ‖h y'‖ ≤ ½ with h ≤ 1e-3 τ (IDA
    would take 1e-3 of the distance to the next output; a fixed bound keeps the trajectory
    independent of the output times).  On entry D[1] holds y'; on exit D[1] = h y'."""
    for i in range(D.shape[1]):
        scale[i] = atol[i] + rtol * abs(D[0, i])
    h = FIRST_STEP_MAX
    yp_norm = _rms(D[1], scale, errmask, n_err)
    if yp_norm * h > 0.5:
        h = 0.5 / yp_norm
    D[1] *= h
    sc[S_H] = h
    sc[S_ORDER] = 1
    sc[S_NEQ] = 0
    sc[S_LU_C] = 0.0
    sc[S_START] = 0.0


@numba.njit(cache=True)
def _step(model, p, D, fy, fyp, lu, piv, sc, cnt, atol, rtol, errmask, n_err, nonneg,
          lband, uband, plan, work, small, stiff_kh, stepmask):
    """One accepted BDF step (with as many rejected tries as it takes).  Returns a status.
    ``work`` (15, n), ``small`` (4, 6, 6) and ``stepmask`` (n,) are scratch.

    Stiff decay (``stiff_kh`` > 0): in a try that fails the error test, a differential unknown
    whose own relaxation rate K at the corrected state
    (:func:`~flagella_gym.physics.residuals.model_relaxation`) has K·h > ``stiff_kh`` is left
    out of the test (and, if the step is accepted, of the order and step selection), as the
    algebraic unknowns are: BDF's corrector puts it on its quasi-steady manifold to
    O(1/(K h)), and its predictor-corrector difference measures a boundary layer the method
    need not resolve (a motor team detaching at rates ~1e20/τ)."""
    n = D.shape[1]
    y_pred, psi, scale, y, yp, d, r, dy = (work[0], work[1], work[2], work[3], work[4],
                                           work[5], work[6], work[7])
    t = sc[S_T]
    order = int(sc[S_ORDER])
    h = sc[S_H]
    min_step = max(2.0 * abs(np.nextafter(t, np.inf) - t), MIN_STEP)
    if h < min_step:
        _change_d(D, order, min_step / h, small)
        h = min_step
        sc[S_NEQ] = 0
        if stiff_kh > 0.0 and order == 1:
            # A start whose step the floor lengthened (a motor team detaching at ~1e30/τ
            # right after a restart): h y' would predict far below the bound; predict the
            # bound instead (it enters the NDF corrector through the predictor).
            for i in range(n):
                if nonneg[i] and D[0, i] + D[1, i] < 0.0:
                    D[1, i] = -D[0, i]
    current_jac = False
    n_iter = 0
    n_fail = 0
    jump = False        # this try starts Newton from a detached guess (_detached_guess)
    work[14, 0] = np.nan    # the rates at D[0], when first needed (_rates_at)
    y_init = y_pred
    while True:
        if h < min_step:
            sc[S_H] = h         # keep (D, h, order) consistent for a hand-over from here
            sc[S_ORDER] = order
            return STEP_TOO_SMALL
        t_new = t + h
        c = h / _ALPHA[order]
        for i in range(n):
            acc = 0.0
            for j in range(order + 1):
                acc += D[j, i]
            y_pred[i] = acc
            scale[i] = atol[i] + rtol * abs(acc)
            acc = 0.0
            for j in range(1, order + 1):
                acc += _GAMMA[j] * D[j, i]
            psi[i] = acc / _ALPHA[order]
        y_init = y_pred
        if jump:
            y_init = work[13]
            sc[S_JAC] = 0.0     # a Jacobian at the guess: the unknowns moved by e^40 in rate
        converged = False
        while not converged:
            # As IDA: keep the factored matrix while c stays within a factor ~1.6 of the c it
            # was built for, and scale the Newton corrections by 2/(1 + c_lu/c) instead.
            ratio = sc[S_LU_C] / c
            refactor = ratio < LU_RATIO_MIN or ratio > LU_RATIO_MAX
            # A model's exact Jacobian costs a fraction of the factorisation it goes into:
            # it is refreshed with every new matrix.  (At the motors' fronts a stale one
            # made Newton fail; measured on the paper grid's costliest RD runs, refreshing
            # takes 25-30 % fewer steps.)  Difference quotients are refreshed as in IDA.
            if sc[S_JAC] == 0.0 or (refactor and not current_jac and model_has_jacobian(model)):
                _evaluate_jacobian(model, p, t_new, y_init, y_pred, psi, c, scale, uband, plan,
                                   fy, fyp, cnt, yp, r, work[8:12])
                sc[S_JAC] = 1.0
                current_jac = True
                refactor = True
            if refactor:
                _factor(fy, fyp, c, lband, uband, lu, piv, cnt)
                sc[S_LU_C] = c
                sc[S_SS] = 20.0
                ratio = 1.0
            if c != sc[S_C_LAST]:
                sc[S_SS] = 100.0    # as IDA: a new c voids the remembered contraction rate
                sc[S_C_LAST] = c
            converged, n_iter = _newton(model, p, t_new, y_pred, y_init, c, psi, lu, piv,
                                        lband, uband, scale, 2.0 / (1.0 + ratio), sc, y, yp,
                                        d, r, dy, cnt)
            if not converged:
                if current_jac:
                    break
                sc[S_JAC] = 0.0     # stale Jacobian: refresh and retry at this step size
        if not converged:
            # As IDA: retry at a smaller step with a Jacobian evaluated there (it depends on
            # y' = (d + ψ)/c, which changes with the step).
            sc[S_JAC] = 0.0
            cnt[C_NEWTON] += 1
            if not jump and _retry_detached(model, p, D, y_pred, h, nonneg, errmask,
                                            stiff_kh, work):
                jump = True     # retry this step size from the stiff branch
                continue
            jump = False
            n_fail += 1
            if n_fail >= 3 and order > 1:
                order = 1
                sc[S_ORDER] = 1
            _change_d(D, order, 0.25, small)
            h *= 0.25
            sc[S_NEQ] = 0
            continue
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        for i in range(n):
            scale[i] = atol[i] + rtol * abs(y[i])
        chk, n_chk = errmask, n_err
        error_norm = _ERROR_CONST[order] * _rms(d, scale, chk, n_chk)
        if error_norm > 1.0 and stiff_kh > 0.0:
            # Only a step that fails looks for stiff unknowns (one evaluation of the rates
            # costs about a residual's): the others take the steps they took without.
            rates = work[12]
            model_relaxation(model, y, p, rates)
            # At the time-resolution floor the step cannot be shortened to resolve a decay
            # faster than 1/h: any unknown that relaxes by more than e within it is stiff.
            kh = stiff_kh if h > min_step else min(stiff_kh, FLOOR_KH)
            n_stiff = 0
            for i in range(n):
                stepmask[i] = errmask[i] and not (rates[i] * h > kh)
                n_stiff += stepmask[i]
            if n_stiff < n_err:
                chk, n_chk = stepmask, n_stiff
                error_norm = _ERROR_CONST[order] * _rms(d, scale, chk, n_chk)
        negative = False
        for i in range(n):
            if nonneg[i] and y[i] < -scale[i]:
                negative = True
                break
        if error_norm > 1.0 or negative:
            # As IDA: after the second failure in a row cut by 4, after the third also drop
            # to order 1 -- the step history no longer describes a solution that changed
            # character (a motor team detaching at once), and BDF1 is L-stable.
            cnt[C_ERR] += 1
            if not jump and _retry_detached(model, p, D, y_pred, h, nonneg, errmask,
                                            stiff_kh, work):
                jump = True     # retry this step size from the stiff branch
                continue
            jump = False
            n_fail += 1
            factor = 0.25
            if n_fail == 1 and not negative:
                factor = max(MIN_FACTOR, safety * error_norm ** (-1.0 / (order + 1)))
            elif n_fail >= 3 and order > 1:
                order = 1
                sc[S_ORDER] = 1
            if stiff_kh > 0.0 and h > min_step and h * factor < min_step:
                factor = min_step / h   # a last try at the floor (see FLOOR_KH)
            _change_d(D, order, factor, small)
            h *= factor
            sc[S_NEQ] = 0
            continue
        break
    # Accept: update the differences (D^{j+1} y_n = D^j y_n − D^j y_{n−1}; d = D^{k+1} y_n).
    cnt[C_STEPS] += 1
    sc[S_T] = t_new
    neq = sc[S_NEQ] + 1
    D[order + 2] = d - D[order + 1]
    D[order + 1] = d
    for i in range(order, -1, -1):
        D[i] += D[i + 1]
    if neq < order + 1:
        sc[S_H] = h
        sc[S_NEQ] = neq
        return OK
    # Order and step-size selection from the error estimates at orders k − 1, k, k + 1.
    err_m = np.inf
    if order > 1:
        err_m = _ERROR_CONST[order - 1] * _rms(D[order], scale, chk, n_chk)
    err_p = np.inf
    if order < MAX_ORDER:
        err_p = _ERROR_CONST[order + 1] * _rms(D[order + 2], scale, chk, n_chk)
    best, delta = 0.0, 0
    for j, e in enumerate((err_m, error_norm, err_p)):
        f = np.inf if e == 0.0 else e ** (-1.0 / (order + j))
        if j == 0 or f > best:
            best, delta = f, j - 1
    order += delta
    factor = min(MAX_FACTOR, safety * best)
    _change_d(D, order, factor, small)
    sc[S_ORDER] = order
    sc[S_H] = h * factor
    sc[S_NEQ] = 0
    return OK


@numba.njit(cache=True)
def interpolate(D, sc, t_out, y_out, yp_out):
    """y and y' at t_out (within the last step) from the interpolating polynomial in D."""
    order = int(sc[S_ORDER])
    t = sc[S_T]
    h = sc[S_H]
    y_out[:] = D[0]
    yp_out[:] = 0.0
    prod, dprod = 1.0, 0.0
    for k in range(order):
        denom = h * (k + 1)
        x = (t_out - (t - h * k)) / denom
        dprod = dprod * x + prod / denom
        prod = prod * x
        y_out += prod * D[k + 1]
        yp_out += dprod * D[k + 1]


@numba.njit(cache=True)
def advance(cfg, st, t_out, y_out, yp_out):
    """Step the :class:`BDFState` ``st`` under :class:`BDFConfig` ``cfg`` until the internal
    time passes ``t_out``; write y, y' (n,) there.  Returns a status.

    After a (re)start, D[0] = y and D[1] = y' with ``sc[S_START] = 1``; the first step size is
    chosen here (see _start).
    """
    D, sc = st.D, st.sc
    n = D.shape[1]
    errmask = np.empty(n, dtype=np.bool_)
    n_err = 0
    for i in range(n):
        errmask[i] = not cfg.algebraic[i]
        n_err += errmask[i]
    work = np.empty((15, n))
    stepmask = np.empty(n, dtype=np.bool_)
    small = np.empty((4, MAX_ORDER + 1, MAX_ORDER + 1))
    if sc[S_START] != 0.0:
        _start(D, sc, cfg.atol, cfg.rtol, errmask, n_err, work[0])
    steps = 0
    while sc[S_T] < t_out:
        if steps >= cfg.max_steps:
            return TOO_MANY_STEPS
        status = _step(cfg.model, cfg.params, D, st.fy, st.fyp, st.lu, st.piv, sc, st.cnt,
                       cfg.atol, cfg.rtol, errmask, n_err, cfg.nonneg, cfg.lband, cfg.uband,
                       cfg.plan, work, small, cfg.stiff_kh, stepmask)
        if status != OK:
            return status
        steps += 1
    interpolate(D, sc, t_out, y_out, yp_out)
    for i in range(n):
        if not (math.isfinite(y_out[i]) and math.isfinite(yp_out[i])):
            return NON_FINITE
        if cfg.nonneg[i] and y_out[i] < 0.0:
            y_out[i] = 0.0
    return OK


@numba.njit(cache=True)
def advance_outputs(cfg, st, times, Y, YP):
    """:func:`advance` to each of ``times`` (k,) in turn, writing rows of Y, YP (k, n).

    Returns (status, outputs written); one call for a whole run saves a Python round trip
    per output (10⁴ of them per 100 τ at the default output interval).
    """
    for k in range(times.size):
        status = advance(cfg, st, times[k], Y[k], YP[k])
        if status != OK:
            return status, k
    return OK, times.size
