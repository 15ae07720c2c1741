"""A compiled BDF integrator for banded index-1 DAEs, advanced in chunks (drop-in for IDA).

:class:`BDFSolver` has the interface of :class:`~flagella_gym.numerics.ida.DAESolver`
(``advance``, ``restart``, ``y``, ``yp``, ``t``, ``statistics``) but integrates with the numba
kernel of :mod:`.bdf_kernel`, so a whole chunk -- thousands of steps -- runs without a call
back into Python.  Same residuals, same bands, same tolerances as IDA.

Outputs are interpolated from the step polynomial, so the internal steps do not depend on the
output times: one long run and the same run advanced in chunks are identical, bit for bit.

Where the step size collapses to the time resolution -- a motor team detaching at rates of
~1e14/τ as a detachment front reaches the tip -- the solver hands a short window
(``fallback_span`` τ from its last accepted step) to SUNDIALS IDA, which resolves such events,
and resumes after it.  So the compiled path is as robust as IDA;
``statistics()["ida_fallbacks"]`` counts the hand-overs.  With stiff decay (``stiff_kh``,
:data:`STIFF_KH` by default; see :func:`.bdf_kernel._step`) most such runaways are passed by
the BDF itself; the hand-over remains for what it cannot pass (states at the detachment
exponent's cap; docs/model.md §7.5).
With stiff decay a collapse is first answered by a fresh BDF start at the last accepted step
(:meth:`BDFSolver._restart_fresh`; ``fresh_restarts``); the window opens only if BDF collapses
again there.  Where IDA in turn stops inside its window after making progress, BDF takes over
again from the last step IDA took (:meth:`BDFSolver._resume_after_window`; ``ida_resumes``).

The integrator's state and configuration are the kernel's named structures (``state``, a
:class:`~.bdf_kernel.BDFState`; ``config``, a :class:`~.bdf_kernel.BDFConfig`), so many solvers
can be stacked and advanced in one compiled call (:mod:`.bdf_stack`).
"""

from __future__ import annotations

import copy
import time as _time
from dataclasses import dataclass

import numpy as np

from ..physics.residuals import model_number
from . import bdf_kernel as kernel
from .consistency import InconsistentState, consistent_state
from .ida import DAESolver
from .solver import OutputState, ResidualFn, SolverFailure, SolverStats
from .sparsity import jacobian_plan

__all__ = ["BDFSolver", "BDFHistory"]

#: IDA's first step in a hand-over window, τ.  Fixed, so that the window's trajectory does not
#: depend on the output times (IDA would pick 1e-3 of the distance to its first output), and
#: small, because the window opens where the step size collapsed (IDA then grows it 2x a step).
FALLBACK_FIRST_STEP = 1e-12

#: Stiff-decay threshold of the error test (:func:`~.bdf_kernel._step`): bound fractions whose
#: relaxation rate K has K·h above it are not error-tested in that step.  0 turns it off.
STIFF_KH = 1e4


@dataclass(frozen=True)
class BDFHistory:
    """What a :class:`BDFSolver` carries from step to step beyond (t, y, y') -- picklable
    copies, so that a solver resumed from them takes the same steps as the original.

    Attributes:
        state: a copy of the kernel's :class:`~.bdf_kernel.BDFState`.
        stats: outputs, restarts, wall time and IDA hand-overs so far.
        pending_status: a kernel status not yet handled (see ``BDFSolver.pending_status``).
        window: the IDA hand-over window in progress, as its start (t, y (n,), y' (n,)) and
            its end time, or None.  IDA objects do not pickle; a resumed solver re-runs the
            window from its start to t, which IDA does with the same internal steps.
    """

    state: kernel.BDFState
    stats: SolverStats
    pending_status: int
    window: tuple[float, np.ndarray, np.ndarray, float] | None


