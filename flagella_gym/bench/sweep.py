"""``flagella-gym bench sweep``: the paper grid through Dask with 1 and 2 workers.

A random sample of the paper's grid (RD, 100 τ, 101 points, modes stored) is run into a fresh
store with a 1-worker and then, into another fresh store, with a 2-worker embedded cluster.
Reports runs/s, the 2-worker speedup and two projections of all 5460 runs on 2 workers:

* ``projected_full_sweep_min``: the sample's mean cost per run (worker time, from the
  records) × 5460 / 2 workers / the 2-worker efficiency measured here (wall × workers over
  summed worker time).  The estimator for a full sweep, where dynamic scheduling packs
  thousands of runs evenly.
* ``projected_from_sample_rate_min``: 5460 / the sample's 2-worker runs/s.  Pessimistic for
  small samples: their makespan is set by the longest run (runs differ 50-fold in cost).

Cluster start-up is included; compilation is not (done once here first; workers load numba's
on-disk cache).
"""

from __future__ import annotations

import tempfile
import time
from typing import Callable

import numpy as np

from ..parameters import preset
from ..simulation import simulate_rd
from ..sweep_grid import paper_grid
from ..sweeps.dask_driver import run_runs
from ..sweeps.spec import Run
from ..sweeps.store import SweepStore

__all__ = ["run_sweep_bench", "early_stop_effect"]

TARGET_MINUTES = 30.0
TARGET_SPEEDUP = 1.7


def _runs(points: list[dict], early_stop: bool = False) -> list[Run]:
    """The paper's runs (RD, 100 τ, 101 points, modes stored) at grid ``points``."""
    return [Run("rd", dict(p), 100.0, 101, 1e-6, 0.01, "mode", early_stop) for p in points]


def early_stop_effect(sample: int = 12, seed: int = 1,
                      log: Callable[[str], None] = print) -> dict:
    """The opt-in early stop (:mod:`flagella_gym.sweeps.early_stop`) on a grid sample, one
    worker: worker time with it over without, and R² of its modes against the 100 τ runs'."""
    from ..analysis.modes import r_squared
    grid = paper_grid()
    rng = np.random.default_rng(seed)
    points = [grid[i] for i in rng.choice(len(grid), size=sample, replace=False)]
    out: dict = {"sample": sample}
    with tempfile.TemporaryDirectory() as full_dir, tempfile.TemporaryDirectory() as stop_dir:
        for runs, store in ((_runs(points), full_dir), (_runs(points, True), stop_dir)):
            run_runs(runs, store, workers=1, progress=False, log=lambda *_: None)
        full, stop = SweepStore(full_dir), SweepStore(stop_dir)
        full_s = sum(r["wall_time_s"] for r in full.records())
        stop_records = stop.records()
        stop_s = sum(r["wall_time_s"] for r in stop_records)
        r2 = []
        for a, b in zip(_runs(points), _runs(points, True)):
            try:
                r2.append(r_squared(full.mode(a.run_id)["mode"], stop.mode(b.run_id)["mode"]))
            except FileNotFoundError:   # no beat: no mode on either side
                continue
        # a run that went to t_end has early_stop_time NaN (None in its JSON record)
        stopped = [r["early_stop_time"] for r in stop_records
                   if r.get("early_stop_time") is not None
                   and np.isfinite(r["early_stop_time"])]
    out.update(cost_ratio=stop_s / full_s, worker_s_per_run=full_s / sample,
               worker_s_per_run_early_stop=stop_s / sample, stopped_runs=len(stopped),
               mean_stop_time=float(np.mean(stopped)) if stopped else None,
               modes_compared=len(r2), r2_min=min(r2) if r2 else None,
               r2_mean=float(np.mean(r2)) if r2 else None)
    log(f"early stop on {sample} grid runs: worker time x{out['cost_ratio']:.2f}, "
        f"{len(stopped)} stopped (mean at {out['mean_stop_time']} τ), R² of the modes against "
        f"100 τ: min {out['r2_min']}")
    return out


def _timed(points: list[dict], workers: int) -> tuple[float, dict, float]:
    """Wall time, the driver's report and the summed per-run worker time (s)."""
    with tempfile.TemporaryDirectory() as store:
        start = time.perf_counter()
        runs = _runs(points)
        report = run_runs(runs, store, workers=workers, progress=False, log=lambda *_: None)
        wall = time.perf_counter() - start
        busy = sum(r.get("wall_time_s", 0.0) for r in SweepStore(store).records())
        return wall, report, busy


def run_sweep_bench(sample: int = 16, seed: int = 0,
                    log: Callable[[str], None] = print) -> dict:
    """Time the same ``sample`` grid runs on 1 and on 2 workers."""
    simulate_rd(preset("bull-sperm"), 0.1)   # compile into the shared on-disk cache
    grid = paper_grid()
    rng = np.random.default_rng(seed)
    points = [grid[i] for i in rng.choice(len(grid), size=sample, replace=False)]
    log(f"paper grid: {len(grid)} runs; timing the same {sample} on 1 and on 2 workers")
    t1, r1, busy1 = _timed(points, 1)
    log(f"  1 worker : {t1:.1f} s ({r1['completed']}/{sample} completed, "
        f"{busy1 / sample:.2f} s of worker time per run)")
    t2, r2, busy2 = _timed(points, 2)
    efficiency = busy2 / (2 * t2)
    log(f"  2 workers: {t2:.1f} s ({r2['completed']}/{sample} completed, "
        f"efficiency {efficiency:.2f})")
    rate1, rate2 = sample / t1, sample / t2
    per_run = busy1 / sample
    projected = len(grid) * per_run / 2 / efficiency / 60.0
    by_rate = len(grid) / rate2 / 60.0
    log(f"  projected full sweep on 2 workers: {projected:.0f} min from the cost per run, "
        f"{by_rate:.0f} min from this sample's rate")
    return {"sample": sample, "runs_per_s_1_worker": rate1, "runs_per_s_2_workers": rate2,
            "speedup_2_workers": rate2 / rate1, "worker_s_per_run": per_run,
            "efficiency_2_workers": efficiency, "projected_full_sweep_min": projected,
            "projected_from_sample_rate_min": by_rate,
            "projected_paper_sweep_s": projected * 60.0,
            "target_minutes": TARGET_MINUTES, "target_speedup": TARGET_SPEEDUP,
            "meets_time_target": projected <= TARGET_MINUTES,
            "meets_speedup_target": rate2 / rate1 >= TARGET_SPEEDUP,
            "completed_1_worker": r1["completed"], "completed_2_workers": r2["completed"]}
