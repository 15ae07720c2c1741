"""Chemoattractant fields in the plane, in units of the flagellum length L.

Each field gives the concentration c(x) and its gradient ∇c(x) analytically, for points of
shape (..., 2).  Concentrations are non-dimensional (peak or reference value 1).

* :class:`PointSource` -- steady diffusion from a point source releasing at a constant rate
  into 3D fluid, seen in the swimming plane: c = a / max(|x − x_s|, a), i.e. 1/r outside a
  core of radius ``core`` (a) and 1 inside it (the source's own size).
* :class:`GaussianBlob` -- c = exp(−|x − x_s|² / (2σ²)).
* :class:`LinearGradient` -- c = 1 + g·(x − x_ref), clipped at 0; ``g`` a vector.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import check_range

__all__ = ["Field", "PointSource", "GaussianBlob", "LinearGradient", "LOG_C_LIMITS",
           "FIELD_CMAP", "point_source_concentration", "gaussian_concentration",
           "linear_concentration"]

#: Colour scale every picture of a field uses: log10 c from 10⁻² to 1, matplotlib "Purples".
LOG_C_LIMITS = (-2.0, 0.0)
FIELD_CMAP = "Purples"


def point_source_concentration(points: np.ndarray, source, core) -> np.ndarray:
    """c = core / max(|x − source|, core) at points (..., 2); ``source`` (..., 2) and ``core``
    (...) broadcast against them (one field per swimmer in a vector env)."""
    d = np.asarray(points, float) - source
    r = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])
    return core / np.maximum(r, core)


def gaussian_concentration(points: np.ndarray, source, width) -> np.ndarray:
    """c = exp(−|x − source|² / (2 width²)) at points (..., 2) (parameters broadcast)."""
    d = np.asarray(points, float) - source
    return np.exp(-(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) / (2.0 * width ** 2))


def linear_concentration(points: np.ndarray, slope, reference) -> np.ndarray:
    """c = max(0, 1 + slope·(x − reference)) at points (..., 2); ``slope``, ``reference``
    (..., 2) broadcast."""
    d = np.asarray(points, float) - reference
    g = np.asarray(slope, float)
    return np.maximum(0.0, 1.0 + (d[..., 0] * g[..., 0] + d[..., 1] * g[..., 1]))


class Field:
    """Base class: subclasses implement :meth:`concentration` and :meth:`gradient`."""

    def concentration(self, points: np.ndarray) -> np.ndarray:
        """c at ``points`` (..., 2) -> (...)."""
        raise NotImplementedError

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """∇c at ``points`` (..., 2) -> (..., 2)."""
        raise NotImplementedError

    def log_concentration(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """log10 c on the grid ``xs`` (w,) × ``ys`` (h,) -> (h, w), floored at the bottom of
        :data:`LOG_C_LIMITS` (for pictures)."""
        grid = np.stack(np.meshgrid(xs, ys), axis=-1)
        return np.log10(np.maximum(self.concentration(grid), 10.0 ** LOG_C_LIMITS[0]))


@dataclass(frozen=True)
class PointSource(Field):
    """c = core / max(r, core), r the distance to ``source`` (L); ``core`` in (0, inf)."""

    source: tuple[float, float] = (0.0, 0.0)
    core: float = 0.5

    def __post_init__(self) -> None:
        check_range("core", self.core, low=0.0, low_open=True)

    def concentration(self, points: np.ndarray) -> np.ndarray:
        return point_source_concentration(points, self.source, self.core)

    def gradient(self, points: np.ndarray) -> np.ndarray:
        d = np.asarray(points, float) - self.source
        r = np.linalg.norm(d, axis=-1, keepdims=True)
        outside = r > self.core
        # d/dx (a/r) = −a x / r³ outside the core, 0 inside.
        return np.where(outside, -self.core * d / np.maximum(r, self.core) ** 3, 0.0)


@dataclass(frozen=True)
class GaussianBlob(Field):
    """c = exp(−r²/(2 width²)) around ``source``; ``width`` (L) in (0, inf)."""

    source: tuple[float, float] = (0.0, 0.0)
    width: float = 5.0

    def __post_init__(self) -> None:
        check_range("width", self.width, low=0.0, low_open=True)

    def concentration(self, points: np.ndarray) -> np.ndarray:
        return gaussian_concentration(points, self.source, self.width)

    def gradient(self, points: np.ndarray) -> np.ndarray:
        d = np.asarray(points, float) - self.source
        return -d / self.width**2 * self.concentration(points)[..., None]


@dataclass(frozen=True)
class LinearGradient(Field):
    """c = max(0, 1 + g·(x − reference)); ``slope`` g in 1/L."""

    slope: tuple[float, float] = (0.05, 0.0)
    reference: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        for k, v in enumerate(self.slope):
            check_range(f"slope[{k}]", v)

    def concentration(self, points: np.ndarray) -> np.ndarray:
        return linear_concentration(points, self.slope, self.reference)

    def gradient(self, points: np.ndarray) -> np.ndarray:
        positive = self.concentration(points) > 0.0
        g = np.broadcast_to(np.asarray(self.slope, float), np.shape(points))
        return np.where(positive[..., None], g, 0.0)
