"""Run a sweep on Dask distributed: an embedded local cluster, or any scheduler by address.

The client submits one task per missing run (:func:`.runner.execute`), the ones expected to
take longest first (:mod:`.cost`), and is the only writer of records, so a run is recorded
exactly once.  Workers write the (large) data files straight into the store, which must
therefore be on a filesystem every worker sees.

On a SLURM (or PBS, SGE, ...) cluster, start workers with dask-jobqueue and pass the scheduler
address::

    from dask_jobqueue import SLURMCluster
    cluster = SLURMCluster(cores=1, processes=1, memory="2GB", walltime="02:00:00",
                           job_script_prologue=["export OMP_NUM_THREADS=1"])
    cluster.scale(jobs=64)
    print(cluster.scheduler_address)   # flagella-gym sweep SPEC --out STORE --scheduler <this>
"""

from __future__ import annotations

import contextlib
import os
from typing import Callable, Iterator

from .cost import expected_cost
from .runner import execute
from .spec import Run, SweepSpec
from .store import SweepStore

__all__ = ["run_sweep", "run_runs", "client_for"]


@contextlib.contextmanager
def client_for(scheduler: str | None, workers: int) -> Iterator:
    """A Dask client: connected to ``scheduler``, or to an embedded cluster of ``workers``
    single-threaded worker processes (closed on exit)."""
    from distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer in [1, inf), got {workers!r}")
    os.environ["OMP_NUM_THREADS"] = "1"  # inherited by the worker processes
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=40) as cluster, \
            Client(cluster) as client:
        yield client


def run_sweep(spec: SweepSpec, store_path: str, scheduler: str | None = None,
              workers: int = 2, progress: bool = True,
              log: Callable[[str], None] = print) -> dict:
    """Compute every run of ``spec`` that ``store_path`` does not hold yet.

    Returns counts: total, already done, computed now, completed and failed (over the whole
    store), and the summary table's path.
    """
    SweepStore(store_path).write_spec(spec.as_dict())
    return run_runs(spec.runs(), store_path, scheduler, workers, progress, log)


def run_runs(runs: list[Run], store_path: str, scheduler: str | None = None,
             workers: int = 2, progress: bool = True,
             log: Callable[[str], None] = print) -> dict:
    """:func:`run_sweep` for an explicit list of runs."""
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    store = SweepStore(store_path)
    store.remove_stale_temporaries()  # left by a killed sweep; never an entry
    done = store.done_ids()
    todo = [r for r in runs if r.run_id not in done]
    log(f"{len(runs)} runs, {len(runs) - len(todo)} already in {store.path}, "
        f"{len(todo)} to compute")
    if todo:
        with client_for(scheduler, workers) as client:
            # costliest first (sweeps.cost): no long run may start last and set the wall time
            ranked = sorted(todo, key=expected_cost, reverse=True)
            futures = {client.submit(execute, run, store.path, pure=False,
                                     key=f"run-{run.run_id}", priority=len(ranked) - rank):
                       run for rank, run in enumerate(ranked)}
            finished = as_completed(futures)
            if progress:
                from tqdm.auto import tqdm
                finished = tqdm(finished, total=len(futures), unit="run")
            for future in finished:
                run = futures[future]
                try:
                    record = future.result()
                except (Exception, FutureCancelledError) as exc:  # e.g. a worker died
                    record = {**run.record_stub(), "status": "failed",
                              "failure_reason": f"worker: {type(exc).__name__}: {exc}"}
                store.write_record(record)
        # a worker killed while writing leaves a temporary file; every task is settled now
        store.remove_stale_temporaries()
    all_records = store.records()
    summary = store.write_summary(all_records)
    ids = {r.run_id for r in runs}
    records = [r for r in all_records if r["run_id"] in ids]
    return {"runs": len(runs), "already_done": len(runs) - len(todo), "computed": len(todo),
            "completed": sum(r["status"] == "completed" for r in records),
            "failed": sum(r["status"] != "completed" for r in records), "summary": summary}
