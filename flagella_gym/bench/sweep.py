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

The two cases take turns, ``repeats`` rounds (:mod:`.repeats`): every figure is the median
over the rounds, the speed-ups with their spread.  ``speedup_2_workers`` is the ratio of wall
times, cluster start-up included (a few seconds, which a full sweep amortises);
``speedup_2_workers_runs_only`` the ratio of the spans from the first run's start to the last
run's end (the records' ``started`` and ``wall_time_s``), and
``overhead_s_*`` the rest of each wall time (cluster start-up, teardown, reading the store).
``run_time_ratio_2_workers`` is the summed worker time on 2 workers over that on 1: above 1
where the two cores slow each other down (shared caches and memory bandwidth).
``speedup_bound_2_workers`` is the most the sample's own run times allow
(:func:`speedup_bound`): in a 16-run sample one run can be half of the worker time, so
``speedup_2_workers`` cannot exceed ≈ 1.87 there, whatever the scheduler does
(:data:`SWEEP_BENCH_SAMPLE`).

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
from ..sweeps.grid import paper_grid
from ..sweeps.dask_driver import run_runs
from ..sweeps.spec import Run
from ..sweeps.store import SweepStore
from .repeats import interleaved, median_and_spread

__all__ = ["run_sweep_bench", "early_stop_effect", "speedup_bound", "SWEEP_BENCH_SAMPLE"]

TARGET_MINUTES = 30.0
TARGET_SPEEDUP = 1.8

#: Runs per measurement.  The grid's costs differ 50-fold: in a small sample one run can be
#: half of the worker time, which caps 2 workers below 2× however they are scheduled
#: (:func:`speedup_bound`); in 48 runs no run dominates, as in a full sweep.
SWEEP_BENCH_SAMPLE = 48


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


def _timed(points: list[dict], workers: int) -> tuple[float, dict, list[float], float]:
    """Wall time, the driver's report, each run's worker time and the span from the first
    run's start to the last run's end (s; the wall time without cluster start-up)."""
    with tempfile.TemporaryDirectory() as store:
        start = time.perf_counter()
        runs = _runs(points)
        report = run_runs(runs, store, workers=workers, progress=False, log=lambda *_: None)
        wall = time.perf_counter() - start
        records = SweepStore(store).records()
        busy = [r.get("wall_time_s", 0.0) for r in records]
        span = (max(r["started"] + r["wall_time_s"] for r in records)
                - min(r["started"] for r in records))
        return wall, report, busy, span


def speedup_bound(run_times: list[float], workers: int = 2) -> float:
    """The largest speedup ``workers`` can give over one on runs of these worker times (s):
    total / max(longest run, total / workers), start-up ignored.  A sample whose longest run
    is most of its total cannot show the speedup of a full sweep, where thousands of runs pack
    evenly."""
    total = sum(run_times)
    return total / max(max(run_times), total / workers)


def run_sweep_bench(sample: int = SWEEP_BENCH_SAMPLE, seed: int = 0, repeats: int = 3,
                    log: Callable[[str], None] = print) -> dict:
    """Time the same ``sample`` grid runs on 1 and on 2 workers, ``repeats`` rounds of the two
    in turn (:func:`~.repeats.interleaved`); each ratio is the median over the rounds, with
    its spread (max − min) as ``*_spread`` and every round's figures in ``rounds``."""
    if not isinstance(sample, int) or sample < 1:
        raise ValueError(f"sample must be an integer in [1, inf), got {sample!r}")
    if not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats must be an integer in [1, inf), got {repeats!r}")
    simulate_rd(preset("bull-sperm"), 0.1)   # compile into the shared on-disk cache
    grid = paper_grid()
    rng = np.random.default_rng(seed)
    points = [grid[i] for i in rng.choice(len(grid), size=sample, replace=False)]
    log(f"paper grid: {len(grid)} runs; timing the same {sample} on 1 and on 2 workers, "
        f"{repeats} rounds in turn")
    measured: dict[int, list[tuple[float, dict, list[float], float]]] = {1: [], 2: []}

    def case(workers: int) -> Callable[[], float]:
        def run() -> float:
            measured[workers].append(_timed(points, workers))
            return measured[workers][-1][0]
        return run
    interleaved({"1 worker": case(1), "2 workers": case(2)}, repeats, log)
    rounds = [_round_figures(one, two, sample) for one, two in zip(measured[1], measured[2])]
    report: dict = {"sample": sample, "repeats": repeats, "rounds": rounds}
    for key in rounds[0]:
        report[key], spread = median_and_spread([r[key] for r in rounds])
        if key in ("speedup_2_workers", "speedup_2_workers_runs_only"):
            report[f"{key}_spread"] = spread
    report["speedup_bound_2_workers"] = min(r["speedup_bound_2_workers"] for r in rounds)
    per_run, efficiency = report["worker_s_per_run"], report["efficiency_2_workers"]
    projected = len(grid) * per_run / 2 / efficiency / 60.0
    by_rate = len(grid) / report["runs_per_s_2_workers"] / 60.0
    log(f"  2-worker speedup {report['speedup_2_workers']:.2f}x (spread "
        f"{report['speedup_2_workers_spread']:.2f}), runs only "
        f"{report['speedup_2_workers_runs_only']:.2f}x; each run took "
        f"{report['run_time_ratio_2_workers']:.2f}x its 1-worker time with both cores busy")
    log(f"  projected full sweep on 2 workers: {projected:.0f} min from the cost per run, "
        f"{by_rate:.0f} min from this sample's rate")
    report.update({"projected_full_sweep_min": projected,
                   "projected_from_sample_rate_min": by_rate,
                   "projected_paper_sweep_s": projected * 60.0,
                   "target_minutes": TARGET_MINUTES, "target_speedup": TARGET_SPEEDUP,
                   "meets_time_target": projected <= TARGET_MINUTES,
                   "meets_speedup_target": report["speedup_2_workers"] >= TARGET_SPEEDUP})
    for workers, key in ((1, "completed_1_worker"), (2, "completed_2_workers")):
        report[key] = min(driver["completed"] for _, driver, _, _ in measured[workers])
    return report


def _round_figures(one: tuple[float, dict, list[float], float],
                   two: tuple[float, dict, list[float], float], sample: int) -> dict:
    """One round's figures from the 1-worker and 2-worker measurements (:func:`_timed`)."""
    (t1, _, runs1, span1), (t2, _, runs2, span2) = one, two
    busy1, busy2 = sum(runs1), sum(runs2)
    return {"runs_per_s_1_worker": sample / t1, "runs_per_s_2_workers": sample / t2,
            "speedup_2_workers": t1 / t2, "worker_s_per_run": busy1 / sample,
            "speedup_bound_2_workers": speedup_bound(runs1),
            "longest_run_share": max(runs1) / busy1,
            "speedup_2_workers_runs_only": span1 / span2,
            "overhead_s_1_worker": t1 - span1, "overhead_s_2_workers": t2 - span2,
            "run_time_ratio_2_workers": busy2 / busy1,
            "efficiency_2_workers": busy2 / (2 * t2)}
