"""Run policies on held-out seeds and tabulate chemotaxis outcomes.

A *policy* is anything with SB3's ``predict(obs, state, episode_start, deterministic)``: a
trained SB3 model or a scripted controller from :mod:`.controllers`.  Episodes use seeds
``seed, seed + 1, …`` so every policy meets the same starting states.
"""

from __future__ import annotations

import contextlib
import os
import threading
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

import gymnasium as gym
import numpy as np

__all__ = ["EpisodeOutcome", "SampledActions", "run_episode", "summarize_outcomes",
           "format_table", "build_policy", "compare_policies", "rung_counts"]


def rung_counts(items: Iterable[str], option: str,
                rungs: Sequence[str] | None = None) -> dict[str, int]:
    """Episodes per rung from ``RUNG=N`` items: ["chemoeh=20", "phase=200"] →
    {"chemoeh": 20, "phase": 200}; ValueError naming ``option`` for an item that is not
    RUNG=N with N ≥ 1 (and, given ``rungs``, RUNG one of them)."""
    counts = {}
    for item in items:
        rung, _, number = item.partition("=")
        rung = rung.strip()
        if not number.isdigit() or int(number) < 1 or (rungs is not None and rung not in rungs):
            allowed = "" if rungs is None else f" with RUNG one of {'|'.join(rungs)}"
            raise ValueError(f"{option} must be RUNG=N{allowed} and N ≥ 1, got {item!r}")
        counts[rung] = int(number)
    return counts


@dataclass(frozen=True)
class EpisodeOutcome:
    """One episode: reached the source?, simulated time (τ), final distance (L), return."""

    seed: int
    success: bool
    time: float
    final_distance: float
    episode_return: float
    steps: int
    solver_failed: bool


def run_episode(env: gym.Env, policy, seed: int, deterministic: bool = True,
                on_step: Callable[[np.ndarray, np.ndarray, float, dict], None] | None = None
                ) -> EpisodeOutcome:
    """Play one episode of ``env`` from ``reset(seed=seed)`` with ``policy``.

    ``on_step(obs, action, reward, info)`` is called after every step (for recording).
    """
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total, steps, done = 0.0, 0, False
    episode_start = np.array([True])
    state = None   # a recurrent policy's memory (sb3-contrib's RecurrentPPO), None otherwise
    while not done:
        action, state = policy.predict(obs, state=state, episode_start=episode_start,
                                       deterministic=deterministic)
        episode_start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        done = terminated or truncated
        if on_step is not None:
            on_step(obs, np.asarray(action), float(reward), info)
    return EpisodeOutcome(seed=seed, success=bool(terminated), time=float(info["time"]),
                          final_distance=float(info.get("distance_to_source", np.nan)),
                          episode_return=total, steps=steps,
                          solver_failed=bool(info["solver_failed"]))


def summarize_outcomes(outcomes: Sequence[EpisodeOutcome]) -> dict[str, float]:
    """success_rate, mean_time (τ, over successful episodes; NaN if none), mean_final_distance
    (L), mean_return, episodes, solver_failures."""
    ok = [o for o in outcomes if o.success]
    return {"success_rate": len(ok) / len(outcomes),
            "mean_time": float(np.mean([o.time for o in ok])) if ok else float("nan"),
            "mean_final_distance": float(np.mean([o.final_distance for o in outcomes])),
            "mean_return": float(np.mean([o.episode_return for o in outcomes])),
            "episodes": len(outcomes),
            "solver_failures": sum(o.solver_failed for o in outcomes)}


def format_table(rows: dict[str, dict[str, float]]) -> str:
    """A Markdown table: one row per policy name."""
    lines = ["| policy | success rate | time to source (τ) | final distance (L) | mean return |",
             "|---|---|---|---|---|"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['success_rate']:.2f} | {r['mean_time']:.0f} | "
                     f"{r['mean_final_distance']:.2f} | {r['mean_return']:.2f} |")
    return "\n".join(lines)


class SampledActions:
    """A trained SB3 policy that draws its actions from its distribution, as it did in
    training, instead of playing the distribution's mean (SB3's ``deterministic=True``).

    The two are different controllers when decisions are short against the swimmer's
    response: a policy trained with Gaussian action noise on 0.5 τ steps can lean on that
    dither (docs/training.md, "Along the ladder").  Every draw seeds torch's CPU generator
    from (``seed``, step number) inside ``torch.random.fork_rng`` under a lock (threads of one
    worker share that generator), so an episode is a pure function of its seed wherever it
    runs, and the generator's state is restored afterwards.  One env's observations, one
    episode per ``reset(seed)``.
    """

    _lock = threading.Lock()

    def __init__(self, model, seed: int):
        self.model = model
        self.seed = int(seed)
        self._step = 0

    def reset(self, seed: int | None = None) -> None:
        """Start an episode's draws from step 0 (from ``seed``'s stream, if given)."""
        if seed is not None:
            self.seed = int(seed)
        self._step = 0

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's ``predict`` with ``deterministic`` ignored: the action is always drawn."""
        import torch
        shape = self.model.observation_space.shape
        if shape is not None and np.shape(observation) != shape:
            raise ValueError(f"observation: SampledActions plays one env, shape {shape}; got "
                             f"{np.shape(observation)}")
        draw = np.random.SeedSequence([self.seed, self._step]).generate_state(1)[0]
        self._step += 1
        with self._lock, torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(draw))
            return self.model.predict(observation, state=state, episode_start=episode_start,
                                      deterministic=False)


