"""``RecordEpisode``: a Gymnasium wrapper that records each episode of a swimmer env to rerun.

One private :class:`rerun.RecordingStream` per wrapper, so envs in vector-env workers never share
a global stream; give each worker its own ``name_prefix`` (or folder).  Files are written
headless (``<folder>/<name_prefix>-<episode>.rrd``); ``viewer=True`` also streams to a spawned
viewer.  A recording is finished (flushed, footer written) when its episode ends -- also on a
solver failure, and on ``close()`` or an exception in ``step``.
"""

from __future__ import annotations

import os
from typing import Callable

import gymnasium as gym
import numpy as np
import rerun as rr

from ..envs.fields import FIELD_CMAP, LOG_C_LIMITS
from .layout import (close_stream, colour_image, episode_blueprint, flip, log_flagellum, log_lab,
                     new_stream, set_times)

__all__ = ["RecordEpisode"]

_FIELD_PIXELS = 200


class RecordEpisode(gym.Wrapper):
    """Record episodes of a flagella-gym env (``Swim-v0``, ``Chemotaxis-v0``) to ``.rrd`` files.

    Args:
        env: a flagella-gym env (possibly wrapped).
        folder: where the files go (created).
        name_prefix: file names ``<name_prefix>-<episode:04d>.rrd``.
        episode_trigger: which episode indices (0, 1, …) to record; default all.
        viewer: also stream to a spawned rerun viewer.
    """

    def __init__(self, env: gym.Env, folder: str, name_prefix: str = "episode",
                 episode_trigger: Callable[[int], bool] | None = None, viewer: bool = False):
        super().__init__(env)
        self.folder, self.name_prefix = folder, name_prefix
        self.episode_trigger = episode_trigger or (lambda _: True)
        self.viewer = viewer
        self.episode_id = -1
        self.paths: list[str] = []
        self._rec: rr.RecordingStream | None = None
        os.makedirs(folder, exist_ok=True)

    # -- Gymnasium API -----------------------------------------------------------------
    def reset(self, **kwargs):
        self._finish()
        obs, info = self.env.reset(**kwargs)
        self.episode_id += 1
        if self.episode_trigger(self.episode_id):
            self._start()
            self._log_step(0, info, reward=None, action=None)
        return obs, info

    def step(self, action):
        try:
            obs, reward, terminated, truncated, info = self.env.step(action)
        except BaseException:
            self._finish()
            raise
        if self._rec is not None:
            self._step += 1
            self._return += reward
            self._log_step(self._step, info, reward, np.asarray(action, float))
            if terminated or truncated:
                self._finish()
        return obs, reward, terminated, truncated, info

    def close(self):
        self._finish()
        super().close()

    # -- recording ---------------------------------------------------------------------
    def _start(self) -> None:
        path = os.path.join(self.folder, f"{self.name_prefix}-{self.episode_id:04d}.rrd")
        self._rec = new_stream(f"{self.name_prefix}-{self.episode_id}", path, self.viewer)
        self._rec.send_blueprint(episode_blueprint())
        self._step, self._return, self._kymo = 0, 0.0, []
        self.paths.append(path)
        self._log_static()

    def _log_static(self) -> None:
        env = self.env.unwrapped
        rec = self._rec
        field = getattr(env, "field", None)
        if field is not None:
            centre = 0.5 * (env.source + env.head_state()["head"])
            half = float(np.linalg.norm(env.source - centre)) + 3.0  # 3 L beyond both ends
            lo, hi = centre - half, centre + half
            d = (hi - lo) / _FIELD_PIXELS
            xs = lo[0] + d[0] * (np.arange(_FIELD_PIXELS) + 0.5)
            ys = hi[1] - d[1] * (np.arange(_FIELD_PIXELS) + 0.5)   # row 0 at the top
            image = colour_image(field.log_concentration(xs, ys), *LOG_C_LIMITS, FIELD_CMAP)
            rec.log("lab/field", rr.Image(image, draw_order=-10.0), static=True)
            rec.log("lab/field", rr.Transform3D(translation=[lo[0], -hi[1], 0.0],
                                                scale=[d[0], d[1], 1.0]), static=True)
            rec.log("lab/source", rr.Points2D(flip(env.source), radii=getattr(
                env, "source_radius", 0.2), colors=[[255, 200, 0, 120]]), static=True)

    def _log_step(self, step: int, info: dict, reward: float | None,
                  action: np.ndarray | None) -> None:
        env, rec = self.env.unwrapped, self._rec
        f = env.swimmer_fields()
        set_times(rec, step, info["time"])
        log_lab(rec, f["x"], f["y"], np.asarray(info["head_position"]),
                env.base_params.head_major, np.array(env.head_path()))
        log_flagellum(rec, f["s"], f["gamma"], f["n_plus"], f["n_minus"])
        self._kymo.append(f["gamma"].copy())
        self._log_scalars(info, reward, action)

    def _log_scalars(self, info: dict, reward: float | None, action: np.ndarray | None) -> None:
        rec, env = self._rec, self.env.unwrapped
        if reward is not None:
            rec.log("scalars/reward", rr.Scalars([reward]))
            rec.log("scalars/return", rr.Scalars([self._return]))
        if action is not None:
            for name, a in zip(env.action_names, np.ravel(action)):
                rec.log(f"scalars/action/{name}", rr.Scalars([float(a)]))
        for name in ("mu_a", "sp", "curvature"):
            rec.log(f"scalars/params/{name}", rr.Scalars([float(info[name])]))
        for name in ("concentration", "speed", "distance_to_source"):
            if name in info:
                rec.log(f"scalars/{name}", rr.Scalars([float(info[name])]))

    def _finish(self) -> None:
        if self._rec is None:
            return
        rec, self._rec = self._rec, None
        if self._kymo:
            rec.log("kymograph/gamma", rr.Tensor(np.array(self._kymo), dim_names=("step", "s")))
        close_stream(rec)
