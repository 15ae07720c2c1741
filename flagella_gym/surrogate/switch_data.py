"""The decoupled model's responses to random switches: what the surrogate learns from.

One sequence per seed: controls (a, c) uniform in [-1, 1]², held a time drawn from the spec's
``holds``, for ``duration`` τ, from the base cycle's cached snapshot k (k and the head angle
drawn from the seed, as an env's reset draws them), with the full RD state y (3m,) = (γ, n⁺, n⁻
interleaved per node), the pose and the control at every ``step``.  Each sequence is one Dask
task writing one file and one record into a sweep store (:mod:`flagella_gym.sweeps.store`), so a
killed generation recomputes only the sequences without a record.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable

import numpy as np

from ..simulation.driver import Simulation
from ..simulation.limit_cycle import limit_cycle, place
from ..sweeps.dask_driver import client_for
from ..sweeps.store import SweepStore, atomic_write
from .spec import SurrogateSpec

__all__ = ["sequence_controls", "switch_sequence", "generate_switch_data", "load_sequences"]


def sequence_controls(spec: SurrogateSpec, seed: int) -> tuple[float, int, float, np.ndarray]:
    """A sequence's hold (τ), start snapshot index, head angle (rad) and controls (S, 2)."""
    rng = np.random.default_rng([seed, 77])
    hold = spec.holds[int(rng.integers(len(spec.holds)))]
    # the env's reset draws: one of the base cycle's 16 cached snapshots and a head angle
    snapshot, heading = int(rng.integers(16)), float(rng.uniform(-np.pi, np.pi))
    steps = max(1, round(spec.duration / hold))
    return hold, snapshot, heading, rng.uniform(-1.0, 1.0, size=(steps, 2))


def switch_sequence(spec: SurrogateSpec, seed: int) -> dict[str, np.ndarray]:
    """The decoupled model under sequence ``seed``: ``y`` (n+1, 3m) float32 RD states, ``pose``
    (n+1, 3), ``u`` (n, 2) float32 the control held over each ``step`` (n steps), ``hold``."""
    hold, snapshot, heading, controls = sequence_controls(spec, seed)
    cycle = limit_cycle("decoupled", spec.params, spec.options())
    sim = Simulation.restore(place(cycle.snapshots[snapshot], 0.0, 0.0, heading))
    t0, per = sim.t, round(hold / spec.step)
    n = len(controls) * per
    y = np.empty((n + 1, sim.state[0].size))
    pose, u = np.empty((n + 1, 3)), np.empty((n, 2))
    y[0], pose[0] = sim.state[0], sim.pose
    j = 0
    for a, c in controls:
        sim.set_params(spec.point_params(a, c))
        for _ in range(per):
            j += 1
            sim.advance(t0 + j * spec.step)
            y[j], pose[j], u[j - 1] = sim.state[0], sim.pose, (a, c)
    return {"y": y.astype(np.float32), "pose": pose, "u": u.astype(np.float32),
            "hold": np.float64(hold)}


def _sequence_id(spec: SurrogateSpec, seed: int) -> str:
    blob = json.dumps({"data": spec.data_key(), "seed": int(seed)})
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _file(store: SweepStore, run_id: str) -> str:
    return os.path.join(store.path, "arrays", run_id + ".npz")


def _execute(spec_dict: dict, seed: int, store_path: str) -> dict:
    """Dask task: one sequence into the store; its record."""
    spec = SurrogateSpec.from_dict(spec_dict)
    run_id = _sequence_id(spec, seed)
    record = {"run_id": run_id, "seed": int(seed), "data_key": spec.data_key()}
    start = time.perf_counter()
    try:
        arrays = switch_sequence(spec, seed)
        atomic_write(_file(SweepStore(store_path), run_id), lambda tmp: np.savez(tmp, **arrays))
        record.update(status="completed", failure_reason="", hold=float(arrays["hold"]))
    except Exception as exc:  # noqa: BLE001 -- a record says why; the generation goes on
        record.update(status="failed", failure_reason=f"{type(exc).__name__}: {exc}")
    record["wall_time_s"] = time.perf_counter() - start
    return record


def generate_switch_data(spec: SurrogateSpec, store_path: str, *, scheduler: str | None = None,
                         workers: int = 1, log: Callable[[str], None] = print) -> dict:
    """Every sequence of ``spec`` missing from the store (Dask, resumable); a summary."""
    store = SweepStore(store_path)
    store.remove_stale_temporaries()
    seeds = spec.training_seeds() + spec.validation_seeds()
    ids = {s: _sequence_id(spec, s) for s in seeds}
    # a failed sequence is computed again; a completed one never
    done = {r["run_id"] for r in store.records() if r.get("status") == "completed"}
    todo = [s for s in seeds if ids[s] not in done]
    log(f"{len(seeds)} sequences, {len(seeds) - len(todo)} already in {store.path}, "
        f"{len(todo)} to compute")
    start = time.perf_counter()
    if todo:
        from distributed import as_completed
        with client_for(scheduler, workers) as client:
            futures = [client.submit(_execute, spec.as_dict(), s, store.path, pure=False,
                                     key=f"switches-{ids[s]}") for s in todo]
            for future in as_completed(futures):
                store.write_record(future.result())
    mine = set(ids.values())
    failed = [r for r in store.records() if r["run_id"] in mine and r["status"] != "completed"]
    return {"sequences": len(seeds), "computed": len(todo), "failed": len(failed),
            "failures": [(r["seed"], r["failure_reason"]) for r in failed][:3],
            "wall_s": time.perf_counter() - start}


def load_sequences(spec: SurrogateSpec, store_path: str,
                   seeds: list[int]) -> list[dict[str, np.ndarray]]:
    """The stored sequences of ``seeds`` (those whose generation failed are left out)."""
    store = SweepStore(store_path)
    out = []
    for s in seeds:
        path = _file(store, _sequence_id(spec, s))
        if os.path.exists(path):
            with np.load(path) as f:
                out.append({k: f[k] for k in f.files})
    return out
