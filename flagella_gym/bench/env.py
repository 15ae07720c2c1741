"""``flagella-gym bench env``: environment throughput, its overhead over the raw solver, and
the batched vector env against ``SyncVectorEnv``.

1. For each model: a Chemotaxis-v0 episode of ``steps`` random actions (seeded), timed; then
   the same control sequence replayed on a bare :class:`Simulation` (set_params + advance per
   step, no observations, rewards or info), timed in the same process, in interleaved rounds
   (env, raw, env, raw, …; one untimed round first).  ``env_over_raw`` is the median of
   the per-round ratios,
   ``env_over_raw_spread`` their max − min.
2. ``num_envs`` swimmers (decoupled model, seeded, the same random actions): the batched
   vector env (``gym.make_vec``, its vector entry point) against ``SyncVectorEnv`` over the
   same envs, and against ``SyncVectorEnv`` on the IDA integrator (the pre-compiled
   baseline).  ``batched_speedup`` = sync time / batched time for the same swimmer-steps,
   i.e. the per-swimmer throughput ratio; the observations are checked to be identical.
3. The phase rung (``model="phase"``): ``phase_steps_per_s`` for one env through ``gym.make``
   (random actions, so every step changes the controls), ``phase_vector_steps_per_s`` for
   1024 envs through ``gym.make_vec`` (the array vector env), ``phase_over_decoupled``
   against step 1's decoupled env, and ``recorder_speed_ratio``: the same vector env's speed
   with a :class:`~flagella_gym.recording.VectorRecorder` on every 64th swimmer over its speed
   without (target ≥ 0.9), timed interleaved.
3b. The surrogate rung (``model="surrogate"``, the fast rung the README recommends):
   ``fast_steps_per_s`` and ``fast_vector_steps_per_s`` measured the same way, with
   ``fast_over_decoupled`` and ``fast_vector_over_decoupled`` against step 1's decoupled env
   (targets ≥ 30× and ≥ 1000×).
4. Bang-bang actions on the decoupled env at the default spans and at the widest documented
   ones: ``default_activity_steps_per_s``, ``wide_activity_steps_per_s`` and the solver
   failures of each (targets: a ratio ≥ 1/3, failures ≤ 0.1 %).
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time

import gymnasium as gym
import numpy as np

from ..rungs.spans import MAX_SPANS
from ..recording import VectorRecorder
from ..simulation import Simulation
from .repeats import ratio_stats

ENV_ID = "flagella_gym/Chemotaxis-v0"

__all__ = ["run_env_bench"]


def _env_run(model: str, steps: int, seed: int) -> tuple[float, list[np.ndarray], object]:
    env = gym.make(ENV_ID, model=model).unwrapped
    env.reset(seed=seed)
    start_snapshot = env.simulation.snapshot()
    rng = np.random.default_rng(seed)
    actions = [rng.uniform(-1, 1, size=env.action_space.shape) for _ in range(steps)]
    taken = 0
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        taken += 1
        if terminated or truncated:
            break
    # the raw replay repeats only the steps the episode took
    return time.perf_counter() - start, actions[:taken], (env, start_snapshot)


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


def _vector_run(mode: str, num_envs: int, steps: int, seed: int,
                **kwargs) -> tuple[float, np.ndarray]:
    """Seconds for ``steps`` vector steps after one warm-up step, and the observations."""
    env = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode, model="decoupled",
                       **kwargs)
    rng = np.random.default_rng(seed)
    actions = [rng.uniform(-1, 1, size=env.action_space.shape) for _ in range(steps + 1)]
    obs = [env.reset(seed=seed)[0]]
    obs.append(env.step(actions[0])[0])    # compiles, fills the limit-cycle cache
    start = time.perf_counter()
    for a in actions[1:]:
        obs.append(env.step(a)[0])
    elapsed = time.perf_counter() - start
    env.close()
    return elapsed, np.array(obs)


def batched_vs_sync(num_envs: int = 8, steps: int = 20, seed: int = 0, log=print) -> dict:
    """Batched vector env against SyncVectorEnv (BDF and IDA) on the same swimmer-steps."""
    t_batched, obs_batched = _vector_run("vector_entry_point", num_envs, steps, seed)
    t_sync, obs_sync = _vector_run("sync", num_envs, steps, seed)
    t_ida, _ = _vector_run("sync", num_envs, steps, seed, integrator="ida")
    out = {"num_envs": num_envs, "steps": steps, "batched_s": t_batched, "sync_s": t_sync,
           "sync_ida_s": t_ida, "batched_speedup": t_sync / t_batched,
           "batched_over_sync_ida": t_ida / t_batched,
           "identical_observations": bool(np.array_equal(obs_batched, obs_sync))}
    log(f"batched vs sync at {num_envs} decoupled swimmers, {steps} steps: batched "
        f"{t_batched:.2f} s, sync {t_sync:.2f} s (speedup {out['batched_speedup']:.2f}x), "
        f"sync on IDA {t_ida:.2f} s ({out['batched_over_sync_ida']:.2f}x); observations "
        f"identical: {out['identical_observations']}")
    return out


def _single_env_speed(model: str, steps: int, rng: np.random.Generator, seed: int) -> float:
    """Steps/s of one env of ``model`` through gym.make under random actions (resets
    included; the first step, which compiles or loads the kernels, is not timed)."""
    env = gym.make(ENV_ID, model=model)
    env.reset(seed=seed)
    actions = rng.uniform(-1, 1, size=(steps,) + env.action_space.shape)
    env.step(actions[0])
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def _vector_env(model: str, num_envs: int, vector_steps: int, rng: np.random.Generator,
                seed: int) -> tuple:
    """``num_envs`` envs of ``model`` through gym.make_vec, reset and stepped once (the
    kernels compiled or loaded), and ``vector_steps`` batches of random actions for them."""
    vec = gym.make_vec(ENV_ID, num_envs=num_envs, model=model)
    vec.reset(seed=seed)
    vec.step(rng.uniform(-1, 1, size=vec.action_space.shape))
    return vec, rng.uniform(-1, 1, size=(vector_steps,) + vec.action_space.shape)


def surrogate_rung(steps: int = 3000, num_envs: int = 1024, vector_steps: int = 600,
                   seed: int = 0, log=print) -> dict:
    """Env steps/s of the surrogate rung (the fast rung: ``fast_*`` keys), one env through
    gym.make and ``num_envs`` through gym.make_vec, as :func:`phase_rung` measures them."""
    rng = np.random.default_rng(seed)
    single = _single_env_speed("surrogate", steps, rng, seed)
    vec, batches = _vector_env("surrogate", num_envs, vector_steps, rng, seed)
    start = time.perf_counter()
    for a in batches:
        vec.step(a)
    vector = num_envs * vector_steps / (time.perf_counter() - start)
    vec.close()
    log(f"surrogate rung: {single:.0f} env steps/s (one env), {vector:.0f} swimmer-steps/s "
        f"({num_envs} envs through make_vec)")
    return {"fast_rung": "surrogate", "fast_steps_per_s": single,
            "fast_vector_steps_per_s": vector, "fast_vector_envs": num_envs}


def phase_rung(steps: int = 3000, num_envs: int = 1024, vector_steps: int = 600, seed: int = 0,
               log=print) -> dict:
    """Env steps/s of the phase rung: one env through gym.make, and ``num_envs`` through
    gym.make_vec (the array vector env, :class:`~flagella_gym.envs.phase_vector.PhaseVectorEnv`,
    with next-step autoresets and random actions; the decoupled rung's steps/s of the same run
    is the baseline)."""
    rng = np.random.default_rng(seed)
    single = _single_env_speed("phase", steps, rng, seed)
    vec, batches = _vector_env("phase", num_envs, vector_steps, rng, seed)
    with tempfile.TemporaryDirectory() as folder:
        recorded = VectorRecorder(gym.make_vec(ENV_ID, num_envs=num_envs, model="phase"),
                                  os.path.join(folder, "bench.rrd"), every=64)
        recorded.reset(seed=seed)
        recorded.step(batches[0])
        plain_s, recorded_s = 0.0, 0.0
        for part in np.array_split(batches, 4):   # interleaved: both see the same load
            start = time.perf_counter()
            for a in part:
                vec.step(a)
            plain_s += time.perf_counter() - start
            start = time.perf_counter()
            for a in part:
                recorded.step(a)
            recorded_s += time.perf_counter() - start
        start = time.perf_counter()
        recorded.close()                          # the last flush counts
        recorded_s += time.perf_counter() - start
    vector = num_envs * vector_steps / plain_s
    vec.close()
    log(f"phase rung: {single:.0f} env steps/s (one env), {vector:.0f} swimmer-steps/s "
        f"({num_envs} envs through make_vec); recording every 64th swimmer: "
        f"{plain_s / recorded_s:.3f} of that speed")
    return {"phase_steps_per_s": single, "phase_vector_steps_per_s": vector,
            "phase_vector_envs": num_envs,
            "phase_vector_recorded_steps_per_s": num_envs * vector_steps / recorded_s,
            "recorder_speed_ratio": plain_s / recorded_s}


#: The widest spans the envs document (flagella_gym.rungs.spans: activity 3, curvature 1.5).
WIDE_SPANS = {k: v for k, v in MAX_SPANS.items() if k != "viscosity_span"}


def activity_spans(steps: int = 100, seed: int = 0, log=print) -> dict:
    """Decoupled env steps/s under bang-bang actions (all three actions, 0.5 τ steps) at the
    default spans and at :data:`WIDE_SPANS`, and the solver failures of each (the
    well-posedness map's switching case, :func:`~flagella_gym.bench.wellposedness.
    stress_case`)."""
    import inspect

    from .wellposedness import stress_case
    from ..envs.base import SwimmerEnv
    from ..envs.chemotaxis import ChemotaxisEnv
    defaults = {name: inspect.signature(cls).parameters[name].default     # Chemotaxis-v0's
                for cls, name in ((SwimmerEnv, "activity_span"), (SwimmerEnv, "viscosity_span"),
                                  (ChemotaxisEnv, "max_curvature"))}
    out = {}
    for label, spans in (("default", {}), ("wide", WIDE_SPANS)):
        box = tuple({**defaults, **spans}[k] for k in ("activity_span", "viscosity_span",
                                                        "max_curvature"))
        case = stress_case("decoupled", box, 0.5, seed=seed, tau=steps * 0.5, min_steps=1)
        out[f"{label}_activity_steps_per_s"] = case["steps_per_s"]
        out[f"{label}_activity_solver_failures"] = case["failures"]
    out["wide_over_default"] = (out["wide_activity_steps_per_s"]
                                / out["default_activity_steps_per_s"])
    log(f"bang-bang actions: {out['default_activity_steps_per_s']:.1f} steps/s at the default "
        f"spans, {out['wide_activity_steps_per_s']:.1f} at {WIDE_SPANS} "
        f"(ratio {out['wide_over_default']:.3f}); solver failures "
        f"{out['default_activity_solver_failures']} / {out['wide_activity_solver_failures']} "
        f"of {steps}")
    return out


def env_and_raw(model: str, steps: int, seed: int, repeats: int, log=print) -> dict:
    """``repeats`` interleaved rounds of an env episode and its raw replay (:mod:`.repeats`):
    the median env steps/s, the median of the per-round env / raw ratios and its spread, and
    each round's wall times, s, and the steps the episode took (≤ ``steps``: it may end)."""
    _env_run(model, 2, seed)  # compile, build the limit-cycle cache
    _, actions, (env, snap) = _env_run(model, steps, seed)   # an untimed warm-up round
    _raw_run(env, snap, actions)
    env_s, raw_s = [], []
    for _ in range(repeats):
        wall, actions, (env, snap) = _env_run(model, steps, seed)
        env_s.append(wall)
        raw_s.append(_raw_run(env, snap, actions))
    ratio, spread = ratio_stats(env_s, raw_s)
    out = {"steps_per_s": statistics.median([len(actions) / w for w in env_s]),
           "env_over_raw": ratio, "env_over_raw_spread": spread,
           "rounds_s": {"env": env_s, "raw": raw_s}, "episode_steps": len(actions)}
    log(f"{model:>9}: {out['steps_per_s']:.1f} env steps/s ({env.control_interval:g} tau "
        f"each), env / raw solver = {ratio:.3f} (spread {spread:.3f}, {repeats} rounds)")
    return out


def run_env_bench(steps: int = 100, seed: int = 0, num_envs: int = 8, vector_steps: int = 20,
                  repeats: int = 3, log=print) -> dict:
    """Env against raw solver for both models (interleaved rounds), then batched vs sync, the
    phase rung and the activity spans; returns the report."""
    if repeats < 1:
        raise ValueError(f"repeats must be an integer in [1, inf), got {repeats}")
    report: dict = {"steps_per_s": {}, "env_over_raw": {}, "env_over_raw_spread": {},
                    "rounds_s": {}, "episode_steps": {}, "repeats": repeats}
    for model in ("decoupled", "chemoeh"):
        for key, value in env_and_raw(model, steps, seed, repeats, log).items():
            report[key][model] = value
    report["env_over_raw_max"] = max(report["env_over_raw"].values())
    report["vector"] = batched_vs_sync(num_envs, vector_steps, seed, log)
    report["batched_speedup"] = report["vector"]["batched_speedup"]
    report.update(phase_rung(seed=seed, log=log))
    report.update(surrogate_rung(seed=seed, log=log))
    report.update(activity_spans(steps=steps, seed=seed, log=log))
    decoupled = report["steps_per_s"]["decoupled"]
    report["phase_over_decoupled"] = report["phase_steps_per_s"] / decoupled
    report["phase_vector_over_decoupled"] = report["phase_vector_steps_per_s"] / decoupled
    report["fast_over_decoupled"] = report["fast_steps_per_s"] / decoupled
    report["fast_vector_over_decoupled"] = report["fast_vector_steps_per_s"] / decoupled
    return report
