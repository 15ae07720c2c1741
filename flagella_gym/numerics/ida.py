"""A chunk-wise driver around SUNDIALS IDA (scikits-odes 3.0) for banded index-1 DAEs.

The models in :mod:`flagella_gym.physics` hand over a compiled residual
``residual(t, y, yp, r, p)`` (``p`` a float64 parameter vector the residual reads on every
call) and the half-bandwidths of their Jacobian.  :class:`DAESolver` owns one IDA object for
its whole life and offers what simulations and environments need:

* :meth:`DAESolver.advance` -- integrate to a time and return ``(y, yp)`` there;
* :meth:`DAESolver.restart` -- jump to a given consistent state (new parameters, a restored
  snapshot); implemented with ``reinit_IC`` because a second ``init_step`` leaks memory;
* :attr:`DAESolver.stats` -- residual evaluations, outputs and wall time.

Why band: with unknowns interleaved per arclength node the Jacobian is narrow, and IDA's
difference-quotient band Jacobian then costs ``lband + uband + 1`` residual calls.  (In
scikits-odes 3.0 a user Jacobian is only used by the dense solver.)  Failures raise
:class:`SolverFailure` with IDA's own message, never return NaN.
"""

from __future__ import annotations

import time as _time

import numpy as np
from scikits.odes.sundials.ida import IDA

from .ida_stats import ida_counters
from .solver import OutputState, ResidualFn, SolverFailure, SolverStats

__all__ = ["DAESolver", "SolverFailure", "SolverStats"]


