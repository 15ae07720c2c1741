"""Limit-cycle states of a swimmer, computed once per parameter set and cached on disk.

Episodes should start on the beat's limit cycle rather than from rest.  :func:`limit_cycle`
runs a simulation past its transient, measures the period and stores ``phases`` snapshots
spread over one period; :func:`place` puts such a snapshot at a chosen position and heading
(a rigid motion of the whole swimmer, which keeps the state consistent).

Cache: one ``.npz`` per (model, parameters, solver options, phases, settle time), named by a
hash of all of them, in ``$FLAGELLA_GYM_CACHE`` or ``~/.cache/flagella-gym``; written to a
temporary file and renamed, so concurrent workers never read a partial file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.modes import fundamental_mode
from ..models import get_model
from ..parameters import MotorParams
from .driver import Simulation, Snapshot
from .options import SolverOptions

__all__ = ["LimitCycle", "limit_cycle", "place", "cache_dir"]

_FORMAT = 2  # bump when the stored layout or the way states are produced changes


@dataclass(frozen=True)
class LimitCycle:
    """``phases`` consistent states spread over one beat period."""

    model: str
    params: MotorParams
    options: SolverOptions
    period: float
    snapshots: tuple[Snapshot, ...]


def cache_dir() -> Path:
    """Folder of cached limit cycles (created on demand)."""
    root = os.environ.get("FLAGELLA_GYM_CACHE") or Path.home() / ".cache" / "flagella-gym"
    return Path(root)


def _key(model: str, params: MotorParams, options: SolverOptions, phases: int,
         settle: float) -> str:
    blob = json.dumps({"format": _FORMAT, "model": model, "params": params.as_dict(),
                       "options": dataclasses.asdict(options), "phases": phases,
                       "settle": settle}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _compute(model: str, params: MotorParams, options: SolverOptions, phases: int,
             settle: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    sim = Simulation(model, params, options)
    ds = sim.run(settle, save_every=0.02)
    part = ds["gamma"].sel(time=slice(settle / 2, None))
    period = fundamental_mode(part.values, part["time"].values).period
    t0 = sim.t
    ys, yps, times = [], [], []
    for k in range(phases):
        if k:
            sim.advance(t0 + k * period / phases)
        # Episodes start from these states with a fresh step history; restarting here too
        # makes each stored phase the start of the same trajectory the cycle was taken from.
        sim.restart()
        snap = sim.snapshot()
        ys.append(snap.y)
        yps.append(snap.yp)
        times.append(snap.t)
    return period, np.array(ys), np.array(yps), np.array(times)


def limit_cycle(model: str, params: MotorParams, options: SolverOptions = SolverOptions(), *,
                phases: int = 16, settle: float = 60.0, use_cache: bool = True) -> LimitCycle:
    """Limit-cycle snapshots for ``model`` at ``params`` (computed, or read from the cache)."""
    path = cache_dir() / f"{model}-{_key(model, params, options, phases, settle)}.npz"
    if use_cache and path.exists():
        with np.load(path) as data:
            period, ys, yps, times = (float(data["period"]), data["y"], data["yp"],
                                      data["t"])
    else:
        period, ys, yps, times = _compute(model, params, options, phases, settle)
        if use_cache:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
            with os.fdopen(fd, "wb") as handle:
                np.savez(handle, period=period, y=ys, yp=yps, t=times)
            os.replace(tmp, path)
    body = get_model(model).new_body(params)   # the state's own pose (chemoEH: in y)
    snaps = tuple(Snapshot(model, params, options, float(t), y, yp, body.pose(y))
                  for t, y, yp in zip(times, ys, yps))
    return LimitCycle(model, params, options, period, snaps)


def place(snapshot: Snapshot, x: float, y: float, heading: float) -> Snapshot:
    """``snapshot`` moved rigidly so its base is at (x, y) and its head angle is ``heading``
    (the model's body knows how: :meth:`~flagella_gym.models.protocol.Body.place`).

    A step history is not moved with the state: the placed snapshot starts a fresh one.
    """
    body = get_model(snapshot.model).new_body(snapshot.params)
    state, rate, pose = body.place(snapshot.y, snapshot.yp, snapshot.pose, (x, y, heading))
    return dataclasses.replace(snapshot, y=state, yp=rate, pose=pose, history=None,
                               body=None, switch=None)
