"""Training recipes as hyperparameter files in rl-zoo3's layout (``agents/*.yml``).

A recipe is one YAML file.  Its env id's block is what rl-zoo3 reads (``python -m
rl_zoo3.train --algo ppo --env flagella_gym/Chemotaxis-v0 -conf agents/<file>.yml``):
``n_timesteps``, ``n_envs``, ``policy``, ``env_kwargs`` and the algorithm's own arguments;
a ``flagella-gym`` block holds what only ``flagella-gym train --config FILE`` reads (the
algorithm, seed, checkpoints, behaviour-cloning warm start, whether the swimmers are one array
vector env), which rl-zoo3 ignores::

    flagella_gym/Chemotaxis-v0:
      n_timesteps: 4000000
      n_envs: 64
      policy: MlpPolicy
      env_kwargs: {model: phase, control_interval: 2.0}
      n_steps: 128
      ...
    flagella-gym:
      algorithm: ppo
      seed: 0
      checkpoint_every: 100000
      warm_start_episodes: 0
      vector_env: true

:func:`load_recipe` turns a file into a :class:`~.training.TrainConfig`, :func:`recipe_yaml`
a config into such a file.
"""

from __future__ import annotations

import os
from typing import Any

import yaml

from .training import ALGORITHMS, TrainConfig

__all__ = ["load_recipe", "recipe_yaml", "OWN_KEYS", "RECIPE_BLOCK"]

#: the block of a recipe that only flagella-gym reads
RECIPE_BLOCK = "flagella-gym"
#: the keys of that block (TrainConfig fields rl-zoo3 has no name for)
OWN_KEYS = ("algorithm", "seed", "checkpoint_every", "warm_start_episodes", "vector_env",
            "fine_tune_from")
#: keys of the env block that are not the algorithm's arguments
_ENV_BLOCK_KEYS = ("n_timesteps", "n_envs", "policy", "env_kwargs")
POLICY = "MlpPolicy"


def load_recipe(path: str) -> TrainConfig:
    """The :class:`TrainConfig` a recipe file describes (ValueError naming what is wrong)."""
    if not os.path.isfile(path):
        raise ValueError(f"config: no recipe file {path!r} (the recipes are agents/*.yml)")
    with open(path) as f:
        data = yaml.safe_load(f)
    if not isinstance(data, dict):
        raise ValueError(f"config: {path} is not a mapping of an env id to its hyperparameters")
    own = data.pop(RECIPE_BLOCK, None) or {}
    if len(data) != 1:
        raise ValueError(f"config: {path} must hold exactly one env id block (besides "
                         f"{RECIPE_BLOCK!r}), got {sorted(data)}")
    (env_id, block), = data.items()
    block = dict(block or {})
    unknown = sorted(set(own) - set(OWN_KEYS))
    if unknown:
        raise ValueError(f"config: {path}: the {RECIPE_BLOCK!r} block takes {OWN_KEYS}, got "
                         f"{unknown}")
    algorithm = own.get("algorithm", "ppo")
    expected = ALGORITHMS[algorithm][1] if algorithm in ALGORITHMS else POLICY
    policy = block.pop("policy", expected)
    if policy != expected:
        raise ValueError(f"config: {path}: policy must be {expected!r} for algorithm "
                         f"{algorithm!r}, got {policy!r}")
    if "n_timesteps" not in block:
        raise ValueError(f"config: {path}: the {env_id!r} block needs n_timesteps")
    config = TrainConfig(env_id=env_id, env_kwargs=dict(block.pop("env_kwargs", None) or {}),
                         total_timesteps=_integer(block.pop("n_timesteps"), "n_timesteps"),
                         n_envs=_integer(block.pop("n_envs", 1), "n_envs"),
                         hyperparams=block, **own)
    config.validate()
    return config


def recipe_yaml(config: TrainConfig, comment: str = "") -> str:
    """``config`` as a recipe file's text (``comment`` lines first, each prefixed ``# ``)."""
    block: dict[str, Any] = {"n_timesteps": config.total_timesteps, "n_envs": config.n_envs,
                             "policy": ALGORITHMS[config.algorithm][1],
                             "env_kwargs": dict(config.env_kwargs),
                             **config.hyperparams}
    data = {config.env_id: block, RECIPE_BLOCK: {k: getattr(config, k) for k in OWN_KEYS}}
    head = "".join(f"# {line}\n".replace("# \n", "#\n") for line in comment.splitlines())
    return head + yaml.dump(data, Dumper=_RecipeDumper, sort_keys=False,
                            default_flow_style=False, allow_unicode=True)


class _RecipeDumper(yaml.SafeDumper):
    """Block style, but lists (and tuples) on one line, as rl-zoo3's files write them."""


def _flow_sequence(dumper: yaml.SafeDumper, data) -> yaml.Node:
    return dumper.represent_sequence("tag:yaml.org,2002:seq", list(data), flow_style=True)


_RecipeDumper.add_representer(list, _flow_sequence)
_RecipeDumper.add_representer(tuple, _flow_sequence)


def _integer(value: Any, name: str) -> int:
    """Recipes may write step counts as floats (rl-zoo3's ``!!float 4e6``)."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value
