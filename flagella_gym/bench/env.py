"""``flagella-gym bench env``: environment throughput and its overhead over the raw solver.

For each model: a Chemotaxis-v0 episode of ``steps`` random actions (seeded), timed; then the
same control sequence replayed on a bare :class:`Simulation` (set_params + advance per step,
no observations, rewards or info), timed in the same process.  ``env_over_raw`` is the ratio.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from ..simulation import Simulation

__all__ = ["run_env_bench"]


def _env_run(model: str, steps: int, seed: int) -> tuple[float, list[np.ndarray], object]:
    env = gym.make("flagella_gym/Chemotaxis-v0", model=model).unwrapped
    env.reset(seed=seed)
    start_snapshot = env._sim.snapshot()
    rng = np.random.default_rng(seed)
    actions = [rng.uniform(-1, 1, size=env.action_space.shape) for _ in range(steps)]
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    return time.perf_counter() - start, actions, (env, start_snapshot)


def _raw_run(env, snapshot, actions) -> float:
    sim = Simulation.restore(snapshot)
    current = np.zeros(len(actions[0]))
    start = time.perf_counter()
    for a in actions:
        if not np.array_equal(a, current):
            sim.set_params(env.physical_params(a))
            current = a
        sim.advance(sim.t + env.control_interval)
    return time.perf_counter() - start


def run_env_bench(steps: int = 100, seed: int = 0, log=print) -> dict:
    """Time env and raw solver for both models; returns the JSON-ready report."""
    report: dict = {"steps_per_s": {}, "env_over_raw": {}, "batched_speedup": None}
    for model in ("decoupled", "chemoeh"):
        _env_run(model, 2, seed)  # compile, build the limit-cycle cache
        env_s, actions, (env, snap) = _env_run(model, steps, seed)
        raw_s = _raw_run(env, snap, actions)
        report["steps_per_s"][model] = steps / env_s
        report["env_over_raw"][model] = env_s / raw_s
        log(f"{model:>9}: {steps / env_s:.1f} env steps/s "
            f"({env.control_interval:g} tau each), env / raw solver = {env_s / raw_s:.3f}")
    report["env_over_raw_max"] = max(report["env_over_raw"].values())
    log("batched vector env: not implemented yet (batched_speedup = null)")
    return report
