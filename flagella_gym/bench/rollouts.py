"""``flagella-gym bench rollouts``: SB3 vector-env rollouts on Dask workers
(:class:`~flagella_gym.agents.dask_vec_env.DaskVecEnv`), 1 and 2 workers, against
``SubprocVecEnv``.

``envs`` decoupled Chemotaxis-v0 envs (seeded; the same uniform random actions for every case)
are stepped in lock step, as PPO collects a rollout, on vector envs that stay up for the
whole bench: a DaskVecEnv on an embedded cluster of 1 worker, one on a cluster of 2 workers,
and a SubprocVecEnv (one process per env), and 2-env ones of each kind.  In every round the
cases take turns ``SLICE_STEPS`` lock steps at a time (one untimed round first); every figure
is the median over rounds, with its spread (max − min) beside it.

* ``steps_per_s_1_worker``: env steps per second on one worker.
* ``speedup_2_workers``: 2-worker over 1-worker throughput.
* ``overhead_vs_subproc``: the per-step cost of the engine: a DaskVecEnv of 2 envs on the
  2 workers (one each) against a SubprocVecEnv of the same 2 envs (one process each: the same
  placement), time per step over SubprocVecEnv's, minus 1 (a fraction).
* ``many_envs_vs_subproc``: the same with all ``envs`` envs.  Here SubprocVecEnv's 16
  processes share the 2 cores as the OS sees fit, which balances the unequal steps within a
  lock step; a cluster's workers cannot lend each other cores, which is what makes it scale
  past one machine, so this figure is the price of static placement on one machine, not the
  engine's overhead.
* ``lockstep_bound_2_workers``: the best a lock-step vector env can do on 2 workers given the
  measured step times: per step, the sum of the envs' compute times over the larger of the
  two workers' sums.  A decoupled step's cost varies a lot (a switch of the controls costs the
  solver many more steps than a hold: coefficient of variation ≈ 1 under random actions), so
  with few envs per worker the barrier, not the engine, caps the speed-up; the bound says how
  much of the gap is the barrier's.
"""

from __future__ import annotations

import time
from typing import Callable, Iterator

import numpy as np

from .repeats import interleaved_slices, median_and_spread

__all__ = ["run_rollouts_bench"]

ENV_ID = "flagella_gym/Chemotaxis-v0"
#: the 2-env overhead rounds take this many times the lock steps (2 envs, not ``envs``)
PAIR_STEPS_FACTOR = 4
#: lock steps per slice: the cases take turns slice by slice within a round
SLICE_STEPS = 10


def _factory(rank: int, model: str) -> Callable:
    def make():
        import gymnasium as gym

        import flagella_gym  # noqa: F401  (registers the ids on the worker)
        env = gym.make(ENV_ID, model=model)
        env.reset(seed=rank)
        return env
    return make


def _rollout_slices(venv, actions: np.ndarray, slice_steps: int) -> Iterator[float]:
    """A seeded reset, then ``len(actions)`` lock steps of ``venv``; yields the seconds of
    each ``slice_steps`` of them."""
    venv.seed(0)
    venv.reset()
    for first in range(0, len(actions), slice_steps):
        start = time.perf_counter()
        for action in actions[first:first + slice_steps]:
            venv.step(action)
        yield time.perf_counter() - start


def run_rollouts_bench(envs: int = 16, steps: int = 50, repeats: int = 3,
                       model: str = "decoupled",
                       log: Callable[[str], None] = print) -> dict:
    """The figures above for ``envs`` envs of ``model`` over ``steps`` lock steps a round
    (the overhead: 2 envs, ``PAIR_STEPS_FACTOR`` × ``steps`` lock steps)."""
    for name, value in (("envs", envs), ("steps", steps), ("repeats", repeats)):
        if not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be an integer in [1, inf), got {value!r}")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from ..agents.dask_vec_env import DaskVecEnv
    from ..sweeps.dask_driver import client_for
    rng = np.random.default_rng(1)
    many = rng.uniform(-1, 1, (steps, envs, 2)).astype(np.float32)
    pair = rng.uniform(-1, 1, (PAIR_STEPS_FACTOR * steps, 2, 2)).astype(np.float32)
    fns = [_factory(i, model) for i in range(envs)]
    start = time.perf_counter()
    with client_for(None, 1) as one, client_for(None, 2) as two:
        venvs = {"dask_1_worker": DaskVecEnv(fns, one),
                 "dask_2_workers": DaskVecEnv(fns, two, keep_step_times=True),
                 "subproc": SubprocVecEnv(fns),
                 "dask_pair": DaskVecEnv(fns[:2], two), "subproc_pair": SubprocVecEnv(fns[:2])}
        try:
            log(f"{envs} {model} envs, {steps} lock steps a round; set-up "
                f"{time.perf_counter() - start:.1f} s")
            # every case's slices in turn: a machine whose speed drifts (a shared host's
            # does, by tens of per cent within minutes) slows all cases alike
            times = interleaved_slices(
                {name: (lambda v=v, pair_case="pair" in name: _rollout_slices(
                    v, pair if pair_case else many,
                    PAIR_STEPS_FACTOR * SLICE_STEPS if pair_case else SLICE_STEPS))
                 for name, v in venvs.items()}, repeats, log, warmup=1)
            compute = venvs["dask_2_workers"].compute_times()
            workers = venvs["dask_2_workers"].host_workers
        finally:
            for venv in venvs.values():
                venv.close()
    speedup = [a / b for a, b in zip(times["dask_1_worker"], times["dask_2_workers"])]
    overhead = [a / b - 1 for a, b in zip(times["dask_pair"], times["subproc_pair"])]
    balance = [a / b - 1 for a, b in zip(times["dask_2_workers"], times["subproc"])]
    rates = {name: float(np.median([a.shape[0] * a.shape[1] / t for t in times[name]]))
             for name, a in (("dask_1_worker", many), ("dask_2_workers", many),
                             ("subproc", many), ("dask_pair", pair))}
    report = {"model": model, "envs": envs, "steps": steps, "repeats": repeats,
              "overhead_envs": 2, "overhead_steps": PAIR_STEPS_FACTOR * steps,
              "steps_per_s_1_worker": rates["dask_1_worker"],
              "steps_per_s_2_workers": rates["dask_2_workers"],
              "steps_per_s_subproc": rates["subproc"],
              "steps_per_s_pair": rates["dask_pair"],
              "lockstep_bound_2_workers": _lockstep_bound(compute, workers),
              "step_time_cv": float(np.std(compute) / np.mean(compute))}
    report["speedup_2_workers"], report["speedup_2_workers_spread"] = median_and_spread(speedup)
    report["overhead_vs_subproc"], report["overhead_vs_subproc_spread"] = \
        median_and_spread(overhead)
    report["many_envs_vs_subproc"], report["many_envs_vs_subproc_spread"] = \
        median_and_spread(balance)
    report["wall_time_s"] = time.perf_counter() - start
    return report


def _lockstep_bound(compute: np.ndarray, workers: list[str]) -> float:
    """Σ_steps Σ_envs c / Σ_steps max_worker Σ_its envs c for step compute times ``compute``
    (steps × envs, s) with env ``i`` on ``workers[i]``."""
    per_worker = np.stack([compute[:, [i for i, w in enumerate(workers) if w == name]]
                           .sum(axis=1) for name in sorted(set(workers))], axis=1)
    return float(compute.sum() / per_worker.max(axis=1).sum())
