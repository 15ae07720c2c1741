"""Simulation drivers: run a model on IDA and collect its output as a Dataset.

``simulate_rd`` is the RD entry point.  A run that IDA cannot finish is returned, not raised:
the Dataset holds everything up to the failure with ``status = "failed"`` and the reason.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, replace

import numpy as np
import xarray as xr

from .numerics.ida import DAESolver, SolverFailure
from .parameters import MotorParams, check_range
from .physics import rd
from .results import head_frame_centreline, make_dataset

__all__ = ["SolverOptions", "simulate_rd", "rd_solver", "collect", "output_times"]


@dataclass(frozen=True)
class SolverOptions:
    """Discretisation and tolerances.

    Attributes:
        points: arclength nodes m (≥ 5); the paper uses 101.
        rtol: IDA relative tolerance, (0, 0.1).
        atol_shape: absolute tolerance on angles γ, θ (rad).
        atol_motors: absolute tolerance on the bound fractions n±.  Motor populations switch
            within ~1e-4 τ as a detachment front passes a node; controlling their error far
            below what moves γ costs steps without changing the beat (see the bench).
        max_steps: internal steps allowed between two outputs.
    """

    points: int = 101
    rtol: float = 1e-6
    atol_shape: float = 1e-8
    atol_motors: float = 1e-6
    max_steps: int = 200_000

    def __post_init__(self) -> None:
        if not isinstance(self.points, (int, np.integer)) or self.points < 5:
            raise ValueError(f"points must be an integer in [5, inf), got {self.points!r}")
        check_range("rtol", self.rtol, low=0.0, high=0.1, low_open=True, high_open=True)
        check_range("atol_shape", self.atol_shape, low=0.0, low_open=True)
        check_range("atol_motors", self.atol_motors, low=0.0, low_open=True)

    def replace(self, **changes) -> "SolverOptions":
        return replace(self, **changes)


def _rd_atol(options: SolverOptions) -> np.ndarray:
    atol = np.empty((options.points, rd.NV))
    atol[:, 0] = options.atol_shape
    atol[:, 1:] = options.atol_motors
    return atol.ravel()


def rd_solver(params: MotorParams, options: SolverOptions = SolverOptions(),
              y0: np.ndarray | None = None, yp0: np.ndarray | None = None,
              t0: float = 0.0) -> DAESolver:
    """An IDA solver for the RD model, from the paper's initial state unless (y0, yp0) given."""
    if y0 is None:
        y0, yp0 = rd.initial_state(params, options.points)
    return DAESolver(rd.residual, rd.pack_params(params, options.points), t0, y0, yp0,
                     lband=rd.LOWER_BANDWIDTH, uband=rd.UPPER_BANDWIDTH,
                     algebraic=rd.algebraic_mask(options.points), rtol=options.rtol,
                     atol=_rd_atol(options), nonnegative=rd.motor_mask(options.points),
                     max_steps=options.max_steps)


def output_times(t_end: float, save_every: float, t0: float = 0.0) -> np.ndarray:
    """Output grid t0 + k·save_every up to t_end inclusive, shape (n,) (n ≥ 1)."""
    check_range("t_end", t_end, low=t0, low_open=True)
    check_range("save_every", save_every, low=0.0, high=t_end - t0, low_open=True)
    count = int(math.floor((t_end - t0) / save_every + 1e-9))
    return t0 + save_every * np.arange(1, count + 1)


def collect(solver: DAESolver, times: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, str, float]:
    """Advance ``solver`` through ``times`` and stack the states, starting with the current one.

    Returns (times_done (k+1,), states (k+1, N), failure reason or "", failure time or NaN);
    a solver failure stops the collection but is not raised.
    """
    done_times, states = [solver.t], [solver.y]
    for t in times:
        try:
            y, _ = solver.advance(float(t))
        except SolverFailure as failure:
            return np.array(done_times), np.array(states), failure.reason, failure.t
        done_times.append(solver.t)
        states.append(y.copy())
    return np.array(done_times), np.array(states), "", math.nan


def simulate_rd(params: MotorParams, t_end: float = 100.0, *,
                options: SolverOptions = SolverOptions(), save_every: float = 0.01,
                initial: tuple[np.ndarray, np.ndarray] | None = None) -> xr.Dataset:
    """Simulate the RD model from t = 0 to ``t_end`` (τ), saving every ``save_every``.

    Returns a Dataset (see :mod:`flagella_gym.results`) with ``gamma``, ``n_plus``,
    ``n_minus``, ``shear_rate`` and the head-frame centreline ``x``, ``y``.
    """
    times = output_times(t_end, save_every)
    start = _time.perf_counter()
    y0, yp0 = initial if initial is not None else rd.initial_state(params, options.points)
    solver = rd_solver(params, options, y0, yp0)
    done_times, states, reason, t_fail = collect(solver, times)
    wall = _time.perf_counter() - start
    fields = rd.unpack(states)
    fields["shear_rate"] = rd.shear_rate(fields["gamma"], fields["n_plus"], fields["n_minus"],
                                         params)
    s = np.linspace(0.0, 1.0, options.points)
    x, yy = head_frame_centreline(fields["gamma"], s)
    attrs = {"model": "rd", **params.as_dict(), **_options_attrs(options),
             "t_end": t_end, "save_every": save_every,
             "status": "failed" if reason else "completed", "failure_reason": reason,
             "failure_time": t_fail, "wall_time_s": wall,
             **{f"solver_{k}": v for k, v in solver.statistics().items()}}
    return make_dataset(done_times, s, {**fields, "x": x, "y": yy}, attrs)


def _options_attrs(options: SolverOptions) -> dict:
    return {"points": options.points, "rtol": options.rtol, "atol_shape": options.atol_shape,
            "atol_motors": options.atol_motors}
