"""Compact storage of a table's field samples (γ, n⁺, n⁻ over grid × phase × arclength).

Stored as float32 the three fields of the shipped 9 × 9 × 3 table take 8.7 MB even deflated:
their phase spectra are broad (the motor fronts), so neither a truncated Fourier series nor
float16 brings them near "a few MB".  What does: every grid point's samples are rounded to
16-bit levels between their own minimum and maximum (an error ≤ 7.7e-6 of that point's
range; the float32 samples are already 6e-8), and the levels are stored as their second
differences (along phase, then arclength; exact in modular uint16 arithmetic) compressed
with LZMA — 2.2 MB for that table's fields (2.6 MB with the rest).

The rounding happens when a table is assembled (:func:`quantise`), not when it is saved, so a
table in memory, on disk and read back hold the same numbers bit for bit.

Shapes: a field is (na, nc, nv, M, m) float32; levels and ranges are per grid point (na, nc, nv).
"""

from __future__ import annotations

import lzma

import numpy as np

__all__ = ["LEVELS", "quantise", "encode", "decode"]

#: number of rounding steps between a grid point's minimum and maximum (16 bits)
LEVELS = 2 ** 16 - 1


def _ranges(field: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-grid-point (lo, step), each (na, nc, nv, 1, 1) float64; step > 0."""
    lo = field.min(axis=(3, 4), keepdims=True).astype(np.float64)
    hi = field.max(axis=(3, 4), keepdims=True).astype(np.float64)
    return lo, np.where(hi > lo, (hi - lo) / LEVELS, 1.0)


def _levels(field: np.ndarray, lo: np.ndarray, step: np.ndarray) -> np.ndarray:
    return np.rint((field.astype(np.float64) - lo) / step).astype(np.uint16)


def _values(levels: np.ndarray, lo: np.ndarray, step: np.ndarray) -> np.ndarray:
    return (lo + levels.astype(np.float64) * step).astype(np.float32)


def quantise(field: np.ndarray) -> np.ndarray:
    """``field`` (na, nc, nv, M, m) rounded to its grid points' 16-bit levels, float32.
    Idempotent: quantise(quantise(x)) == quantise(x)."""
    lo, step = _ranges(field)
    return _values(_levels(field, lo, step), lo, step)


def encode(field: np.ndarray) -> dict[str, np.ndarray]:
    """A quantised ``field`` → arrays to store: ``levels`` (LZMA bytes, uint8), ``lo`` and
    ``hi`` (na, nc, nv) float64, ``shape`` (5,) int64.

    Raises:
        ValueError: ``field`` was not quantised (storing it would change it).
    """
    lo, step = _ranges(field)
    levels = _levels(field, lo, step)
    if not np.array_equal(_values(levels, lo, step), field):
        raise ValueError("field samples are not on their 16-bit levels; quantise() them when "
                         "the table is assembled, so that saving does not change the table")
    diff = np.diff(levels, axis=3, prepend=np.uint16(0))   # modular: wraps, decodes exactly
    diff = np.diff(diff, axis=4, prepend=np.uint16(0))
    blob = lzma.compress(np.ascontiguousarray(diff).tobytes(), preset=9)
    hi = field.max(axis=(3, 4)).astype(np.float64)
    return {"levels": np.frombuffer(blob, np.uint8), "lo": lo[..., 0, 0], "hi": hi,
            "shape": np.array(field.shape, np.int64)}


def decode(stored: dict[str, np.ndarray]) -> np.ndarray:
    """Inverse of :func:`encode`: the quantised field, (na, nc, nv, M, m) float32."""
    shape = tuple(int(n) for n in stored["shape"])
    diff = np.frombuffer(lzma.decompress(stored["levels"].tobytes()), np.uint16).reshape(shape)
    levels = np.cumsum(np.cumsum(diff, axis=4, dtype=np.uint16), axis=3, dtype=np.uint16)
    lo = stored["lo"][..., None, None]
    hi = stored["hi"][..., None, None]
    step = np.where(hi > lo, (hi - lo) / LEVELS, 1.0)
    return _values(levels, lo, step)
