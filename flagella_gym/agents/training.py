"""Train stable-baselines3 agents (PPO by default, SAC optional) on the flagella-gym envs.

What to train is a :class:`TrainConfig`, written as a recipe file in rl-zoo3's layout
(``agents/*.yml``, read by :func:`~.recipes.load_recipe`).

With ``vector_env`` the ``n_envs`` swimmers are one ``gym.make_vec`` env in this process,
through the :class:`~.vec_env.SB3VecEnv` adapter (the phase rung steps them as arrays: the
shipped policy's recipe); otherwise they run in ``SubprocVecEnv`` workers (one process per env,
each with one torch/BLAS thread: on this class of machine extra threads make PPO several times
slower), or, given ``workers`` or ``scheduler``, on the workers of a Dask cluster
(:class:`~.dask_vec_env.DaskVecEnv`: an embedded one of ``workers`` processes, or any
scheduler by address, e.g. workers started on SLURM with dask-jobqueue).

A run folder holds ``config.json`` (the config, plus ``rungs``: the rung(s) trained on),
``checkpoints/`` (every ``checkpoint_every`` steps), ``progress.csv`` (SB3's logger) and
``model.zip`` at the end.  Calling :func:`train` again on the same folder resumes from the
newest checkpoint and trains only the missing steps.
"""

from __future__ import annotations

import collections
import contextlib
import glob
import json
import os
import re
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

__all__ = ["TrainConfig", "train", "load_policy", "SHIPPED_CONFIG", "SHIPPED_POLICY",
           "policy_config", "ALGORITHMS", "algorithm_class"]

# The trained chemotaxis policy that ships with the package (model.zip + config.json).
SHIPPED_POLICY = os.path.join(os.path.dirname(__file__), "policies", "chemotaxis-ppo", "model.zip")

#: algorithm -> (its SB3 class as "module:Class", its policy's name); the names are
#: rl-zoo3's ``--algo`` names, so a recipe reads the same in both
ALGORITHMS: dict[str, tuple[str, str]] = {
    "ppo": ("stable_baselines3:PPO", "MlpPolicy"),
    "sac": ("stable_baselines3:SAC", "MlpPolicy"),
    "ppo_lstm": ("sb3_contrib:RecurrentPPO", "MlpLstmPolicy"),   # sb3-contrib's recurrent PPO
}


def algorithm_class(algorithm: str):
    """The SB3 class of ``algorithm`` (a key of :data:`ALGORITHMS`)."""
    import importlib
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {tuple(ALGORITHMS)}, got {algorithm!r}")
    module, name = ALGORITHMS[algorithm][0].split(":")
    return getattr(importlib.import_module(module), name)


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
    # A trained model.zip (with its run's config.json) whose weights start this run: the
    # ladder's fine-tuning, pretrained on a faster rung; this recipe's algorithm arguments
    # then apply (its policy_kwargs must be the pretrained ones).  None: from scratch.
    fine_tune_from: str | None = None

    def validate(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {tuple(ALGORITHMS)}, got "
                             f"{self.algorithm!r}")
        if not isinstance(self.warm_start_episodes, int) or self.warm_start_episodes < 0:
            raise ValueError("warm_start_episodes must be an integer in [0, inf), got "
                             f"{self.warm_start_episodes!r}")
        for name in ("total_timesteps", "n_envs", "checkpoint_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer in [1, inf), got {value!r}")
        if self.fine_tune_from is not None and self.warm_start_episodes:
            raise ValueError("fine_tune_from and warm_start_episodes: a run starts from one "
                             "of them, not both")

    def check_pretrained(self) -> "TrainConfig":
        """The pretrained run's config (``fine_tune_from``): its model and config.json exist,
        with the same algorithm and env id (ValueError naming ``fine_tune_from`` if not)."""
        source = policy_config(self.fine_tune_from) if os.path.isfile(
            self.fine_tune_from) else None
        if source is None:
            raise ValueError(f"fine_tune_from: no trained model.zip with its config.json at "
                             f"{self.fine_tune_from!r}")
        if (source.algorithm, source.env_id) != (self.algorithm, self.env_id):
            raise ValueError(f"fine_tune_from: {self.fine_tune_from!r} was trained with "
                             f"{source.algorithm} on {source.env_id}, this run is "
                             f"{self.algorithm} on {self.env_id}")
        return source


def _single_thread() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch
    torch.set_num_threads(1)