class DAESolver(OutputState):
    """IDA with a banded Jacobian, advanced in chunks.

    Args:
        residual: compiled ``residual(t, y, yp, r, p)``; writes r (shape (n,)) in place.
        params: float64 vector ``p`` passed to every residual call.  The solver keeps a
            reference; change it only through :meth:`restart`, with a consistent state.
        t0: start time.
        y0, yp0: consistent initial state, shape (n,).
        lband, uband: lower / upper half-bandwidth of dF/dy + c dF/dyp.
        algebraic: boolean mask (n,) of the algebraic unknowns.
        rtol, atol: IDA tolerances (atol scalar or shape (n,)).
        nonnegative: optional boolean mask (n,) of unknowns IDA must keep ≥ 0 (it shortens
            a step that would make one negative).
        max_steps: internal steps allowed per :meth:`advance` output.
        first_step: size of the first step after every (re)start, τ; 0 lets IDA choose it
            from the distance to the first output (which then shapes the trajectory).
        max_conv_fails: Newton convergence failures allowed within one step (each cuts the
            step by 4).  IDA's default, 10, gives up where a motor team's detachment runs
            away (rates ~1e14/τ, e.g. right after a jump of C or μa): from a step of ~1e-5 τ
            ten cuts reach only ~1e-11 τ, short of the steps that resolve it.  Measured on
            2000 bang-bang env steps at the default spans (0.1 τ each, all three actions):
            27 solver failures with 10, none with 1000.  A run that never needs more than
            ten is unchanged.
    """

    def __init__(self, residual: ResidualFn, params: np.ndarray, t0: float, y0: np.ndarray,
                 yp0: np.ndarray, *, lband: int, uband: int, algebraic: np.ndarray,
                 rtol: float = 1e-6, atol: float | np.ndarray = 1e-8,
                 nonnegative: np.ndarray | None = None, max_steps: int = 100_000,
                 first_step: float = 0.0, max_conv_fails: int = 1000):
        self.params = params
        self.stats = SolverStats()
        self._residual = residual
        n = y0.shape[0]
        self._y = np.empty(n)
        self._yp = np.empty(n)

        def resfn(t: float, y: np.ndarray, yp: np.ndarray, r: np.ndarray) -> int:
            self.stats.residual_calls += 1
            try:
                residual(t, y, yp, r, self.params)
            except ArithmeticError:   # never hand IDA a half-written residual: stop cleanly
                return -1
            return 0

        self._nonnegative = nonnegative
        y0 = self._clip(np.array(y0, dtype=float))
        options: dict = {}
        if nonnegative is not None and np.any(nonnegative):
            # Full-length constraints_type (scikits-odes 3.0 mishandles constraints_idx);
            # SUNDIALS rejects an all-zero one ("illegal values"), so none without constraints.
            options["constraints_type"] = np.where(nonnegative, 1.0, 0.0)
        if first_step > 0.0:
            options["first_step_size"] = float(first_step)
        self._ida = IDA(resfn, linsolver="band", lband=int(lband), uband=int(uband),
                        rtol=float(rtol), atol=atol, max_steps=int(max_steps),
                        max_conv_fails=int(max_conv_fails),
                        algebraic_vars_idx=np.flatnonzero(algebraic),
                        exclude_algvar_from_error=True, old_api=False, **options)
        # init_step once; later restarts use reinit_IC (see module docstring).
        sol = self._ida.init_step(float(t0), np.array(y0, dtype=float), np.array(yp0, dtype=float))
        if sol.flag < 0:
            raise SolverFailure(str(sol.message), float(t0))
        self.t = float(t0)
        self._y[:] = y0
        self._yp[:] = yp0
        self._last_output = (self._y.copy(), self._yp.copy())
        #: (t, y (n,), y' (n,)) of IDA's last internal step when an advance failed (the
        #: solution there, y' from IDA's interpolant, so not necessarily consistent), or None.
        self.stopped_at: tuple[float, np.ndarray, np.ndarray] | None = None
        self._n = n

    def statistics(self) -> dict:
        """Counters so far: residual calls, outputs, wall time and IDA's step statistics."""
        stats = SolverStats(self.stats.residual_calls, self.stats.outputs, self.stats.restarts,
                            self.stats.wall_time_s, dict(self.stats.extra))
        stats.add_counters(ida_counters(self._ida, self._n))
        return stats.as_dict()

    def _clip(self, y: np.ndarray) -> np.ndarray:
        """Clip constrained unknowns at 0: IDA may leave them a tolerance below, but rejects
        such a state when (re)initialised."""
        if self._nonnegative is not None:
            y[self._nonnegative] = np.maximum(y[self._nonnegative], 0.0)
        return y

    def advance(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Integrate to time ``t`` (> current time) and return views of ``(y, yp)`` there.

        Raises:
            SolverFailure: IDA stopped before ``t``; the solver keeps the last good state.
        """
        if not t > self.t:
            raise ValueError(f"t must exceed the current time {self.t}, got {t}")
        start = _time.perf_counter()
        try:
            sol = self._ida.step(float(t), self._y, self._yp)
        finally:
            self.stats.wall_time_s += _time.perf_counter() - start
        if sol.flag < 0 or not np.all(np.isfinite(self._y)):
            reason = str(sol.message) if sol.flag < 0 else "non-finite state"
            t_fail = float(sol.errors.t) if sol.errors.t is not None else self.t
            # IDA has written the solution at its last step (t_fail) into the buffers: keep it
            # as ``stopped_at`` and hand out the last output again.
            self.stopped_at = None
            if np.all(np.isfinite(self._y)) and np.all(np.isfinite(self._yp)):
                self.stopped_at = (t_fail, self._y.copy(), self._yp.copy())
            self._y[:], self._yp[:] = self._last_output
            raise SolverFailure(reason, t_fail)
        self._last_output = (self._y.copy(), self._yp.copy())
        self.t = float(sol.values.t)
        self.stats.outputs += 1
        return self._y, self._yp

    def history(self) -> None:
        """None: an IDA object's step history cannot be copied (it does not pickle), so a
        snapshot of an IDA run restarts it (see :meth:`Simulation.snapshot
        <flagella_gym.simulation.Simulation.snapshot>`)."""
        return None

    def restart(self, t: float, y: np.ndarray, yp: np.ndarray,
                params: np.ndarray | None = None) -> None:
        """Continue from the consistent state ``(t, y, yp)``, optionally with new ``params``."""
        if params is not None:
            self.params[:] = params
        self.stats.add_counters(ida_counters(self._ida, self._n))
        self._y[:] = self._clip(np.array(y, dtype=float))
        self._yp[:] = yp
        # reinit_IC wraps the arrays it is given without copying until IDAReInit runs,
        # so pass private copies.
        self._ida.reinit_IC(float(t), self._y.copy(), self._yp.copy())
        self._last_output = (self._y.copy(), self._yp.copy())
        self.stopped_at = None
        self.t = float(t)
        self.stats.restarts += 1
