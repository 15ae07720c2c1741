"""The phase rung as a vector env: N phase-reduced swimmers stepped as arrays.

``gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=N, model="phase")`` (and ``Swim-v0``)
returns a :class:`PhaseVectorEnv`.  It is ``SyncVectorEnv`` over N single phase envs -- same
spaces, seeds, autoreset modes (next-step, same-step, disabled with ``reset_mask``), info
layout (``key`` arrays with ``_key`` masks) and the same numbers bit for bit -- but one step is
a handful of array operations over all swimmers: the action map
(:func:`~flagella_gym.parameters.physical_controls`), one compiled model step
(:class:`~flagella_gym.phase.swimmer.PhaseSwimmers`), the observations' table look-ups, and the
env's task
(:class:`~flagella_gym.envs.task.Task`, the same code a single env runs with N = 1).  Only
resets (and ``sensing_noise`` draws) loop over swimmers, because each swimmer draws from its
own ``np_random`` as its single env would.

Rendering is not supported here (``render_mode`` must be None): record chosen swimmers with
:class:`flagella_gym.recording.VectorRecorder`, or a single env with ``RecordEpisode``.

Arguments: those of the single env (``model="phase"``), plus ``num_envs``,
``autoreset_mode`` and ``parallel`` (step the swimmers on all numba threads: same results;
default: when ``num_envs`` ≥ 256).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..models.bodies import rigid_to_lab
from ..parameters import physical_controls
from ..phase.swimmer import PhaseSwimmers
from ..physics.geometry import uniform_centreline
from ..rungs import START_PHASES, get_rung
from .base import OBS_BOUND
from .task import head_of, planar_norm

__all__ = ["PhaseVectorEnv"]

#: swimmers from which the model is stepped on all numba threads by default
PARALLEL_FROM = 256


def _add(out: dict, info: dict, mask: np.ndarray, n: int) -> dict:
    """Merge ``info`` (leaves (n, ...) arrays, valid where ``mask``) into the vector info
    ``out`` as ``SyncVectorEnv`` lays it out: each key an (n, ...) array (zeros where an env
    has no value) beside a bool mask ``_key``; nested dicts recursively.  An all-false mask
    adds nothing (no env has the keys); where every env has a key that ``out`` lacks, the
    leaf itself is taken (leaves are made afresh each step)."""
    if not mask.any():
        return out
    every = bool(mask.all())
    for key, value in info.items():
        if isinstance(value, dict):
            array = _add(out.get(key, {}), value, mask, n)
        else:
            array = out.get(key)
            if array is None and every:
                array = value
            else:
                if array is None:
                    array = np.zeros((n,) + value.shape[1:], value.dtype)
                array[mask] = value[mask]
        flags = out.get(f"_{key}")
        if flags is None:
            flags = np.ones(n, bool) if every else np.zeros(n, bool)
        flags[mask] = True
        out[key], out[f"_{key}"] = array, flags
    return out


def _spread(values: dict, idx: np.ndarray, n: int) -> dict:
    """Leaves (k, ...) for swimmers ``idx`` (sorted, distinct) → (n, ...) arrays (zeros
    elsewhere; the leaves themselves when ``idx`` is every swimmer)."""
    out = {}
    for key, v in values.items():
        if isinstance(v, dict):
            out[key] = _spread(v, idx, n)
        else:
            v = np.asarray(v)
            if idx.size == n:
                out[key] = v
                continue
            full = np.zeros((n,) + v.shape[1:], v.dtype)
            full[idx] = v
            out[key] = full
    return out


class _Picked(Sequence):
    """The generators of swimmers ``idx``, looked up only if a task draws (most steps draw
    nothing: a list of 1024 of them each step cost more than the task's arithmetic)."""

    def __init__(self, rngs: list, idx: np.ndarray):
        self._rngs, self._idx = rngs, idx

    def __len__(self) -> int:
        return len(self._idx)

    def __getitem__(self, k):
        return self._rngs[self._idx[k]]


class PhaseVectorEnv(VectorEnv):
    """N phase-reduced swimmers of one env id, stepped as arrays (module docstring).

    Another rung whose swimmers are arrays with the same interface (``reset``, ``step``,
    ``fields``, ``pose``, ``t``) subclasses it, naming its ``model``, its step counter's
    ``statistics_key`` and its arrays (:meth:`_arrays`).

    Args:
        env_id: ``"flagella_gym/Swim-v0"`` or ``"flagella_gym/Chemotaxis-v0"``.
        num_envs: number of swimmers (≥ 1).
        autoreset_mode: as for ``SyncVectorEnv`` (default next-step).
        parallel: step the model on all numba threads (None: when num_envs ≥ 256).
        **kwargs: the single env's options; ``model`` must be ``"phase"``.
    """

    #: the rung whose swimmers these are, and the single env's step counter in info["solver"]
    model = "phase"
    statistics_key = "phase_steps"

    def __init__(self, env_id: str, num_envs: int = 1,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 parallel: bool | None = None, **kwargs: Any):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer in [1, inf), got {num_envs!r}")
        if kwargs.get("model") != self.model:
            raise ValueError(f"{type(self).__name__} needs model={self.model!r}, got "
                             f"{kwargs.get('model')!r}")
        if kwargs.get("render_mode") is not None:
            raise ValueError(f"render_mode must be None for the {self.model} vector env "
                             "(record chosen swimmers with flagella_gym.recording.VectorRecorder)")
        # one single env, never stepped: it checks the options and holds the settings
        self.template = template = gym.make(env_id, **kwargs).unwrapped
        self.num_envs = num_envs
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**template.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        self.single_action_space = template.action_space
        self.single_observation_space = template.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.swimmers, self._start_phases = self._arrays(
            template, num_envs, num_envs >= PARALLEL_FROM if parallel is None else bool(parallel))
        self.task = template.make_task(num_envs)
        base = template.base_params
        self._base_controls = np.array([base.mu_a, base.sp, base.curvature])
        self._controls = np.tile(self._base_controls, (num_envs, 1))
        self._action = np.zeros((num_envs, len(template.action_names)))
        self._steps = np.zeros(num_envs, np.int64)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._autoreset = np.zeros(num_envs, bool)
        self._obs = np.zeros((num_envs,) + self.single_observation_space.shape, np.float32)

    def _arrays(self, template, num_envs: int, parallel: bool):
        """The rung's swimmer arrays for ``num_envs`` swimmers of the single env
        ``template``, and what their ``reset`` takes for each of the START_PHASES starts."""
        tables = get_rung("phase").tables(template.base_params, template.options,
                                          template._spans(), template.action_names)
        return (PhaseSwimmers(tables, num_envs, parallel=parallel),
                tables.snapshot_phases(tables.base_index()))

    # -- pieces of reset and step, over index arrays of swimmers -----------------------
    def _heads(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return head_of(self.swimmers.pose[idx], self.template.base_params.head_major)

    def _start(self, idx: np.ndarray, seeds: list[int | None]) -> None:
        """Start swimmers ``idx`` as their single envs' reset(seed=...) would."""
        for i, seed in zip(idx, seeds):
            if seed is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seed)
        draws = [(int(self._rngs[i].integers(START_PHASES)),
                  float(self._rngs[i].uniform(-math.pi, math.pi))) for i in idx]
        mask = np.zeros(self.num_envs, bool)
        mask[idx] = True
        phase, pose = np.zeros(self.num_envs), np.zeros((self.num_envs, 3))
        phase[idx] = self._start_phases[[k for k, _ in draws]]
        pose[idx, 2] = [h for _, h in draws]
        self._controls[idx] = self._base_controls
        self.swimmers.reset(mask, phase, pose, self._controls)
        self._action[idx] = 0.0
        self._steps[idx] = 0
        heads, headings = self._heads(idx)
        self.task.reset(idx, heads, headings, [self._rngs[i] for i in idx])

    def _observe(self, idx: np.ndarray, heads: np.ndarray | None = None) -> np.ndarray:
        """Observations (k, size) float32 of swimmers ``idx`` (the task sees them once);
        ``heads`` (k, 2): their head centres if the caller has them."""
        t = self.template
        f = self.swimmers.fields(t._sensor_index, rows=idx)
        parts = [f["gamma"] / 2.0]
        if t.observe_motors:
            parts += [f["n_plus"], f["n_minus"]]
        if t.observe_params:
            parts.append(self._action[idx])
        heads = self._heads(idx)[0] if heads is None else heads
        parts.append(self.task.extra_obs(idx, heads, _Picked(self._rngs, idx)))
        return np.clip(np.concatenate(parts, axis=1), -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def _info(self, idx: np.ndarray,
              head_state: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
        """The single envs' info entries of swimmers ``idx`` (each (k, ...)); ``head_state``:
        their (heads, headings) if the caller has them."""
        heads, headings = self._heads(idx) if head_state is None else head_state
        c = self._controls[idx]
        # time: minus the start time 0.0, as the single env subtracts its _t0
        return {"head_position": heads, "heading": headings, "time": self.swimmers.t[idx] - 0.0,
                "mu_a": c[:, 0], "sp": c[:, 1], "curvature": c[:, 2],
                "solver_failed": np.zeros(len(idx), bool),
                "solver": {self.statistics_key: self._steps[idx]},
                **self.task.info(idx, heads)}

    def _reset_infos(self, idx: np.ndarray) -> dict:
        return _spread(self._info(idx), idx, self.num_envs)

    def swimmer_fields(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The state along the flagella of swimmers ``rows`` (k,), each (k, m): ``s``
        (m,), lab centreline ``x``, ``y`` (L), ``gamma`` (rad, head frame), ``n_plus``,
        ``n_minus`` -- as each single env's ``swimmer_fields`` (for recorders)."""
        rows = np.asarray(rows, np.int64)
        s = self.template._s
        f = self.swimmers.fields(np.arange(s.size), rows=rows)
        f["x"], f["y"] = uniform_centreline(f["gamma"], s[1] - s[0])
        lab = rigid_to_lab(dict(f), self.swimmers.pose[rows])
        return {"s": s, **{k: lab[k] for k in ("x", "y", "gamma", "n_plus", "n_minus")}}

    # -- Gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """As ``SyncVectorEnv.reset`` (``options["reset_mask"]`` resets only those envs)."""
        n = self.num_envs
        if seed is None:
            seed = [None] * n
        elif isinstance(seed, int):
            seed = [seed + i for i in range(n)]
        if len(seed) != n:
            raise ValueError(f"seed must be an int, None or a list of num_envs={n} seeds, got "
                             f"{len(seed)}")
        mask = np.ones(n, bool)
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},) "
                                 f"with a True value, got {mask!r}")
        idx = np.flatnonzero(mask)
        self._start(idx, [seed[i] for i in idx])
        self._autoreset[idx] = False
        self._obs[idx] = self._observe(idx)
        return self._obs.copy(), _add({}, self._reset_infos(idx), mask, n)

    def step(self, actions):
        """As ``SyncVectorEnv.step`` over the single phase envs (module docstring)."""
        n, t = self.num_envs, self.template
        actions = np.asarray(actions, dtype=float).reshape((n,) + t.action_space.shape)
        if not np.all(np.isfinite(actions)):
            raise ValueError(f"actions must be finite, got {actions!r}")
        actions = np.clip(actions, -1.0, 1.0)
        if self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset.any():
            raise ValueError("autoreset_mode is disabled: reset the finished envs "
                             "(reset(options={'reset_mask': ...})) before stepping them")
        resetting = (self._autoreset.copy() if self.autoreset_mode == AutoresetMode.NEXT_STEP
                     else np.zeros(n, bool))
        moving = np.flatnonzero(~resetting)
        before, _ = self._heads(moving)
        changed = moving[np.any(actions[moving] != self._action[moving], axis=1)]
        self._controls[changed] = physical_controls(actions[changed], t.action_names,
                                                    t.base_params, *t._spans())
        self._action[moving] = actions[moving]
        dt = np.ones(n)
        dt[moving] = (self.swimmers.t[moving] + t.control_interval) - self.swimmers.t[moving]
        self.swimmers.step(self._controls, dt, active=~resetting)
        self._steps[moving] += 1

        after, headings = self._heads(moving)      # once: reward, observation and info
        reward, terms = self.task.reward(moving, before, after, self._controls[moving, 0],
                                         t.base_params.mu_a, t.control_interval)
        obs = self._observe(moving, after)
        terminated = self.task.terminated(moving, after)
        truncated = ~terminated & ((self.swimmers.t[moving] - 0.0 >= t.max_time - 1e-9)
                                   | self.task.out_of_bounds(moving, after))
        step_info = {**self._info(moving, (after, headings)), "reward_terms": terms,
                     "speed": planar_norm(after - before) / t.control_interval}
        rewards, terms_full = np.zeros(n), np.zeros(n, bool)
        truncs = np.zeros(n, bool)
        rewards[moving], terms_full[moving], truncs[moving] = reward, terminated, truncated
        self._obs[moving] = obs
        step_info = _spread(step_info, moving, n)
        done = terms_full | truncs
        infos: dict = {}
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            finished = np.flatnonzero(done)
            final_obs = np.full(n, None, dtype=object)
            for i in finished:
                final_obs[i] = self._obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"], infos["_final_info"] = _add({}, step_info, done, n), done.copy()
            resetting = done
        stepped = np.zeros(n, bool)
        stepped[moving] = True
        infos = _add(infos, step_info, stepped & ~resetting, n)
        idx = np.flatnonzero(resetting)
        if idx.size:
            self._start(idx, [None] * idx.size)
            self._obs[idx] = self._observe(idx)
            infos = _add(infos, self._reset_infos(idx), resetting, n)
        self._autoreset = done
        return self._obs.copy(), rewards, terms_full, truncs, infos