def _env_factory(config: TrainConfig, rank: int) -> Callable:
    def make():
        import gymnasium as gym
        import flagella_gym  # noqa: F401  (registers the ids in the worker)
        from .success_info import SuccessInfo
        _single_thread()
        # is_success at episode ends, as the array env's SB3VecEnv reports it
        env = SuccessInfo(gym.make(config.env_id, **config.env_kwargs))
        env.reset(seed=config.seed + 1000 * rank)
        return env
    return make


def _make_venv(config: TrainConfig, client=None):
    """The training envs: one vector env through the SB3 adapter, sub-envs on the workers of
    ``client``'s Dask cluster, or one SubprocVecEnv process per env."""
    if client is not None:
        if config.vector_env:
            raise ValueError("workers/scheduler: the phase rung's array vector env "
                             "(vector_env: true) runs in one process; a Dask cluster hosts "
                             "single envs (set vector_env: false in the recipe)")
        from .dask_vec_env import DaskVecEnv
        return DaskVecEnv([_env_factory(config, i) for i in range(config.n_envs)], client)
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
          log: Callable[[str], None] = print, workers: int | None = None,
          scheduler: str | None = None) -> str:
    """Train (or resume) into ``folder``; returns the path of the final ``model.zip``.

    ``workers`` (an embedded Dask cluster of that many processes) or ``scheduler`` (a running
    one's address) put the sub-envs on Dask workers; neither: SubprocVecEnv or the array env.
    The run folder and its results do not depend on where the envs ran.
    """
    config.validate()
    if config.fine_tune_from is not None:
        config.check_pretrained()
    if workers is not None and scheduler is not None:
        raise ValueError("workers and scheduler: give one of them, not both")
    _single_thread()
    from stable_baselines3.common.vec_env import VecMonitor
    os.makedirs(folder, exist_ok=True)
    _write_config(config, folder)
    final = os.path.join(folder, "model.zip")
    if os.path.exists(final):
        log(f"{final} exists: training already finished")
        return final
    with contextlib.ExitStack() as stack:   # closes the envs, then the cluster
        client = None
        if workers is not None or scheduler is not None:
            from ..sweeps.dask_driver import client_for
            client = stack.enter_context(client_for(scheduler, workers or 1))
        venv = VecMonitor(_make_venv(config, client))
        stack.callback(venv.close)
        _learn(config, folder, venv, final, progress, log)
    return final


def _learn(config: TrainConfig, folder: str, venv, final: str, progress: bool,
           log: Callable[[str], None]) -> None:
    """Make (or load the newest checkpoint of) the model, train the missing steps on
    ``venv``, save ``final``."""
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure

    from .progress import TqdmCallback
    venv.seed(config.seed)
    cls = algorithm_class(config.algorithm)
    latest = _latest_checkpoint(folder)
    if latest:
        model = cls.load(latest[0], env=venv, device="cpu")
        log(f"resuming from {latest[0]} ({latest[1]} steps)")
    elif config.fine_tune_from:
        # SB3 rebuilds the buffers and schedules from the recipe's arguments; the network
        # (policy_kwargs) is the pretrained one's, and this run counts its own steps
        arguments = {k: v for k, v in config.hyperparams.items() if k != "policy_kwargs"}
        model = cls.load(config.fine_tune_from, env=venv, device="cpu", **arguments)
        model.set_random_seed(config.seed)
        model.num_timesteps = 0
        # the saved episode buffers are the pretraining rung's: this run's log starts empty
        model.ep_info_buffer = collections.deque(maxlen=model._stats_window_size)
        model.ep_success_buffer = collections.deque(maxlen=model._stats_window_size)
        log(f"fine-tuning {config.fine_tune_from}")
    else:
        model = cls(ALGORITHMS[config.algorithm][1], venv, seed=config.seed, device="cpu",
                    verbose=0, **config.hyperparams)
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
    model.learn(config.total_timesteps - done, callback=CallbackList(callbacks),
                reset_num_timesteps=False)
    model.save(final)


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
    # the rung(s) trained on, the first first: a fine-tuned run's pretraining rungs, then its own
    data["rungs"] = [config.env_kwargs.get("model", "chemoeh")]
    if config.fine_tune_from:
        with open(os.path.join(os.path.dirname(config.fine_tune_from), "config.json")) as f:
            data["rungs"] = json.load(f).get("rungs", []) + data["rungs"]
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
    """Load a trained SB3 model (its algorithm from the run's ``config.json``; PPO without)."""
    _single_thread()
    config = policy_config(path)
    return algorithm_class(config.algorithm if config else "ppo").load(path, device="cpu")


#: The configuration the shipped policy was trained with (its ``config.json``; the same recipe
#: as ``agents/chemotaxis-ppo.yml``, which says why it is what it is).
SHIPPED_CONFIG = policy_config(SHIPPED_POLICY)
