"""The simulation driver: a stateful :class:`Simulation` (advance in chunks, change parameters,
snapshot and restore) for any registered model, and ``simulate`` for whole runs.

A run the solver cannot finish is returned, not raised: the Dataset holds everything up to the
failure with ``status = "failed"`` and the reason.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ..models import Model, get_model
from ..numerics.bdf import BDFHistory, BDFSolver
from ..numerics.ida import DAESolver
from ..numerics.solver import SolverFailure
from ..parameters import MotorParams, check_range
from .control_ramp import SWITCH_RAMP, PendingSwitch, ramp_stages, stage_ends
from .options import SolverOptions
from .results import make_dataset

__all__ = ["Simulation", "Snapshot", "simulate", "simulate_rd", "rd_solver", "output_times",
           "INTEGRATORS"]


#: Integrator classes by name (both take the same arguments; see SolverOptions).
INTEGRATORS = {"bdf": BDFSolver, "ida": DAESolver}


def output_times(t_end: float, save_every: float, t0: float = 0.0) -> np.ndarray:
    """Output grid t0 + k·save_every up to t_end inclusive, shape (n,) (n ≥ 1)."""
    check_range("t_end", t_end, low=t0, low_open=True)
    check_range("save_every", save_every, low=0.0, high=t_end - t0, low_open=True)
    count = int(math.floor((t_end - t0) / save_every + 1e-9))
    return t0 + save_every * np.arange(1, count + 1)


@dataclass(frozen=True)
class Snapshot:
    """Everything needed to continue a simulation exactly where it was (picklable).

    A snapshot holds the consistent state (t, y, y'), the body's lab pose and whatever else the
    body keeps (the decoupled swimmer's last velocity), and, for the compiled BDF integrator,
    its step history: a simulation restored from it takes the same steps as the original, bit
    for bit.  Without a history (IDA runs, cached limit-cycle states,
    :func:`~flagella_gym.simulation.limit_cycle.place`) a restore starts a fresh step history at
    (t, y, y').  A snapshot taken between :meth:`Simulation.set_params` and the next advance
    carries the state before that switch (``switch``), so the copy ramps it where the original
    would (:mod:`~flagella_gym.simulation.control_ramp`); ``ramped_switches`` is the count so far.
    """

    model: str
    params: MotorParams
    options: SolverOptions
    t: float
    y: np.ndarray
    yp: np.ndarray
    pose: np.ndarray  # lab pose (x0, y0, θ0) of the base point and head angle
    history: BDFHistory | None = None
    body: Any = None  # the body's own saved state (Body.save)
    switch: PendingSwitch | None = None  # a switch the next advance may still ramp
    ramped_switches: int = 0


def _solver(model: Model, params: MotorParams, options: SolverOptions, t: float,
            y: np.ndarray, yp: np.ndarray) -> BDFSolver | DAESolver:
    points = options.points
    extra = ({"structure_params": model.structure_params(points),
              "stiff_kh": options.stiff_decay}
             if options.integrator == "bdf" else {})
    return INTEGRATORS[options.integrator](
        model.residual, model.pack_params(params, points), t, y, yp, lband=model.lband,
        uband=model.uband, algebraic=model.algebraic_mask(points), rtol=options.rtol,
        atol=model.atol(points, options.atol_shape, options.atol_motors, options.atol_forces),
        nonnegative=model.motor_mask(points), max_steps=options.max_steps, **extra)


def _reason(failure: Exception) -> str:
    """A failure's reason without the 'solver failed at t = …' prefix."""
    return getattr(failure, "reason", str(failure))


def _check_params(model: Model, params: MotorParams) -> None:
    if not isinstance(params, model.params_type):
        raise ValueError(f"model {model.name!r} needs {model.params_type.__name__}, "
                         f"got {type(params).__name__}")


class Simulation:
    """One swimmer (or head-frame flagellum), integrated in chunks: a model, its body and an
    integrator (:mod:`flagella_gym.models`).

    Args:
        model: a registered model name ("rd", "chemoeh", "decoupled", ...).
        params: the model's parameters (:class:`MotorParams`, or :class:`SwimmerParams` for
            the swimmers).
        options: discretisation and tolerances.
        snapshot: continue from a :meth:`snapshot` instead of the paper's start.
        pose: initial (x0, y0, θ0) of the base/head for a fresh swimmer (lab frame).
    """

    def __init__(self, model: str, params: MotorParams, options: SolverOptions = SolverOptions(),
                 snapshot: Snapshot | None = None,
                 pose: tuple[float, float, float] = (0.0, 0.0, 0.0)):
        self._model = get_model(model)
        _check_params(self._model, params)
        self.model = model
        self.params = params
        self.options = options
        self.body = self._model.new_body(params)
        if snapshot is not None:
            t, y, yp = snapshot.t, snapshot.y, snapshot.yp
            self.body.load(snapshot.pose, snapshot.body)
        else:
            t = 0.0
            y = self._model.start(params, options.points)
            self.body.place_start(y, np.array(pose, dtype=float))
            y, yp = self._consistent(t, y, np.zeros_like(y), params)
        self._solver = _solver(self._model, params, options, t, y, yp)
        if snapshot is not None and snapshot.history is not None:
            self._solver.resume(snapshot.history)
        # the last set_params' state before it, until an advance consumes it (control_ramp)
        self._switch = None if snapshot is None else snapshot.switch
        self._ramped_switches = 0 if snapshot is None else snapshot.ramped_switches

    # -- state -------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Current time, τ."""
        return self._solver.t

    @property
    def solver(self) -> BDFSolver | DAESolver:
        """The integrator (for inspection and the batched driver)."""
        return self._solver

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the current (y, y')."""
        return self._solver.y, self._solver.yp

    @property
    def pose(self) -> np.ndarray:
        """Base position and head angle (x0, y0, θ0), shape (3,)."""
        return self.body.pose(self._solver.y)

    def fields(self) -> dict[str, np.ndarray]:
        """Named fields of the current state (arrays (m,) and scalars), lab frame if swimming."""
        ds_fields = self._fields(self._solver.y[None, :], self.pose[None, :])
        return {k: v[0] for k, v in ds_fields.items()}

    def sensed(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """γ, n⁺, n⁻ at nodes ``index`` (K,), each (K,) (the env's sensors): read from the
        state's unknowns, which every body leaves as they are (the full :meth:`fields`, with
        the shear rate and the lab centreline, cost a tenth of a decoupled env step)."""
        unpack = getattr(self._model, "unpack", None)   # optional (models.protocol.Model)
        f = self.fields() if unpack is None else unpack(self._solver.y)
        return {k: f[k][index] for k in ("gamma", "n_plus", "n_minus")}

    def statistics(self) -> dict:
        """The integrator's counters, and ``ramped_switches``: parameter switches that had to
        be ramped (:mod:`~flagella_gym.simulation.control_ramp`)."""
        return {**self._solver.statistics(), "ramped_switches": self._ramped_switches}

    # -- stepping ----------------------------------------------------------------------
    def advance(self, t: float) -> None:
        """Integrate to time ``t``.  Raises :class:`SolverFailure` (state kept at the last
        good time) if the solver cannot get there.

        The first advance after :meth:`set_params` that fails is made once more from the
        state before the switch, with the switch ramped
        (:mod:`~flagella_gym.simulation.control_ramp`);
        it raises only if that fails too, leaving the simulation where the ramp stopped, at
        the parameters of the stage it was in (``params`` says which).
        """
        switch, self._switch = self._switch, None
        try:
            self.body.advance(self._solver, t)
        except (SolverFailure, RuntimeError) as failure:  # RuntimeError: a solver's own errors
            if switch is None:
                raise
            self._ramp_switch(switch, t, failure)

    def try_advance(self, t: float) -> str:
        """:meth:`advance` to ``t``; returns '' or, if the solver could not get there, the
        reason (the state is kept at the last good time)."""
        try:
            self.advance(t)
        except (SolverFailure, RuntimeError) as exc:  # RuntimeError: a solver's own errors
            return str(exc)
        return ""

    def forget_switch(self) -> None:
        """The interval after the last :meth:`set_params` was integrated outside
        :meth:`advance` (by the batched driver): the switch can no longer be ramped."""
        self._switch = None

    def ramp_params(self, params: MotorParams, t: float, ramp: float = SWITCH_RAMP) -> None:
        """Switch to ``params`` gradually and integrate to ``t``: :data:`~flagella_gym.
        control_ramp.RAMP_STAGES` equal stages over ``ramp`` τ (at most half the interval),
        then ``params`` held.  What :meth:`advance` falls back to when an instantaneous switch
        fails (a ramp asked for is not counted in ``ramped_switches``); raises
        SolverFailure."""
        _check_params(self._model, params)
        check_range("t", t, low=self.t, low_open=True)
        self._switch = None
        self._ramp(self.params, params, self.t, t, ramp)

    def _ramp(self, before: MotorParams, after: MotorParams, t_switch: float,
              t: float, ramp: float = SWITCH_RAMP) -> None:
        """From ``before`` (the parameters now) to ``after`` in stages ending at
        :func:`~flagella_gym.simulation.control_ramp.stage_ends`, then ``after`` held to ``t``
        (τ)."""
        for stage, t_stage in zip(ramp_stages(before, after), stage_ends(t_switch, t, ramp)):
            self._apply_params(stage)
            self.body.advance(self._solver, float(t_stage))
        if self.t < t:
            self.body.advance(self._solver, t)

    def _ramp_switch(self, switch: PendingSwitch, t: float, failure: Exception) -> None:
        """Back to ``switch``'s state, then the switch to the current parameters ramped and
        on to ``t``; raises SolverFailure naming both attempts if the ramp fails too."""
        target = self.params
        # the state before the switch; the ramp's first stage makes it consistent with its own
        # parameters, as set_params does for an instantaneous switch
        self._solver.restart(switch.t, switch.y, switch.yp)
        self.body.load(switch.pose, switch.body)
        try:
            self._ramp(switch.params, target, switch.t, t)
        except (SolverFailure, RuntimeError) as again:
            ramp = stage_ends(switch.t, t)[-1] - switch.t
            raise SolverFailure(f"{_reason(failure)}; again with the switch ramped over "
                                f"{ramp:.3g} τ: {_reason(again)}",
                                getattr(again, "t", self.t)) from again
        self._ramped_switches += 1

    def set_params(self, params: MotorParams) -> None:
        """Continue with new parameters (e.g. μa, Sp or C changed by a controller).

        The differential state (shape, motors, pose) is kept; internal forces and rates are
        made consistent with the new parameters before the solver restarts.  The state before
        the switch is kept until the next :meth:`advance`, which ramps the switch if the
        solver cannot make it at once (:mod:`~flagella_gym.simulation.control_ramp`).
        """
        _check_params(self._model, params)
        # the state to go back to: the one before the first change since the last advance
        before = self._switch
        if before is None and params != self.params:
            y, yp = self.state
            before = PendingSwitch(self.t, y, yp, self.pose, self.body.save(), self.params)
        self._apply_params(params)
        self._switch = before

    def _apply_params(self, params: MotorParams) -> None:
        """Restart the solver at the current state made consistent with ``params``."""
        y, yp = self._consistent(self.t, self._solver.y, self._solver.yp, params)
        self._solver.restart(self.t, y, yp, self._model.pack_params(params, self.options.points))
        self.params = params
        self.body.set_params(params)

    def _consistent(self, t: float, y: np.ndarray, yp: np.ndarray,
                    params: MotorParams) -> tuple[np.ndarray, np.ndarray]:
        return self._model.consistent(t, y, yp, params, self.options.points)

    # -- snapshots ---------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """A picklable copy of the current state, taken without disturbing this simulation.

        With the BDF integrator the step history travels with the snapshot: this simulation
        and every copy restored from it continue bit for bit identically, and this one exactly
        as it would have without the snapshot.  IDA's history cannot be copied, so an IDA run
        restarts its solver here (original and copies then continue identically, but the
        original's trajectory differs from an untouched twin's at the solver's tolerance).
        """
        y, yp = self.state
        history = self._solver.history()
        if history is None:
            self.restart()
        return Snapshot(self.model, self.params, self.options, self.t, y, yp, self.pose,
                        history, self.body.save(), self._switch, self._ramped_switches)

    def restart(self) -> None:
        """Discard the integrator's step history and continue from the current (t, y, y'),
        as a simulation restored from a history-free snapshot does."""
        y, yp = self.state
        self._solver.restart(self.t, y, yp)
        self.body.load(self.pose, None)  # caches recomputed from the restarted state

    @classmethod
    def restore(cls, snapshot: Snapshot) -> "Simulation":
        """A new simulation continuing from ``snapshot``."""
        return cls(snapshot.model, snapshot.params, snapshot.options, snapshot=snapshot)

    # -- whole runs --------------------------------------------------------------------
    def run(self, t_end: float, save_every: float = 0.01) -> xr.Dataset:
        """Advance to ``t_end`` saving every ``save_every``; returns the result Dataset."""
        t_start = self.t
        times = output_times(t_end, save_every, t_start)
        start = _time.perf_counter()
        if self.body.steps_with_solver and self._switch is None:
            # the integrator alone moves the state: one call for all outputs
            states = np.empty((len(times) + 1, self._solver.y.size))
            states[0] = self._solver.y
            count, failure = self._solver.advance_many(times, states[1:])
            done, states = np.concatenate([[t_start], times[:count]]), states[:count + 1]
            poses = np.array([self.body.pose(y) for y in states])
        else:   # output by output: a body beside the integrator, or a switch to ramp if need be
            done, states, poses, failure = self._advance_through(times)
        reason, t_fail = (failure.reason, failure.t) if failure else ("", math.nan)
        wall = _time.perf_counter() - start
        s = np.linspace(0.0, 1.0, self.options.points)
        fields = self._fields(np.asarray(states), np.asarray(poses))
        series = {k: fields.pop(k) for k in list(fields) if fields[k].ndim == 1}
        attrs = {"model": self.model, **self.params.as_dict(), "points": self.options.points,
                 "rtol": self.options.rtol, "atol_shape": self.options.atol_shape,
                 "atol_motors": self.options.atol_motors,
                 "integrator": self.options.integrator, "t_end": t_end,
                 "save_every": save_every, "status": "failed" if reason else "completed",
                 "failure_reason": reason, "failure_time": t_fail, "wall_time_s": wall,
                 **{f"solver_{k}": v for k, v in self.statistics().items()}}
        return make_dataset(np.asarray(done), s, fields, attrs, series)

    def _advance_through(self, times: np.ndarray) -> tuple[list, list, list,
                                                           SolverFailure | None]:
        """Advance output by output (a body that moves beside the integrator)."""
        done, states, poses = [self.t], [self._solver.y], [self.pose]
        for t in times:
            try:
                self.advance(float(t))
            except SolverFailure as exc:
                return done, states, poses, exc
            done.append(self.t)
            states.append(self._solver.y)
            poses.append(self.pose)
        return done, states, poses, None

    def _fields(self, states: np.ndarray, poses: np.ndarray) -> dict[str, np.ndarray]:
        s = np.linspace(0.0, 1.0, self.options.points)
        return self.body.to_lab(self._model.fields(states, self.params, s), poses)


def simulate(model: str, params: MotorParams, t_end: float = 100.0, *,
             options: SolverOptions = SolverOptions(), save_every: float = 0.01) -> xr.Dataset:
    """Simulate ``model`` from the paper's start (t = 0) to ``t_end``; see :class:`Simulation`."""
    return Simulation(model, params, options).run(t_end, save_every)


def simulate_rd(params: MotorParams, t_end: float = 100.0, *,
                options: SolverOptions = SolverOptions(), save_every: float = 0.01,
                initial: tuple[np.ndarray, np.ndarray] | None = None) -> xr.Dataset:
    """Simulate the RD model; ``initial`` = consistent (y, y') to start from instead."""
    if initial is None:
        return simulate("rd", params, t_end, options=options, save_every=save_every)
    snap = Snapshot("rd", params, options, 0.0, initial[0], initial[1], np.zeros(3))
    return Simulation.restore(snap).run(t_end, save_every)


def rd_solver(params: MotorParams,
              options: SolverOptions = SolverOptions()) -> BDFSolver | DAESolver:
    """A bare solver for the RD model at the paper's start (for low-level use)."""
    return Simulation("rd", params, options).solver
