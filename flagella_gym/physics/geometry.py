"""The flagellum's centreline from its tangent angles, in the head frame:
r(s) = ∫₀ˢ (cos γ, sin γ) ds'."""

from __future__ import annotations

import numpy as np

__all__ = ["head_frame_centreline", "uniform_centreline"]


def head_frame_centreline(gamma: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r^H(s) = ∫₀ˢ (cos γ, sin γ) ds' for γ of shape (..., m) on nodes s (m,) (L); returns
    (x, y), each (..., m), by the trapezoid rule."""
    # imported here: scipy.integrate costs every command that imports the layout 0.5 s
    from scipy.integrate import cumulative_trapezoid
    x = cumulative_trapezoid(np.cos(gamma), s, axis=-1, initial=0.0)
    y = cumulative_trapezoid(np.sin(gamma), s, axis=-1, initial=0.0)
    return x, y


def uniform_centreline(gamma: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) (..., m) of tangent angles γ (..., m) on nodes h apart: the trapezoid rule of
    :func:`head_frame_centreline` without scipy's per-call overhead (the fast rung draws its
    swimmer with it on every step)."""
    c, s = np.cos(gamma), np.sin(gamma)
    x, y = np.zeros_like(gamma), np.zeros_like(gamma)
    np.cumsum(0.5 * h * (c[..., 1:] + c[..., :-1]), axis=-1, out=x[..., 1:])
    np.cumsum(0.5 * h * (s[..., 1:] + s[..., :-1]), axis=-1, out=y[..., 1:])
    return x, y