class BDFSolver(OutputState):
    """Variable-order (1–5) BDF with banded Newton matrices, compiled.

    Args: as :class:`~flagella_gym.numerics.ida.DAESolver` -- ``residual(t, y, yp, r, p)``
    one of the package's model residuals (see :mod:`flagella_gym.physics.residuals`), parameter
    vector ``params``, consistent start (t0, y0 (n,), yp0 (n,)),
    half-bandwidths, algebraic mask (n,), rtol, atol (scalar or (n,)), the mask (n,) of
    unknowns kept ≥ 0, and the steps allowed per :meth:`advance`.  The Jacobian's column
    groups come from the residual's structure (:func:`~.sparsity.jacobian_plan`), probed at
    ``structure_params`` (default ``params``; pass a set with every coupling on, see
    :meth:`flagella_gym.models.protocol.Model.structure_params`).  ``stiff_kh``: the stiff-decay
    threshold (default :data:`STIFF_KH`; 0 = off).
    """

    #: Simulated time (τ) integrated by IDA after a step-size collapse before BDF resumes.
    fallback_span = 0.001

    def __init__(self, residual: ResidualFn, params: np.ndarray, t0: float, y0: np.ndarray,
                 yp0: np.ndarray, *, lband: int, uband: int, algebraic: np.ndarray,
                 rtol: float = 1e-6, atol: float | np.ndarray = 1e-8,
                 nonnegative: np.ndarray | None = None, max_steps: int = 100_000,
                 structure_params: np.ndarray | None = None, stiff_kh: float | None = None):
        n = y0.shape[0]
        self.residual = residual
        self._model = model_number(residual)
        self.params = params
        self.lband, self.uband = int(lband), int(uband)
        self.plan = jacobian_plan(self._model, params if structure_params is None
                                  else structure_params, n, self.lband, self.uband)
        self.algebraic = np.asarray(algebraic, dtype=bool)
        self.nonnegative = (np.zeros(n, dtype=bool) if nonnegative is None
                            else np.asarray(nonnegative, dtype=bool))
        self.rtol = float(rtol)
        self.atol = np.broadcast_to(np.asarray(atol, dtype=float), (n,)).copy()
        self.config = kernel.BDFConfig(self._model, self.params, self.atol, self.rtol,
                                       self.algebraic, self.nonnegative, self.lband,
                                       self.uband, self.plan, int(max_steps),
                                       float(STIFF_KH if stiff_kh is None else stiff_kh))
        self.state = kernel.new_state(n, self.lband, self.uband)
        self.stats = SolverStats(extra={"ida_fallbacks": 0, "ida_resumes": 0,
                                        "fresh_restarts": 0})
        self._fallback: DAESolver | None = None
        self._ida_until: float | None = None     # end of the current IDA window
        self._window_start: tuple[float, np.ndarray, np.ndarray] | None = None
        # time of the last fresh restart after a collapse (_restart_fresh).  Not part of the
        # history: a second collapse there, before any accepted step, follows within the
        # same advance, so no snapshot can fall between the two.
        self._fresh_at: float | None = None
        #: Status of a kernel call made on this solver's state from outside (a batched
        #: driver); the next :meth:`advance` handles it as its own first kernel call would.
        self.pending_status = 0
        self._y, self._yp = np.empty(n), np.empty(n)
        self._y_next, self._yp_next = np.empty(n), np.empty(n)   # kernel output buffers
        self.restart(t0, y0, yp0)
        self.stats.restarts = 0

    # -- state ------------------------------------------------------------------------
    @property
    def max_steps(self) -> int:
        """Internal steps allowed per output."""
        return self.config.max_steps

    @max_steps.setter
    def max_steps(self, value: int) -> None:
        self.config = self.config._replace(max_steps=int(value))

    def statistics(self) -> dict:
        """Counters so far: outputs, restarts, wall time, steps, residual and Jacobian evals."""
        cnt = self.state.cnt
        stats = SolverStats(int(cnt[kernel.C_RES]), self.stats.outputs, self.stats.restarts,
                            self.stats.wall_time_s, dict(self.stats.extra))
        stats.add_counters({k: int(v) for k, v in zip(kernel.COUNTER_NAMES, cnt)})
        return stats.as_dict()

    # -- stepping ---------------------------------------------------------------------
    def advance(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Integrate to time ``t`` (> current time) and return views of ``(y, yp)`` there.

        Raises:
            SolverFailure: the integrator stopped before ``t``; the last output is kept.
        """
        if not t > self.t:
            raise ValueError(f"t must exceed the current time {self.t}, got {t}")
        start = _time.perf_counter()
        try:
            status = self._advance_to(float(t))
        finally:
            self.stats.wall_time_s += _time.perf_counter() - start
        self.finish(status, t)
        return self._y, self._yp

    def advance_many(self, times: np.ndarray, Y: np.ndarray) -> tuple[int, SolverFailure | None]:
        """Advance through the increasing ``times`` (k,), writing the state at each into the
        rows of ``Y`` (k, n); the same trajectory as :meth:`advance` per time, in far fewer
        Python calls.  Returns (rows written, the failure that stopped it or None)."""
        k = 0
        YP = np.empty_like(Y)
        while k < len(times):
            if not (self.pending_status or self.in_ida_window):
                start = _time.perf_counter()
                status, done = kernel.advance_outputs(self.config, self.state, times[k:],
                                                      Y[k:], YP[k:])
                self.stats.wall_time_s += _time.perf_counter() - start
                k += done
                self.stats.outputs += done
                if done:
                    self._y[:], self._yp[:] = Y[k - 1], YP[k - 1]
                    self.t = float(times[k - 1])
                if status == kernel.OK:
                    break
                self.pending_status = status    # handled by advance() as its own
            try:                                # an IDA window, or the failure above
                Y[k] = self.advance(float(times[k]))[0]
            except SolverFailure as failure:
                return k, failure
            k += 1
        return k, None

    @property
    def in_ida_window(self) -> bool:
        """True while IDA is integrating a hand-over window (see the module docstring)."""
        return self._ida_until is not None

    def _advance_to(self, t: float) -> int:
        """Kernel calls and IDA windows up to ``t``; the output goes to _y_next/_yp_next."""
        status, self.pending_status = self.pending_status, 0
        while True:
            if self._ida_until is not None:
                try:
                    if t <= self._ida_until:
                        self._y_next[:], self._yp_next[:] = self._fallback.advance(t)
                        np.maximum(self._y_next, 0.0, out=self._y_next, where=self.nonnegative)
                        return kernel.OK
                    y, yp = self._fallback.advance(self._ida_until)
                    self._reset_history(self._ida_until, y, yp)
                except SolverFailure as failure:
                    self._resume_after_window(failure)
            if not status:
                status = self._run_kernel(t)
            if status != kernel.STEP_TOO_SMALL:
                return status
            if not self._restart_fresh():
                self._open_ida_window()
            status = 0

    def _run_kernel(self, t: float) -> int:
        return kernel.advance(self.config, self.state, t, self._y_next, self._yp_next)

    def _restart_fresh(self) -> bool:
        """With stiff decay, answer a step-size collapse first with a fresh start of BDF at
        the last accepted step (a consistent y', order 1, a new Jacobian); True if done.

        A collapse right after a jump of the controls is often the step history's, not the
        solution's: the differences still describe the state before the jump, and the
        restarted BDF, with stiff decay and its floored first step, passes where IDA would
        spend thousands of steps (bang-bang actions at the widest spans,
        docs/wellposedness.md).  Only once per time: if BDF collapses again before
        accepting a step, the IDA window opens there.  The decision depends on the accepted
        steps alone, so chunked and one-piece runs stay identical.
        """
        t_int = float(self.state.sc[0][kernel.S_T])
        if self.config.stiff_kh <= 0.0 or self._fresh_at == t_int:
            return False
        self._fresh_at = t_int
        if not self._restart_consistent(*self._last_accepted()):
            return False
        self.stats.extra["fresh_restarts"] = self.stats.extra.get("fresh_restarts", 0) + 1
        return True

    def _last_accepted(self) -> tuple[float, np.ndarray, np.ndarray]:
        """(t, y (n,), y' (n,)) at the last accepted step, from the step polynomial."""
        t_int = float(self.state.sc[0][kernel.S_T])
        y, yp = np.empty_like(self._y), np.empty_like(self._y)
        kernel.interpolate(self.state.D, self.state.sc, t_int, y, yp)
        return t_int, y, yp

    def _restart_consistent(self, t: float, y: np.ndarray, yp: np.ndarray) -> bool:
        """A fresh step history at (t, y) (bound fractions clipped at 0) with y' and the
        algebraic unknowns made consistent; False, changing nothing, if there is no such
        state."""
        try:
            y, yp = consistent_state(self.residual, self.params, t,
                                     np.where(self.nonnegative, np.maximum(y, 0.0), y), yp,
                                     self.algebraic, self.lband, self.uband)
        except InconsistentState:
            return False
        self._reset_history(t, y, yp)
        return True

    def _open_ida_window(self) -> None:
        """Hand the next ``fallback_span`` τ, from the last accepted BDF step, to IDA.

        The window is fixed by that step alone, not by the output times, so chunked and
        one-piece runs stay identical; IDA's own outputs are interpolated too.
        """
        t_int, y_int, yp_int = self._last_accepted()
        self._start_window(t_int, y_int, yp_int, t_int + self.fallback_span)
        self.stats.extra["ida_fallbacks"] += 1

    def _resume_after_window(self, failure: SolverFailure) -> None:
        """IDA stopped inside its window: go on with BDF from the last step IDA took.

        Where a detachment front sweeps a flagellum whose other team is already detached
        (both n± ~ 1e-4 over many nodes, shear rates ~1e3/τ, a static-curvature jump at the
        spans' maxima), IDA can spend its whole step budget on one node's collapse after it
        has passed the others, while BDF with stiff decay, restarted there, passes the rest
        (docs/wellposedness.md).  The state IDA reached is made consistent (its y' comes
        from IDA's interpolant) and BDF restarts from it; the window ends there.  Re-raises
        ``failure`` if IDA made no progress in the window or no consistent state exists.
        """
        stopped = self._fallback.stopped_at
        if stopped is None or not stopped[0] > self._window_start[0]:
            raise failure
        if not self._restart_consistent(*stopped):
            raise failure
        self.stats.extra["ida_resumes"] = self.stats.extra.get("ida_resumes", 0) + 1

    def _start_window(self, t0: float, y0: np.ndarray, yp0: np.ndarray, until: float) -> None:
        """IDA at the consistent (t0, y0, y0'), integrating until ``until``."""
        if self._fallback is None:
            self._fallback = DAESolver(self.residual, self.params, t0, y0, yp0,
                                       lband=self.lband, uband=self.uband,
                                       algebraic=self.algebraic, rtol=self.rtol,
                                       atol=self.atol, nonnegative=self.nonnegative,
                                       max_steps=self.max_steps,
                                       first_step=FALLBACK_FIRST_STEP)
        else:
            self._fallback.restart(t0, y0, yp0)
        self._window_start = (t0, y0.copy(), yp0.copy())
        self._ida_until = until

    # -- history: observe without disturbing ------------------------------------------
    def history(self) -> BDFHistory:
        """Copies of the step history (with :attr:`t`, :attr:`y`, :attr:`yp` all a
        :meth:`resume` needs); taking them changes nothing in this solver."""
        window = (None if self._ida_until is None
                  else (*self._window_start, self._ida_until))
        return BDFHistory(self.state.copy(), copy.deepcopy(self.stats),
                          int(self.pending_status), window)

    def resume(self, history: BDFHistory) -> None:
        """Continue with ``history`` (taken from a solver at this solver's current t, y, y'),
        so that this solver steps exactly as that one goes on to do."""
        self.state.assign(history.state)
        self.stats = copy.deepcopy(history.stats)
        self.pending_status = history.pending_status
        self._ida_until = self._window_start = None
        if history.window is not None:
            t0, y0, yp0, until = history.window
            self._start_window(t0, y0, yp0, until)
            if self.t > t0:
                self._fallback.advance(self.t)

    def take_batched(self, state: kernel.BDFState, t: float, y: np.ndarray, yp: np.ndarray,
                     outputs: int, status: int, wall: float) -> None:
        """Continue from a batched kernel call (:mod:`.bdf_stack`): its ``state`` row, the
        output (y, y') at ``t`` after ``outputs`` outputs, a failed ``status`` that the next
        :meth:`advance` handles as its own first kernel call would, ``wall`` seconds."""
        self.state.assign(state)
        self._y[:], self._yp[:] = y, yp
        self.t = float(t)
        self.stats.outputs += outputs
        self.stats.wall_time_s += wall
        self.pending_status = status

    def finish(self, status: int, t: float) -> None:
        """Take over the output of a kernel call to ``t``."""
        if status != kernel.OK:
            raise SolverFailure(kernel.STATUS_MESSAGES[status],
                                float(self.state.sc[0][kernel.S_T]))
        self._y[:] = self._y_next
        self._yp[:] = self._yp_next
        self.t = float(t)
        self.stats.outputs += 1

    def restart(self, t: float, y: np.ndarray, yp: np.ndarray,
                params: np.ndarray | None = None) -> None:
        """Continue from the consistent state ``(t, y, yp)``, optionally with new ``params``.

        The step history is discarded (order 1, a fresh Jacobian), exactly as after a
        restore from a pickled state, so the two continue identically.
        """
        if params is not None:
            self.params[:] = params
        y = self._reset_history(t, y, yp)
        self._fresh_at = None       # as in a restored solver
        self._y[:] = y
        self._yp[:] = yp
        self.t = float(t)
        self.stats.restarts += 1

    def _reset_history(self, t: float, y: np.ndarray, yp: np.ndarray) -> np.ndarray:
        """Start a fresh step history at (t, y, y'); returns the (clipped) y used."""
        st = self.state
        y = np.array(y, dtype=float)
        y[self.nonnegative] = np.maximum(y[self.nonnegative], 0.0)
        for array in (st.D, st.fy, st.fyp, st.lu, st.piv, st.sc):   # the counters go on
            array[...] = 0
        st.D[0] = y
        st.D[1] = yp
        st.sc[0][kernel.S_T] = t
        st.sc[0][kernel.S_START] = True
        self.pending_status = 0
        self._ida_until = self._window_start = None
        return y
