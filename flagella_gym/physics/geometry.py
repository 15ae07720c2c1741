"""The flagellum's centreline from its tangent angles, in the head frame:
r(s) = ∫₀ˢ (cos γ, sin γ) ds'."""

from __future__ import annotations

import numpy as np

__all__ = ["head_frame_centreline", "uniform_centreline"]


def head_frame_centreline(gamma: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r^H(s) = ∫₀ˢ (cos γ, sin γ) ds' for γ of shape (..., m) on nodes s (m,) (L); returns
    (x, y), each (..., m), by the trapezoid rule."""
    return _cumulative_trapezoid(np.cos(gamma), s), _cumulative_trapezoid(np.sin(gamma), s)


def _cumulative_trapezoid(f: np.ndarray, s: np.ndarray) -> np.ndarray:
    """∫₀ˢ f ds' on the nodes s (m,) for f (..., m), starting at 0: scipy's
    ``cumulative_trapezoid(f, s, axis=-1, initial=0)`` to the last bit (the same operations in
    the same order), without importing scipy.integrate, which costs a command 0.4 s."""
    out = np.zeros(np.shape(f))
    np.cumsum(np.diff(s) * (f[..., 1:] + f[..., :-1]) / 2.0, axis=-1, out=out[..., 1:])
    return out


def uniform_centreline(gamma: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) (..., m) of tangent angles γ (..., m) on nodes h apart: the trapezoid rule of
    :func:`head_frame_centreline` without scipy's per-call overhead (the fast rung draws its
    swimmer with it on every step)."""
    c, s = np.cos(gamma), np.sin(gamma)
    x, y = np.zeros_like(gamma), np.zeros_like(gamma)
    np.cumsum(0.5 * h * (c[..., 1:] + c[..., :-1]), axis=-1, out=x[..., 1:])
    np.cumsum(0.5 * h * (s[..., 1:] + s[..., :-1]), axis=-1, out=y[..., 1:])
    return x, y
