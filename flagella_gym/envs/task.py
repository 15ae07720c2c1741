"""What an env's task is, as arrays over N swimmers: where it places things at reset, what it
adds to the observation, its reward and its episode end.

The env (:class:`~.base.SwimmerEnv`) owns the swimmer and the step; its task
(:class:`Task`) owns everything task-specific, written once over N swimmers so that a single
env (N = 1) and a vector env stepping N swimmers as arrays (:mod:`flagella_gym.phase.
vector_env`) compute the same numbers with the same operations -- bit for bit.  Swimmers are
addressed by index arrays ``idx`` (k,) into the task's state; per-swimmer quantities come as
arrays with k rows.  Random draws come from ``rngs`` (one ``np.random.Generator`` per indexed
swimmer: its env's ``np_random``), drawn swimmer by swimmer in the single env's order.

Units: lengths in L, time in τ.
"""

from __future__ import annotations

from typing import Protocol, Sequence, runtime_checkable

import numpy as np

__all__ = ["Task", "head_of", "planar_norm"]


@runtime_checkable
class Task(Protocol):
    """The task of N swimmers (module docstring)."""

    #: number of task entries appended to the observation
    extra_size: int

    def reset(self, idx: np.ndarray, heads: np.ndarray, headings: np.ndarray,
              rngs: Sequence[np.random.Generator]) -> None:
        """Place the task for swimmers ``idx`` (k,) starting with heads (k, 2) (L) and
        headings (k,) (rad)."""

    def extra_obs(self, idx: np.ndarray, heads: np.ndarray,
                  rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """Task observation (k, extra_size) of swimmers ``idx`` with heads (k, 2); called once
        per observation (it may keep what it saw)."""

    def reward(self, idx: np.ndarray, before: np.ndarray, after: np.ndarray,
               mu_a: np.ndarray, mu_a_base: float,
               interval: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Reward (k,) of one step from heads ``before`` to ``after`` (k, 2) with motor
        activity ``mu_a`` (k,) held for ``interval`` τ, and its named terms (each (k,))."""

    def terminated(self, idx: np.ndarray, heads: np.ndarray) -> np.ndarray:
        """Task success (k,) bool."""

    def out_of_bounds(self, idx: np.ndarray, heads: np.ndarray) -> np.ndarray:
        """Left the task's domain (k,) bool (the episode is truncated)."""

    def info(self, idx: np.ndarray, heads: np.ndarray) -> dict[str, np.ndarray]:
        """Task entries of ``info`` (each (k, ...))."""


def head_of(pose: np.ndarray, head_major: float) -> tuple[np.ndarray, np.ndarray]:
    """Head centres (N, 2) and headings (N,) (rad: the direction the head points) of base
    poses (N, 3) = (x0, y0, θ0): the head's centre sits ``head_major`` (L) behind the base."""
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    heads = np.stack([pose[:, 0] - head_major * c, pose[:, 1] - head_major * s], axis=1)
    return heads, pose[:, 2] + np.pi


def planar_norm(d: np.ndarray) -> np.ndarray:
    """|d| of planar vectors d (..., 2), written out (np.linalg.norm of one vector goes
    through BLAS and rounds differently from the same norm over rows)."""
    return np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])
