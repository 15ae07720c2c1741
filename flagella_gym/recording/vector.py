"""``VectorRecorder``: record chosen swimmers of a vector env into one rerun file.

Training runs 10²–10³ swimmers at once; looking at a few of them must not slow the rest.  The
recorder wraps a flagella-gym vector env (``gym.make_vec(..., model="phase")`` or the batched
mechanistic envs), keeps the rows of the chosen swimmers (every ``every``-th: 0, k, 2k, … or
an explicit list) in memory and sends them in columns (``send_columns``) every
``flush_every`` steps and on ``close()``.  Each swimmer has its own entity tree::

    swimmers/<i:04d>/lab/swimmer      LineStrips2D: lab centreline at every step
    swimmers/<i:04d>/lab/head         Points2D: head centre
    swimmers/<i:04d>/lab/source       Points2D: the episode's source (chemotaxis)
    swimmers/<i:04d>/scalars/<name>   Scalars: reward, return, episode, distance_to_source, …

on the timelines ``step`` (vector steps since the recorder started) and ``sim_time`` (the
swimmer's episode time, τ).  A new episode (autoreset or ``reset``) starts where the
``episode`` scalar increments and the return restarts at 0.  One row per swimmer and step: in
same-step autoreset mode the last step of an episode is recorded from ``final_info`` (head and
scalars; its centreline is gone with the reset) and the reset state is not recorded.
Recording reads the env and never changes it.
"""

from __future__ import annotations

import os
from typing import Sequence

import gymnasium as gym
import numpy as np
import rerun as rr

from .layout import close_stream, flip, new_stream

__all__ = ["VectorRecorder"]

#: scalar info entries recorded per swimmer when the env has them
_INFO_SCALARS = ("distance_to_source", "concentration", "speed", "mu_a", "curvature")


