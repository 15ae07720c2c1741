"""Building a phase table: one record per grid point in a sweep store
(:mod:`flagella_gym.sweeps.store`) through Dask (:func:`build_tables`, resumable: a killed build
recomputes only the points without a record), then assembled (:mod:`.assembly`) into one file,
by default in the cache folder (:func:`cache_path`)."""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..simulation.limit_cycle import cache_dir
from ..sweeps.dask_driver import client_for
from ..sweeps.store import SweepStore, atomic_write
from .assembly import assemble
from .sampling import build_point
from .table_spec import REFERENCE, TableSpec, build_indices

__all__ = ["build_tables", "cache_path"]


def cache_path(spec: TableSpec) -> Path:
    """Where a table built for ``spec`` is cached (beside the cached limit cycles)."""
    return cache_dir() / "phase" / f"{spec.model}-{spec.key()}.npz"


def _point_id(spec: TableSpec, index: tuple[int, int, int]) -> str:
    blob = json.dumps({"table": spec.key(), "index": list(map(int, index))})
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _execute_point(spec_dict: dict, index: tuple[int, int, int], store_path: str) -> dict:
    """Dask task: build one grid point, write its arrays into the store, return its record."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    spec = TableSpec.from_dict(spec_dict)
    a, c, v = (ax[i] if i != REFERENCE else 0.0 for ax, i in zip(spec.axes(), index))
    run_id = _point_id(spec, index)
    record = {"run_id": run_id, "index": list(map(int, index)), "a": float(a), "c": float(c),
              "v": float(v), "table_key": spec.key()}
    start = time.perf_counter()
    try:
        arrays = (build_point(spec, a, c, 0.0, model=spec.viscosity_model, switches=False)
                  if index[2] == REFERENCE else build_point(spec, a, c, v))
        atomic_write(_point_file(SweepStore(store_path), run_id),
                     lambda tmp: np.savez(tmp, **arrays))
        record.update(status="completed", failure_reason="", period=float(arrays["period"]))
    except Exception as exc:  # noqa: BLE001 -- a record says why; the build goes on
        record.update(status="failed", failure_reason=f"{type(exc).__name__}: {exc}")
    record["wall_time_s"] = time.perf_counter() - start
    return record


def _point_file(store, run_id: str) -> str:
    return os.path.join(store.path, "arrays", run_id + ".npz")


def build_tables(spec: TableSpec, store_path: str, out: str | None = None, *,
                 scheduler: str | None = None, workers: int = 1, progress: bool = False,
                 log: Callable[[str], None] = print) -> dict:
    """Build every grid point of ``spec`` missing from the store at ``store_path`` (Dask,
    resumable), then assemble the table into ``out`` (default: the cache folder).

    Returns a summary: points, already done, computed, failed, wall time, output path, key.
    """
    store = SweepStore(store_path)
    store.remove_stale_temporaries()
    store.write_spec({"phase_table": spec.as_dict(), "key": spec.key()})
    done = store.done_ids()
    todo = [ix for ix in build_indices(spec) if _point_id(spec, ix) not in done]
    total = len(build_indices(spec))
    log(f"{total} points (grid and references), {total - len(todo)} already in {store.path}, "
        f"{len(todo)} to compute")
    start = time.perf_counter()
    if todo:
        from distributed import as_completed
        with client_for(scheduler, workers) as client:
            futures = [client.submit(_execute_point, spec.as_dict(), ix, store.path,
                                     pure=False, key=f"phase-{_point_id(spec, ix)}")
                       for ix in todo]
            finished = as_completed(futures)
            if progress:
                from tqdm.auto import tqdm
                finished = tqdm(finished, total=len(futures), unit="point")
            for future in finished:
                store.write_record(future.result())
    failed = [r for r in store.records()
              if r.get("table_key") == spec.key() and r["status"] != "completed"]
    summary = {"points": len(build_indices(spec)), "computed": len(todo),
               "already_done": len(build_indices(spec)) - len(todo), "failed": len(failed),
               "build_wall_s": time.perf_counter() - start, "key": spec.key()}
    if failed:
        summary["failures"] = [(r["index"], r["failure_reason"]) for r in failed]
        raise RuntimeError(f"phase table: {len(failed)} grid points failed: "
                           f"{summary['failures'][:3]}")
    path = Path(out) if out else cache_path(spec)
    tables = assemble(spec, {ix: dict(np.load(_point_file(store, _point_id(spec, ix))))
                             for ix in build_indices(spec)})
    tables.save(path)
    summary.update(path=str(path), bytes=path.stat().st_size)
    return summary
