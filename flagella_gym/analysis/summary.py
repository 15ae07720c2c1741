"""One-call summaries of a result Dataset (used by the CLI, benchmarks and sweeps)."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .modes import FundamentalMode, fundamental_mode, phase_drop, tip_amplitude, wave_direction

__all__ = ["limit_cycle", "mode_of", "summarize", "summarize_with_mode"]


def limit_cycle(ds: xr.Dataset, variable: str = "gamma", discard: float = 0.5) -> xr.DataArray:
    """The part of ``ds[variable]`` after the first ``discard`` fraction of the run."""
    t = ds["time"].values
    t_start = t[0] + discard * (t[-1] - t[0])
    return ds[variable].sel(time=slice(t_start, None))


def mode_of(ds: xr.Dataset, variable: str = "gamma", discard: float = 0.5) -> FundamentalMode:
    """Fundamental mode of ``variable`` over the limit-cycle part of the run."""
    part = limit_cycle(ds, variable, discard)
    return fundamental_mode(part.values, part["time"].values)


def summarize(ds: xr.Dataset, discard: float = 0.5) -> dict:
    """JSON-ready summary: beat frequency, tip amplitude, wave direction, status, solver stats.

    Frequencies are per τ.  The analysis window is the run after its first ``discard``
    fraction; a failed or too short run reports NaN measures.
    """
    return summarize_with_mode(ds, discard)[0]


def summarize_with_mode(ds: xr.Dataset,
                        discard: float = 0.5) -> tuple[dict, FundamentalMode | None]:
    """:func:`summarize` and the fundamental mode it measured (None without a beat), for
    callers that store the mode too (the mode's FFT is most of a summary's cost)."""
    fm = None
    out: dict = {"model": ds.attrs.get("model", ""), "status": ds.attrs.get("status", ""),
                 "t_end_reached": float(ds["time"].values[-1])}
    if ds.attrs.get("failure_reason"):
        out["failure_reason"] = ds.attrs["failure_reason"]
        out["failure_time"] = float(ds.attrs.get("failure_time", math.nan))
    part = limit_cycle(ds, "gamma", discard)
    measures = dict(beat_frequency=math.nan, angular_frequency=math.nan, period=math.nan,
                    tip_amplitude=math.nan, wave_direction="unknown", phase_drop=math.nan)
    if part.sizes["time"] >= 8 and float(np.ptp(part.values)) > 0:
        fm = fundamental_mode(part.values, part["time"].values)
        measures.update(beat_frequency=fm.frequency, angular_frequency=fm.omega,
                        period=fm.period, tip_amplitude=tip_amplitude(part.values),
                        wave_direction=wave_direction(fm.mode), phase_drop=phase_drop(fm.mode))
    out.update(measures)
    for name in ("n_plus", "n_minus"):
        if name in ds:
            out[f"{name}_range"] = [float(ds[name].min()), float(ds[name].max())]
    out["wall_time_s"] = float(ds.attrs.get("wall_time_s", math.nan))
    out["solver"] = {k[len("solver_"):]: _plain(v) for k, v in ds.attrs.items()
                     if k.startswith("solver_")}
    return out, fm


def _plain(value):
    """numpy scalars -> Python numbers for JSON."""
    return value.item() if hasattr(value, "item") else value
