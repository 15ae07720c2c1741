"""Compiled variable-order BDF steps for banded index-1 DAEs F(t, y, y') = 0 (the kernel).

The method is scipy's ``BDF`` (Shampine & Reichelt's quasi-constant-step NDF/BDF of orders
1–5, kept as a modified-divided-difference array ``D``; compare
``scipy/integrate/_ivp/bdf.py``), generalised from y' = f(y) to the implicit form IDA solves,
and written for numba so that whole chunks run without returning to Python.  From IDA it takes
what made the paper's fitted sets run: the Newton convergence test and matrix reuse
(:mod:`.bdf_newton`), the failure handling (cuts by 4 after repeated failures, order 1 after
the third, a Jacobian re-evaluated at the new step after a convergence failure) and the
exclusion of the algebraic unknowns from the error test (IDA's ``suppressalg``).

One step (:func:`_step`) goes through these phases, each a function below:

1. :func:`_predict` -- the predictor y⁽⁰⁾ = Σ_{j ≤ k} D[j] and ψ = Σ γ_j D[j] / α_k, so that
   the corrector solves F(t + h, y⁽⁰⁾ + d, (d + ψ)/c) = 0 with c = h/α_k;
2. :func:`~.bdf_newton.solve_corrector` -- Newton on those equations, with the policy of when
   to re-evaluate the Jacobian and when to refactor;
3. :func:`_error_test` -- the local error estimate, with stiff decay (below);
4. on a failed try, :func:`_retry_or_count` (a detached retry, :func:`_retry_detached`) or a
   cut of the step (:func:`_error_cut_factor`, :func:`_cut_step`);
5. on acceptance, :func:`_accept` (the differences) and :func:`_choose_order_and_step`.

Stiff decay (``BDFConfig.stiff_kh`` > 0) acts only in tries that fail: bound fractions the
step has made stiff leave the error test (:func:`_stiff_mask`), and the try is repeated once
from a detached start (:func:`_detached_guess`); see :func:`_step` and docs/model.md §7.5.

The data -- :class:`BDFState`, :class:`BDFConfig` and the scratch :class:`BDFWork` -- are
defined in :mod:`.bdf_state` and re-exported here, with the status codes and counter names.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..physics.residuals import model_detached_start, model_relaxation
from .bdf_newton import NEWTON_MAXITER, solve_corrector
from .bdf_newton import _difference_jacobian, _factor  # noqa: F401  (tests read them)
from .bdf_state import (C_ERR, C_JAC, C_LU, C_NEWTON, C_RES, C_STEPS,  # noqa: F401
                        COUNTER_NAMES, MAX_ORDER, N_SCALARS, NON_FINITE, OK, S_C_LAST, S_H,
                        S_JAC, S_LU_C, S_NEQ, S_ORDER, S_SS, S_START, S_T, SCALARS,
                        STATUS_MESSAGES, STEP_TOO_SMALL, TOO_MANY_STEPS, BDFConfig, BDFState,
                        BDFWork, new_state, new_work)

__all__ = ["BDFState", "BDFConfig", "BDFWork", "MAX_ORDER", "new_state", "advance",
           "advance_outputs", "interpolate", "S_T", "S_H", "S_ORDER", "S_START",
           "COUNTER_NAMES", "OK", "TOO_MANY_STEPS", "STEP_TOO_SMALL", "NON_FINITE",
           "STATUS_MESSAGES"]

#: Bounds on the factor of a step-size change (scipy's).
MIN_FACTOR = 0.2
MAX_FACTOR = 2.0
FIRST_STEP_MAX = 1e-3     # τ
#: Floor on the smallest step, τ: near t = 0 the time resolution is subnormal, and a step that
#: underflows to 0 would leave no derivative to hand over (y' = D[1]/h).
MIN_STEP = 1e-300
#: A bound-constrained unknown whose relaxation rate at the last accepted state has K·h at
#: least this is a candidate for a detached start (see :func:`_detached_guess`).
RUNAWAY_KH = 0.01
#: A model without detached starts at all times stops taking them after this many detached
#: retries have failed the error test since the last step that passed at its first try (or
#: the last restart): where a team chatters between its quasi-steady branch and 0 they only
#: cost steps (:func:`_retry_detached`).
DETACHED_FAILS_MAX = 2
#: At the time-resolution floor (h = 2 ulp(t)), the stiff-decay threshold on K·h (see
#: :func:`_stiff_mask`).
FLOOR_KH = 1.0

# The NDF coefficients of scipy's BDF, indexed by the order k (entry 0 unused).
_KAPPA = np.array([0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0])
_GAMMA = np.concatenate((np.zeros(1), np.cumsum(1.0 / np.arange(1, MAX_ORDER + 1))))
_ALPHA = (1.0 - _KAPPA) * _GAMMA
_ERROR_CONST = _KAPPA * _GAMMA + 1.0 / np.arange(1, MAX_ORDER + 2)


# -- norms and the step-size change of the differences -----------------------------------------
@numba.njit(cache=True)
def _rms(x: np.ndarray, scale: np.ndarray, mask: np.ndarray, count: int) -> float:
    """sqrt(mean over the ``count`` masked entries of (x/scale)²); all (n,)."""
    acc = 0.0
    for i in range(x.size):
        if mask[i]:
            v = x[i] / scale[i]
            acc += v * v
    return math.sqrt(acc / max(count, 1))


@numba.njit(cache=True)
def _change_d(D: np.ndarray, order: int, factor: float, small: np.ndarray) -> None:
    """Rescale the differences in D (MAX_ORDER + 3, n) for a step size multiplied by
    ``factor`` (scipy's change_D: D[:k+1] ← (R U)ᵀ D[:k+1]); ``small`` (4, 6, 6) is scratch
    (no allocation in the stepping loop: allocations contend between the threads of a batched
    call)."""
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


# -- start and time resolution -----------------------------------------------------------------
@numba.njit(cache=True)
def _start(cfg, st, w):
    """Choose the first step after a (re)start: IDA's rule ‖h y'‖ ≤ ½ with h ≤ 1e-3 τ (IDA
    would take 1e-3 of the distance to the next output; a fixed bound keeps the trajectory
    independent of the output times).  On entry D[1] holds y'; on exit D[1] = h y', order 1.
    ``w.scale`` is scratch."""
    D, s, scale = st.D, st.sc[0], w.scale
    atol, rtol = cfg.atol, cfg.rtol
    for i in range(D.shape[1]):
        scale[i] = atol[i] + rtol * abs(D[0, i])
    h = FIRST_STEP_MAX
    yp_norm = _rms(D[1], scale, w.errmask, w.n_err)
    if yp_norm * h > 0.5:
        h = 0.5 / yp_norm
    D[1] *= h
    s.h = h
    s.order = 1
    s.n_equal_steps = 0
    s.c_lu = 0.0
    s.start = False


@numba.njit(cache=True, inline="always")
def _min_step(t: float) -> float:
    """The smallest step from t, τ: twice the time resolution there (at least MIN_STEP)."""
    return max(2.0 * abs(np.nextafter(t, np.inf) - t), MIN_STEP)


@numba.njit(cache=True)
def _lengthen_to_floor(cfg, st, w, order, h, min_step):
    """Lengthen a step h below the time-resolution floor to ``min_step`` (D rescaled);
    returns the new h.

    With stiff decay at order 1, also predict a non-negative unknown at its bound where h y'
    would predict it below: a start whose step the floor lengthened (a motor team detaching
    at ~1e30/τ right after a restart) would put it far below the bound, and the predictor
    enters the NDF corrector."""
    D, nonneg = st.D, cfg.nonneg
    _change_d(D, order, min_step / h, w.small)
    st.sc[0].n_equal_steps = 0
    if cfg.stiff_kh > 0.0 and order == 1:
        for i in range(D.shape[1]):
            if nonneg[i] and D[0, i] + D[1, i] < 0.0:
                D[1, i] = -D[0, i]
    return min_step


# The helpers that run in every try of a step (_min_step, those from here on, and
# bdf_newton.solve_corrector) are inlined into _step (inline="always", numba's own inlining):
# as separate calls, each reading its arrays out of the NamedTuples, they cost a few per cent
# of a run with frequent restarts (measured on bench env's bang-bang activity case).  The
# rare paths stay calls.

# -- phase 1: prediction -----------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _predict(cfg, D, order, w):
    """Predictor and history term of a try of order k = ``order``: ``w.y_pred`` =
    Σ_{j ≤ k} D[j], ``w.psi`` = Σ_{1 ≤ j ≤ k} γ_j D[j] / α_k (n,), and the error weights
    ``w.scale`` = atol + rtol |y⁽⁰⁾| for Newton's norm."""
    y_pred, psi, scale = w.y_pred, w.psi, w.scale
    atol, rtol = cfg.atol, cfg.rtol
    for i in range(D.shape[1]):
        acc = 0.0
        for j in range(order + 1):
            acc += D[j, i]
        y_pred[i] = acc
        scale[i] = atol[i] + rtol * abs(acc)
        acc = 0.0
        for j in range(1, order + 1):
            acc += _GAMMA[j] * D[j, i]
        psi[i] = acc / _ALPHA[order]


# -- phase 3: error test (phase 2, the corrector, is bdf_newton.solve_corrector) ----------
@numba.njit(cache=True)
def _stiff_mask(cfg, w, h, min_step) -> int:
    """Write into ``w.stepmask`` the differential unknowns that stay in the error test of a
    failing try at step h; returns how many.

    Left out is a differential unknown whose own relaxation rate K at the corrected state
    ``w.y`` (:func:`~flagella_gym.physics.residuals.model_relaxation`, into ``w.rates``) has
    K·h > ``cfg.stiff_kh``: BDF's corrector puts it on its quasi-steady manifold to
    O(1/(K h)), and its predictor-corrector difference measures a boundary layer the method
    need not resolve (a motor team detaching at rates ~1e20/τ).  At the time-resolution floor
    the step cannot be shortened to resolve a decay faster than 1/h: any unknown that relaxes
    by more than e within it is stiff (K·h > FLOOR_KH)."""
    rates, stepmask, errmask = w.rates, w.stepmask, w.errmask
    model_relaxation(cfg.model, w.y, cfg.params, rates)
    kh = cfg.stiff_kh if h > min_step else min(cfg.stiff_kh, FLOOR_KH)
    n_tested = 0
    for i in range(rates.size):
        stepmask[i] = errmask[i] and not (rates[i] * h > kh)
        n_tested += stepmask[i]
    return n_tested


@numba.njit(cache=True, inline="always")
def _error_test(cfg, w, order, h, min_step):
    """The error norm of a converged try of order k (≤ 1 passes): C_k ‖d‖ over the
    differential unknowns, weights ``w.scale`` = atol + rtol |y| at the corrected y (written
    here).  Returns (error norm, the mask (n,) it was taken over, its count) -- the mask and
    count are the order and step selection's if the step is accepted.

    Only a try that fails looks for stiff unknowns (one evaluation of the rates costs about a
    residual's): the others take the steps they took without stiff decay.  With stiff ones
    (:func:`_stiff_mask`) the norm is taken again without them."""
    scale, y, d = w.scale, w.y, w.d
    atol, rtol = cfg.atol, cfg.rtol
    for i in range(y.size):
        scale[i] = atol[i] + rtol * abs(y[i])
    mask, count = w.errmask, w.n_err
    error_norm = _ERROR_CONST[order] * _rms(d, scale, mask, count)
    if error_norm > 1.0 and cfg.stiff_kh > 0.0:
        n_tested = _stiff_mask(cfg, w, h, min_step)
        if n_tested < w.n_err:
            mask, count = w.stepmask, n_tested
            error_norm = _ERROR_CONST[order] * _rms(d, scale, mask, count)
    return error_norm, mask, count


@numba.njit(cache=True, inline="always")
def _below_bound(nonneg, y, scale) -> bool:
    """Whether a non-negative unknown of y is below −scale (more than its tolerance below 0)."""
    for i in range(y.size):
        if nonneg[i] and y[i] < -scale[i]:
            return True
    return False


# -- phase 4: failed tries ---------------------------------------------------------------------
@numba.njit(cache=True)
def _detached_guess(cfg, w, rates_last, h) -> int:
    """Newton's start ``w.guess`` (n,) for a retried step across a runaway collapse; returns
    how many unknowns it moves away from the predictor ``w.y_pred`` (0: no such start).

    A non-negative differential unknown with K·h ≥ RUNAWAY_KH at the last accepted state (its
    rates ``rates_last``) is put at its bound 0 if its rate K there has K·h >
    ``cfg.stiff_kh``: the BDF equations then have a root on the stiff (quasi-steady) branch,
    which Newton started from the predictor does not reach when the fast unknown is on an
    unstable branch (a motor team whose detachment speeds up the shear rate that detaches
    it).  ``w.rates`` is scratch."""
    y_pred, guess, rates = w.y_pred, w.guess, w.rates
    nonneg, errmask = cfg.nonneg, w.errmask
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
        model_relaxation(cfg.model, guess, cfg.params, rates)
        count = 0
        for i in range(n):
            if guess[i] != y_pred[i]:
                if rates[i] * h > cfg.stiff_kh:
                    count += 1
                else:
                    guess[i] = y_pred[i]
    return count


@numba.njit(cache=True)
def _rates_at(cfg, y, rates):
    """The relaxation rates at y in ``rates`` (n,), evaluated once: ``rates[0]`` NaN means
    not yet (the model writes every entry)."""
    if math.isnan(rates[0]):
        model_relaxation(cfg.model, y, cfg.params, rates)
    return rates


@numba.njit(cache=True)
def _retry_detached(cfg, st, w, h) -> bool:
    """Whether a failed try at step h is to be retried from a detached start (written to
    ``w.guess``): stiff decay is on, the model takes detached starts now (always, or while
    fewer than :data:`DETACHED_FAILS_MAX` have failed the error test since the last clean step:
    :func:`~flagella_gym.physics.residuals.model_detached_start`) and :func:`_detached_guess`
    moves some unknown.  The rates at the last accepted state D[0] are evaluated at most once
    per step (``w.rates_last``)."""
    if cfg.stiff_kh <= 0.0 or not (model_detached_start(cfg.model)
                                   or st.sc[0].n_detached_fails < DETACHED_FAILS_MAX):
        return False
    return _detached_guess(cfg, w, _rates_at(cfg, st.D[0], w.rates_last), h) > 0


@numba.njit(cache=True, inline="always")
def _retry_or_count(cfg, st, w, h, jump, n_fail):
    """After a failed try at step h: returns (``jump``, ``n_fail``) for the next one.

    A try from the predictor is first repeated at the same h from a detached start, if there
    is one (:func:`_retry_detached`): (True, n_fail).  Otherwise -- or if this try already
    was the detached one -- it counts as a failure and the step is to be cut:
    (False, n_fail + 1)."""
    if not jump and _retry_detached(cfg, st, w, h):
        return True, n_fail
    return False, n_fail + 1


@numba.njit(cache=True, inline="always")
def _error_cut_factor(cfg, error_norm, negative, safety, order, h, n_fail, min_step):
    """The step-size factor after the ``n_fail``-th failed error test in a row.

    As IDA: the first failure (of the error norm, not the bound) cuts by the error estimate
    (at least MIN_FACTOR), later ones by 4.  With stiff decay a cut that would pass below the
    time-resolution floor ``min_step`` makes a last try at it instead (see FLOOR_KH)."""
    factor = 0.25
    if n_fail == 1 and not negative:
        factor = max(MIN_FACTOR, safety * error_norm ** (-1.0 / (order + 1)))
    if cfg.stiff_kh > 0.0 and h > min_step and h * factor < min_step:
        factor = min_step / h
    return factor


@numba.njit(cache=True, inline="always")
def _cut_step(st, w, order, h, n_fail, factor):
    """Cut the step after a failed try: returns the new (order, h = h·factor), D rescaled.

    As IDA, after the third failure in a row also drop to order 1: the step history no longer
    describes a solution that changed character (a motor team detaching at once), and BDF1 is
    L-stable."""
    s = st.sc[0]
    if n_fail >= 3 and order > 1:
        order = 1
        s.order = 1
    _change_d(st.D, order, factor, w.small)
    s.n_equal_steps = 0
    return order, h * factor


# -- phase 5: acceptance -----------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _accept(st, d, order, t_new):
    """Accept the step to ``t_new`` with correction ``d`` (n,) = D^{k+1} y_n: update the
    differences (D^{j+1} y_n = D^j y_n − D^j y_{n−1}) and count the step."""
    D = st.D
    st.cnt[C_STEPS] += 1
    st.sc[0].t = t_new
    D[order + 2] = d - D[order + 1]
    D[order + 1] = d
    for i in range(order, -1, -1):
        D[i] += D[i + 1]


@numba.njit(cache=True, inline="always")
def _choose_order_and_step(st, w, order, h, error_norm, safety, mask, count):
    """After an accepted step of size h and order k with error norm ``error_norm``: the order
    and step size of the next one (into ``st.sc``; D rescaled).

    As scipy: keep h and k until k + 1 steps were taken at them; then compare the error
    estimates at orders k − 1, k, k + 1 (over ``mask``, the accepted test's) and take the
    order that allows the largest step, the factor at most MAX_FACTOR."""
    s = st.sc[0]
    D = st.D
    neq = s.n_equal_steps + 1
    if neq < order + 1:
        s.h = h
        s.n_equal_steps = neq
        return
    scale = w.scale
    err_m = np.inf
    if order > 1:
        err_m = _ERROR_CONST[order - 1] * _rms(D[order], scale, mask, count)
    err_p = np.inf
    if order < MAX_ORDER:
        err_p = _ERROR_CONST[order + 1] * _rms(D[order + 2], scale, mask, count)
    best, delta = 0.0, 0
    for j, e in enumerate((err_m, error_norm, err_p)):
        f = np.inf if e == 0.0 else e ** (-1.0 / (order + j))
        if j == 0 or f > best:
            best, delta = f, j - 1
    order += delta
    factor = min(MAX_FACTOR, safety * best)
    _change_d(D, order, factor, w.small)
    s.order = order
    s.h = h * factor
    s.n_equal_steps = 0


# -- one step ----------------------------------------------------------------------------------
@numba.njit(cache=True)
def _step(cfg, st, w):
    """One accepted BDF step of ``st`` under ``cfg`` (with as many rejected tries as it
    takes), ``w`` the scratch.  Returns OK, or STEP_TOO_SMALL with (D, h, order) consistent
    for a hand-over from the last accepted step.

    Each try predicts, solves the corrector and tests the error (phases 1-3 of the module
    docstring).  A failed try is repeated once from a detached start if stiff decay finds one
    (:func:`_retry_detached`); otherwise the step is cut.

    Stiff decay (``cfg.stiff_kh`` > 0): in a try that fails the error test, a differential
    unknown whose own relaxation rate K at the corrected state has K·h > ``stiff_kh`` is left
    out of the test (and, if the step is accepted, of the order and step selection), as the
    algebraic unknowns are (:func:`_stiff_mask`).
    """
    s = st.sc[0]
    t = s.t
    order = s.order
    h = s.h
    min_step = _min_step(t)
    if h < min_step:
        h = _lengthen_to_floor(cfg, st, w, order, h, min_step)
    current_jac = False     # the Jacobian was evaluated during this step
    n_fail = 0              # failed tries in a row (not counting detached retries)
    jump = False            # this try starts Newton from a detached guess (_detached_guess)
    tries = 0
    w.rates_last[0] = np.nan    # the rates at D[0], when first needed (_rates_at)
    while True:
        tries += 1
        if h < min_step:
            s.h = h         # keep (D, h, order) consistent for a hand-over from here
            s.order = order
            return STEP_TOO_SMALL
        t_new = t + h
        c = h / _ALPHA[order]
        _predict(cfg, st.D, order, w)
        y_init = w.y_pred
        if jump:
            y_init = w.guess
            s.jac_valid = False     # a Jacobian at the guess: the unknowns moved by e^40 in rate
        converged, n_iter, current_jac = solve_corrector(cfg, st, w, t_new, c, y_init,
                                                         current_jac)
        if not converged:
            # As IDA: retry at a smaller step with a Jacobian evaluated there (it depends on
            # y' = (d + ψ)/c, which changes with the step).
            s.jac_valid = False
            st.cnt[C_NEWTON] += 1
            jump, n_fail = _retry_or_count(cfg, st, w, h, jump, n_fail)
            if not jump:
                order, h = _cut_step(st, w, order, h, n_fail, 0.25)
            continue
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        error_norm, mask, count = _error_test(cfg, w, order, h, min_step)
        negative = _below_bound(cfg.nonneg, w.y, w.scale)
        if error_norm > 1.0 or negative:
            st.cnt[C_ERR] += 1
            if jump:
                s.n_detached_fails += 1
            jump, n_fail = _retry_or_count(cfg, st, w, h, jump, n_fail)
            if not jump:
                factor = _error_cut_factor(cfg, error_norm, negative, safety, order, h, n_fail,
                                           min_step)
                order, h = _cut_step(st, w, order, h, n_fail, factor)
            continue
        break
    if jump or tries == 1:      # a detached retry passed, or the step at its first try
        s.n_detached_fails = 0
    _accept(st, w.d, order, t_new)
    _choose_order_and_step(st, w, order, h, error_norm, safety, mask, count)
    return OK


# -- outputs -----------------------------------------------------------------------------------
@numba.njit(cache=True)
def interpolate(D, sc, t_out, y_out, yp_out):
    """y and y' (n,) at t_out (within the last step) from the interpolating polynomial in D
    (a :class:`BDFState`'s ``D`` and ``sc``)."""
    s = sc[0]
    order = s.order
    t = s.t
    h = s.h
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
    time passes ``t_out``; write y, y' (n,) there (non-negative unknowns clipped at 0).
    Returns a status.

    After a (re)start, D[0] = y and D[1] = y' with ``sc[0].start`` set; the first step size
    is chosen here (see :func:`_start`).
    """
    s = st.sc[0]
    w = new_work(cfg.algebraic)
    if s.start:
        _start(cfg, st, w)
    steps = 0
    while s.t < t_out:
        if steps >= cfg.max_steps:
            return TOO_MANY_STEPS
        status = _step(cfg, st, w)
        if status != OK:
            return status
        steps += 1
    interpolate(st.D, st.sc, t_out, y_out, yp_out)
    nonneg = cfg.nonneg
    for i in range(y_out.size):
        if not (math.isfinite(y_out[i]) and math.isfinite(yp_out[i])):
            return NON_FINITE
        if nonneg[i] and y_out[i] < 0.0:
            y_out[i] = 0.0
    return OK


@numba.njit(cache=True)
def advance_outputs(cfg, st, times, Y, YP):
    """:func:`advance` to each of ``times`` (k,) in turn, writing rows of Y, YP (k, n).

    Returns (status, outputs written); one call for a whole run saves a Python round trip
    per output.
    """
    for k in range(times.size):
        status = advance(cfg, st, times[k], Y[k], YP[k])
        if status != OK:
            return status, k
    return OK, times.size
