"""Train stable-baselines3 agents (PPO by default, SAC optional) on the flagella-gym envs.

What to train is a :class:`TrainConfig`, written as a recipe file in rl-zoo3's layout
(``agents/*.yml``, read by :func:`~.recipes.load_recipe`).

With ``vector_env`` the ``n_envs`` swimmers are one ``gym.make_vec`` env in this process,
through the :class:`~.vec_env.SB3VecEnv` adapter (the phase rung steps them as arrays: the
shipped policy's recipe); otherwise they run in ``SubprocVecEnv`` workers (one process per env,
each with one torch/BLAS thread: on this class of machine extra threads make PPO several times
slower).  A run folder holds ``config.json`` (the config, plus ``rungs``: the rung(s) trained
on), ``checkpoints/`` (every ``checkpoint_every`` steps), ``progress.csv`` (SB3's logger) and
``model.zip`` at the end.  Calling :func:`train` again on the same folder resumes from the
newest checkpoint and trains only the missing steps.
"""

from __future__ import annotations

import glob
import json
import os
import re
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

__all__ = ["TrainConfig", "train", "load_policy", "SHIPPED_CONFIG", "SHIPPED_POLICY",
           "policy_config"]

# The trained chemotaxis policy that ships with the package (model.zip + config.json).
SHIPPED_POLICY = os.path.join(os.path.dirname(__file__), "policies", "chemotaxis-ppo", "model.zip")

ALGORITHMS = ("ppo", "sac")