# -- several policies on the same seeds, in worker processes ---------------------------------

def build_policy(spec: tuple[str, Any], env: gym.Env):
    """A policy from a picklable spec: ("shipped"|"trained", path), ("sampled", (path, seed)):
    that trained policy drawing its actions (:class:`SampledActions`), ("scripted", gains
    dict), ("random", seed), ("constant", values dict) or ("lookup", SpeedLookupController's
    keyword arguments).  :func:`compare_policies` takes ("random", _) and ("sampled", path)
    and gives them the episode's seed."""
    from .controllers import (ConstantController, CurvatureChemotaxisController,
                              CurvatureGains, RandomController, SpeedLookupController)
    kind, arg = spec
    names = env.unwrapped.action_names
    if kind in ("shipped", "trained"):
        from .training import load_policy
        return load_policy(arg)
    if kind == "sampled":
        from .training import load_policy
        path, seed = arg
        return SampledActions(load_policy(path), seed)
    if kind == "scripted":
        return CurvatureChemotaxisController(names, env.unwrapped.control_interval,
                                             CurvatureGains(**(arg or {})))
    if kind == "random":
        return RandomController(names, seed=arg)
    if kind == "constant":
        return ConstantController(names, arg)
    if kind == "lookup":
        return SpeedLookupController(names, **arg)
    raise ValueError(f"policy kind must be shipped, trained, sampled, scripted, random, "
                     f"constant or lookup, got {kind!r}")


def _one_episode(task: tuple[str, tuple, str, dict, int]) -> tuple[str, EpisodeOutcome]:
    name, spec, env_id, env_kwargs, seed = task
    os.environ["OMP_NUM_THREADS"] = "1"
    import flagella_gym  # noqa: F401  (registers the ids in the worker)
    env = gym.make(env_id, **env_kwargs)
    # one generator per episode: results independent of scheduling
    if spec[0] == "random":
        spec = ("random", seed)
    elif spec[0] == "sampled":
        if not isinstance(spec[1], str):
            raise ValueError(f"policies: compare_policies takes ('sampled', path) and seeds it "
                             f"per episode, got {spec!r}")
        spec = ("sampled", (spec[1], seed))
    try:
        return name, run_episode(env, build_policy(spec, env), seed)
    finally:
        env.close()


def compare_policies(policies: dict[str, tuple[str, Any]], env_id: str, env_kwargs: dict,
                     episodes: int, seed: int = 0, workers: int = 1,
                     progress: bool = False, scheduler: str | None = None,
                     done: dict[str, Sequence[EpisodeOutcome]] | None = None,
                     on_outcome: Callable[[str, EpisodeOutcome], None] | None = None
                     ) -> dict[str, list[EpisodeOutcome]]:
    """Every policy on seeds ``seed … seed + episodes − 1``.

    ``workers`` > 1 spreads the episodes over an embedded Dask cluster of that many processes,
    ``scheduler`` over a running one (policy files must be on a filesystem its workers see).
    An episode is a pure function of its policy and seed, so the outcomes do not depend on
    where they ran, and an episode whose worker is lost is simply run again elsewhere (Dask
    reschedules it).  ``done`` holds outcomes already known (by policy name), which are kept
    and not run again; ``on_outcome(name, outcome)`` is called as each new episode ends (in
    completion order): together they let a long comparison be stored as it goes and resumed.
    """
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer in [1, inf), got {episodes!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer in [1, inf), got {workers!r}")
    results: dict[str, list[EpisodeOutcome]] = {
        name: [o for o in (done or {}).get(name, ()) if seed <= o.seed < seed + episodes]
        for name in policies}
    known = {(name, o.seed) for name, out in results.items() for o in out}
    tasks = [(name, spec, env_id, env_kwargs, seed + i)
             for name, spec in policies.items() for i in range(episodes)
             if (name, seed + i) not in known]
    with contextlib.ExitStack() as stack:
        if not tasks:
            finished: Iterable = ()
        elif workers == 1 and scheduler is None:
            finished = map(_one_episode, tasks)
        else:
            from distributed import as_completed

            from ..sweeps.dask_driver import client_for
            client = stack.enter_context(client_for(scheduler, workers))
            futures = client.map(_one_episode, tasks, pure=False)
            finished = (future.result() for future in as_completed(futures))
        if progress and tasks:
            from tqdm.auto import tqdm
            finished = tqdm(finished, total=len(tasks), unit="episode")
        for name, outcome in finished:
            results[name].append(outcome)
            if on_outcome is not None:
                on_outcome(name, outcome)
    return {name: sorted(out, key=lambda o: o.seed) for name, out in results.items()}