class VectorRecorder(gym.vector.VectorWrapper):
    """Record swimmers of ``env`` into ``path`` (module docstring).

    Args:
        env: a flagella-gym vector env.
        path: the ``.rrd`` file (its folder is created).
        every: record swimmers 0, every, 2·every, … (ignored if ``swimmers`` is given).
        swimmers: the indices to record.
        flush_every: steps kept in memory between two sends.
        viewer: also stream to a spawned rerun viewer.
    """

    def __init__(self, env: gym.vector.VectorEnv, path: str, every: int = 64,
                 swimmers: Sequence[int] | None = None, flush_every: int = 1024,
                 viewer: bool = False):
        super().__init__(env)
        if swimmers is None:
            if not isinstance(every, int) or every < 1:
                raise ValueError(f"every must be an integer in [1, inf), got {every!r}")
            swimmers = range(0, env.num_envs, every)
        chosen = np.array(sorted(set(int(i) for i in swimmers)), np.int64)
        if chosen.size == 0 or chosen.min() < 0 or chosen.max() >= env.num_envs:
            raise ValueError(f"swimmers must be indices in [0, {env.num_envs - 1}], got "
                             f"{list(swimmers)!r}")
        if not isinstance(flush_every, int) or flush_every < 1:
            raise ValueError(f"flush_every must be an integer in [1, inf), got {flush_every!r}")
        self.swimmers, self.path, self.flush_every = chosen, path, flush_every
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self._rec = new_stream(os.path.basename(path), path, viewer)
        self._step = 0
        self._episode = np.full(chosen.size, -1, np.int64)
        self._return = np.zeros(chosen.size)
        self._prev_done = np.zeros(env.num_envs, bool)
        # rows kept until the next flush: scalars and heads; lab centrelines (k, m, 2)
        self._buffer: list[dict[str, np.ndarray]] = []
        self._strips: list[dict[str, np.ndarray]] = []
        self._pending = 0

    # -- Gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        mask = info.get("_time", np.ones(self.num_envs, bool))
        self._new_episodes(mask[self.swimmers])
        self._record(info, np.zeros(self.num_envs), mask[self.swimmers])
        self._prev_done[mask] = False
        return obs, info

    def step(self, actions):
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        self._step += 1
        done = terminated | truncated
        mode = self.env.metadata.get("autoreset_mode")
        if mode == gym.vector.AutoresetMode.SAME_STEP and done[self.swimmers].any():
            # one row per swimmer and step: a finished episode's last step (its successor's
            # reset state is not recorded; its first row is the next step's)
            last = done[self.swimmers]
            self._record(info["final_info"], rewards, last, centreline=False)
            self._record(info, rewards, ~last)
            self._new_episodes(last)
        else:
            starting = self._prev_done[self.swimmers] & (mode == gym.vector.AutoresetMode.NEXT_STEP)
            self._new_episodes(starting)
            self._record(info, rewards, np.ones(self.swimmers.size, bool))
        self._prev_done = done.copy()
        if self._pending >= self.flush_every:
            self.flush()
        return obs, rewards, terminated, truncated, info

    def close(self, **kwargs):
        if self._rec is not None:
            self.flush()
            close_stream(self._rec)
            self._rec = None
        return super().close(**kwargs)

    # -- recording ---------------------------------------------------------------------
    def _new_episodes(self, which: np.ndarray) -> None:
        self._episode[which] += 1
        self._return[which] = 0.0

    def _record(self, info: dict, rewards: np.ndarray, which: np.ndarray,
                centreline: bool = True) -> None:
        """Keep one row for each chosen swimmer where ``which`` (chosen,) from ``info``: arrays
        over those swimmers, every key in every row (``has_<name>`` false where the info
        lacks an entry), so that the step path has no per-swimmer Python work."""
        idx = self.swimmers[which]
        if idx.size == 0:
            return
        k = idx.size
        self._return[which] += rewards[idx]
        row = {"swimmer": idx, "step": np.full(k, self._step),
               "sim_time": np.asarray(info["time"][idx], float),
               "head": flip(info["head_position"][idx]),
               "reward": np.asarray(rewards[idx], float),
               "return": self._return[which].copy(),
               "episode": self._episode[which].astype(float)}
        for name in (*_INFO_SCALARS, "source"):
            present = name in info
            row[f"has_{name}"] = (np.asarray(info[f"_{name}"][idx], bool) if present
                                  else np.zeros(k, bool))
            shape = (k, 2) if name == "source" else (k,)
            values = np.asarray(info[name][idx], float) if present else np.zeros(shape)
            row[name] = flip(values) if name == "source" else values
        self._buffer.append(row)
        if centreline:
            f = self._fields(idx)
            self._strips.append({"swimmer": idx, "step": row["step"], "sim_time": row["sim_time"],
                                 "strips": np.stack([f["x"], -f["y"]], -1)})  # y flipped
        self._pending += 1

    def _fields(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        """Lab centrelines of swimmers ``idx``: the vector env's ``swimmer_fields`` or, for a
        SyncVectorEnv of single envs, theirs."""
        env = self.env.unwrapped
        if hasattr(env, "swimmer_fields"):
            return env.swimmer_fields(idx)
        rows = [env.envs[i].unwrapped.swimmer_fields() for i in idx]
        return {k: np.array([r[k] for r in rows]) for k in ("x", "y")}

    def flush(self) -> None:
        """Send the kept rows: one ``send_columns`` per swimmer and entity."""
        buffer, strips, self._buffer, self._strips = self._buffer, self._strips, [], []
        self._pending = 0
        if not buffer:
            return
        col = {key: np.concatenate([r[key] for r in buffer]) for key in buffer[0]}
        lab = ({key: np.concatenate([r[key] for r in strips]) for key in strips[0]} if strips
               else {"swimmer": np.zeros(0, np.int64)})
        for i in self.swimmers:
            mine = col["swimmer"] == i
            root = f"swimmers/{i:04d}"
            self._send(f"{root}/lab/head", col, mine,
                       rr.Points2D.columns(positions=col["head"][mine]))
            for name in ("reward", "return", "episode"):
                self._send(f"{root}/scalars/{name}", col, mine,
                           rr.Scalars.columns(scalars=col[name][mine]))
            for name in _INFO_SCALARS:
                sel = mine & col[f"has_{name}"]
                self._send(f"{root}/scalars/{name}", col, sel,
                           rr.Scalars.columns(scalars=col[name][sel]))
            sel = mine & col["has_source"]
            self._send(f"{root}/lab/source", col, sel,
                       rr.Points2D.columns(positions=col["source"][sel]))
            sel = lab["swimmer"] == i
            # one (k, m, 2) array, not a list of k strips: rerun's numpy path converts it at
            # once (the list path converts strip by strip, most of a flush's time)
            self._send(f"{root}/lab/swimmer", lab, sel, rr.LineStrips2D.columns(
                strips=lab["strips"][sel] if sel.any() else []).partition(
                    [1] * int(sel.sum())))

    def _send(self, entity: str, col: dict, rows: np.ndarray, columns) -> None:
        """``send_columns`` of the selected ``rows`` (bool) at their step and sim_time."""
        if not rows.any():
            return
        self._rec.send_columns(entity, indexes=[
            rr.TimeColumn("step", sequence=col["step"][rows]),
            rr.TimeColumn("sim_time", duration=col["sim_time"][rows])], columns=columns)
