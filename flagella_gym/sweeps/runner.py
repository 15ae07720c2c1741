"""One sweep run, as a worker executes it: simulate, analyse, write its files, return a record.

Everything a run can raise is caught and turned into a ``failed`` record with its reason, so a
bad grid point never stops a sweep.
"""

from __future__ import annotations

import math
import os
import time
import traceback
from typing import Any

import numpy as np

from .spec import Run
from .store import SweepStore, atomic_write

__all__ = ["execute", "simulate_run"]


def simulate_run(run: Run):
    """The run's labelled arrays (xarray.Dataset): to ``t_end``, or with ``early_stop`` until
    its fundamental mode has converged (:mod:`.early_stop`)."""
    from ..simulation import Simulation, SolverOptions, simulate
    options = SolverOptions(points=run.points, rtol=run.rtol)
    if run.early_stop:
        from .early_stop import run_until_converged
        return run_until_converged(Simulation(run.model, run.parameters(), options),
                                   run.t_end, run.save_every)
    return simulate(run.model, run.parameters(), run.t_end, options=options,
                    save_every=run.save_every)


def _measures(ds) -> tuple[dict[str, Any], Any]:
    """The run's measures and its fundamental mode (None without a beat)."""
    from ..analysis.summary import summarize_with_mode
    from ..analysis.swimming import swimming_measures
    summary, fm = summarize_with_mode(ds)
    keep = ("beat_frequency", "angular_frequency", "period", "tip_amplitude",
            "wave_direction", "phase_drop", "n_plus_range", "n_minus_range")
    out = {k: summary.get(k) for k in keep}
    if "theta" in ds and ds.attrs["status"] == "completed":
        out["swimming"] = swimming_measures(ds)
    return out, fm


def execute(run: Run, store_path: str) -> dict[str, Any]:
    """Simulate ``run``, write its mode (and arrays) into the store, return its record."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    store = SweepStore(store_path)
    record = run.record_stub()
    record["started"] = time.time()   # Unix time: a sweep's timeline (order of starts)
    start = time.perf_counter()
    try:
        ds = simulate_run(run)
        record["status"] = ds.attrs["status"]
        record["failure_reason"] = ds.attrs.get("failure_reason", "")
        record["t_reached"] = float(ds["time"].values[-1])
        if run.early_stop:
            record["early_stop_time"] = float(ds.attrs["early_stop_time"])
        record["measures"], fm = _measures(ds)
        record["solver_steps"] = int(ds.attrs.get("solver_steps", -1))
        _write_outputs(store, run, ds, fm)
    except Exception as exc:  # a record says why; the sweep goes on
        record["status"] = "failed"
        record["failure_reason"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=5)
    record["wall_time_s"] = time.perf_counter() - start
    return record


def _write_outputs(store: SweepStore, run: Run, ds, fm) -> None:
    """The run's arrays (if asked for) and its fundamental mode ``fm`` (if it beats)."""
    if run.output == "arrays":
        from ..simulation.results import save
        atomic_write(store.file("arrays", run.run_id), lambda tmp: save(ds, tmp))
    if ds.attrs["status"] == "completed" and fm is not None and math.isfinite(fm.omega):
        store.write_mode(run.run_id, ds["s"].values, np.asarray(fm.mode),
                         np.asarray(fm.mean), fm.omega)
