"""Opt-in early stop of a sweep run: stop once its fundamental mode has converged.

The paper's runs are 100 τ, analysed over their second half; most beats settle onto their
limit cycle long before.  With ``early_stop = true`` in a spec (off by default: the paper's
100 τ stays the default) a run is advanced in pieces -- first to :data:`FIRST_CHECK` τ, then
every :data:`CHECK_EVERY` τ -- and after each piece the fundamental mode of the run so far
(second half, as the final analysis takes it) is compared with the previous piece's: the run
stops when R² between them ≥ :data:`R2_CONVERGED` and the frequencies agree to
:data:`FREQUENCY_TOLERANCE` (relative).  The integrator's steps do not depend on output times, so a
stopped run is the 100 τ run's trajectory cut short (its outputs agree to rounding: each
piece rebuilds its output times from its own start).
A run without a beat, or one that fails, goes on as it would (or stops with its failure).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..analysis.modes import fundamental_mode, r_squared
from ..analysis.summary import limit_cycle

__all__ = ["run_until_converged", "FIRST_CHECK", "CHECK_EVERY", "R2_CONVERGED",
           "FREQUENCY_TOLERANCE"]

FIRST_CHECK = 40.0
CHECK_EVERY = 10.0
R2_CONVERGED = 0.9999
FREQUENCY_TOLERANCE = 1e-3


def _mode(ds: xr.Dataset):
    """The fundamental mode of γ over the second half of ``ds`` (None without a beat)."""
    part = limit_cycle(ds, "gamma", 0.5)
    if part.sizes["time"] < 8 or not float(np.ptp(part.values)) > 0:
        return None
    return fundamental_mode(part.values, part["time"].values)


def _join(pieces: list[xr.Dataset]) -> xr.Dataset:
    """Pieces of one run (each starting at the previous one's last time) as one Dataset, with
    the last piece's attributes and the summed wall time."""
    parts = [pieces[0]] + [p.isel(time=slice(1, None)) for p in pieces[1:]]
    out = xr.concat(parts, dim="time", data_vars="minimal", coords="minimal",
                    compat="override", combine_attrs="override")
    out.attrs = dict(pieces[-1].attrs)
    out.attrs["wall_time_s"] = float(sum(p.attrs["wall_time_s"] for p in pieces))
    return out


def run_until_converged(sim, t_end: float, save_every: float) -> xr.Dataset:
    """Advance Simulation ``sim`` toward ``t_end`` in pieces until its mode has converged
    (module docstring); the Dataset carries ``early_stop_time`` (τ; NaN if it ran to t_end)."""
    pieces: list[xr.Dataset] = []
    previous = None
    t = float(sim.t)
    while t < t_end - 1e-12:
        t_next = min(t_end, max(FIRST_CHECK, t + CHECK_EVERY))
        pieces.append(sim.run(t_next, save_every))
        t = t_next
        if pieces[-1].attrs["status"] != "completed":
            break
        current = _mode(_join(pieces)) if t < t_end else None
        if (current is not None and previous is not None
                and r_squared(previous.mode, current.mode) >= R2_CONVERGED
                and abs(current.frequency - previous.frequency)
                <= FREQUENCY_TOLERANCE * abs(previous.frequency)):
            out = _join(pieces)
            out.attrs["early_stop_time"] = t
            out.attrs["t_end"] = t_end   # the run's, not the last piece's
            return out
        previous = current
    out = _join(pieces)
    out.attrs["early_stop_time"] = float("nan")
    out.attrs["t_end"] = t_end
    return out