@dataclass(frozen=True)
class TrainConfig:
    """What to train.  ``env_kwargs`` go to ``gym.make(env_id, **env_kwargs)``."""

    env_id: str = "flagella_gym/Chemotaxis-v0"
    env_kwargs: dict[str, Any] = field(default_factory=lambda: {"model": "decoupled"})
    algorithm: str = "ppo"
    total_timesteps: int = 50_000
    n_envs: int = 2
    seed: int = 0
    checkpoint_every: int = 5_000
    hyperparams: dict[str, Any] = field(default_factory=dict)
    # Episodes of the scripted controller to clone before RL (0: start from scratch).
    warm_start_episodes: int = 0
    # Step the n_envs swimmers as one ``gym.make_vec`` env in this process (SB3VecEnv) instead
    # of SubprocVecEnv workers: for rungs whose vector env is arrays (the phase rung).
    vector_env: bool = False

    def validate(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {self.algorithm!r}")
        if not isinstance(self.warm_start_episodes, int) or self.warm_start_episodes < 0:
            raise ValueError("warm_start_episodes must be an integer in [0, inf), got "
                             f"{self.warm_start_episodes!r}")
        for name in ("total_timesteps", "n_envs", "checkpoint_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer in [1, inf), got {value!r}")


def _single_thread() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch
    torch.set_num_threads(1)


def _env_factory(config: TrainConfig, rank: int) -> Callable:
    def make():
        import gymnasium as gym
        import flagella_gym  # noqa: F401  (registers the ids in the worker)
        _single_thread()
        env = gym.make(config.env_id, **config.env_kwargs)
        env.reset(seed=config.seed + 1000 * rank)
        return env
    return make


def _make_venv(config: TrainConfig):
    """The training envs: one vector env through the SB3 adapter, or one worker per env."""
    if config.vector_env:
        import gymnasium as gym
        from gymnasium.vector import AutoresetMode

        import flagella_gym  # noqa: F401  (registers the ids)
        from .vec_env import SB3VecEnv
        return SB3VecEnv(gym.make_vec(config.env_id, num_envs=config.n_envs,
                                      autoreset_mode=AutoresetMode.SAME_STEP,
                                      **config.env_kwargs))
    from stable_baselines3.common.vec_env import SubprocVecEnv
    return SubprocVecEnv([_env_factory(config, i) for i in range(config.n_envs)])


def _latest_checkpoint(folder: str) -> tuple[str, int] | None:
    found = []
    for path in glob.glob(os.path.join(folder, "checkpoints", "model_*_steps.zip")):
        match = re.search(r"model_(\d+)_steps\.zip$", path)
        if match:
            found.append((int(match.group(1)), path))
    if not found:
        return None
    steps, path = max(found)
    return path, steps


def train(config: TrainConfig, folder: str, progress: bool = True,
          log: Callable[[str], None] = print) -> str:
    """Train (or resume) into ``folder``; returns the path of the final ``model.zip``."""
    config.validate()
    _single_thread()
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecMonitor

    from .progress import TqdmCallback
    os.makedirs(folder, exist_ok=True)
    _write_config(config, folder)
    final = os.path.join(folder, "model.zip")
    if os.path.exists(final):
        log(f"{final} exists: training already finished")
        return final
    venv = VecMonitor(_make_venv(config))
    venv.seed(config.seed)
    cls = PPO if config.algorithm == "ppo" else SAC
    latest = _latest_checkpoint(folder)
    if latest:
        model = cls.load(latest[0], env=venv, device="cpu")
        log(f"resuming from {latest[0]} ({latest[1]} steps)")
    else:
        model = cls("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0,
                    **config.hyperparams)
        if config.warm_start_episodes:
            _warm_start(model, config, log)
    log_path = os.path.join(folder, "progress.csv")
    if os.path.exists(log_path):  # SB3's CSV logger truncates: keep the earlier part
        os.replace(log_path, os.path.join(folder, f"progress-until-{model.num_timesteps}.csv"))
    model.set_logger(configure(folder, ["csv"]))
    done = model.num_timesteps
    callbacks = [CheckpointCallback(max(1, config.checkpoint_every // config.n_envs),
                                    os.path.join(folder, "checkpoints"), name_prefix="model")]
    if progress:
        callbacks.append(TqdmCallback(config.total_timesteps, initial=done))
    try:
        model.learn(config.total_timesteps - done, callback=CallbackList(callbacks),
                    reset_num_timesteps=False)
        model.save(final)
    finally:
        venv.close()
    return final


def _warm_start(model, config: TrainConfig, log: Callable[[str], None]) -> None:
    """Behaviour-clone the scripted controller into ``model``'s policy (PPO only)."""
    if config.algorithm != "ppo":
        raise ValueError("warm_start_episodes applies to algorithm 'ppo' only")
    from .imitation import clone_into, collect_demonstrations
    obs, actions = collect_demonstrations(config.env_id, config.env_kwargs,
                                          config.warm_start_episodes, seed=20_000,
                                          workers=config.n_envs)
    error = clone_into(model.policy, obs, actions, seed=config.seed)
    log(f"warm start: cloned the scripted controller from {len(obs)} steps "
        f"(mean squared action error {error:.4f})")


def _write_config(config: TrainConfig, folder: str) -> None:
    path = os.path.join(folder, "config.json")
    data = asdict(config)
    data["rungs"] = [config.env_kwargs.get("model", "chemoeh")]   # the rung(s) trained on
    if os.path.exists(path):
        with open(path) as f:
            previous = json.load(f)
        previous.pop("rungs", None)
        # a folder written before a field existed holds that field's default
        previous = asdict(TrainConfig(**previous))
        if previous != {k: v for k, v in data.items() if k != "rungs"}:
            raise ValueError(f"folder {folder!r} holds a run with a different config; "
                             "use another folder")
        return
    with open(path, "w") as f:
        json.dump(data, f, indent=2)


def policy_config(model_path: str) -> TrainConfig | None:
    """The :class:`TrainConfig` in the ``config.json`` beside a ``model.zip`` (a run folder or
    the shipped policy), or None when there is none."""
    path = os.path.join(os.path.dirname(model_path), "config.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        data = json.load(f)
    data.pop("rungs", None)   # written for readers; it follows from env_kwargs
    return TrainConfig(**data)


def load_policy(path: str):
    """Load a trained SB3 model (PPO or SAC, from the run's ``config.json`` when present)."""
    from stable_baselines3 import PPO, SAC
    _single_thread()
    config = policy_config(path)
    algorithm = config.algorithm if config else "ppo"
    return (PPO if algorithm == "ppo" else SAC).load(path, device="cpu")


#: The configuration the shipped policy was trained with (its ``config.json``; the same recipe
#: as ``agents/chemotaxis-ppo.yml``, which says why it is what it is).
SHIPPED_CONFIG = policy_config(SHIPPED_POLICY)
