"""Banded LU factorisation with partial pivoting, compiled (LAPACK's dgbtf2/dgbtrs in numba).

Used by the compiled BDF integrator, whose Newton matrices are banded and small enough that an
unblocked factorisation inside the integrator loop beats a round trip through scipy.

Storage: LAPACK's band layout transposed, so that each column of A is contiguous -- a matrix
A (n × n) with kl sub- and ku super-diagonals is held in ``ab`` of shape (n, 2 kl + ku + 1)
with ``ab[j, kl + ku + i − j] = A[i, j]``; the first kl entries of each row are workspace for
the fill-in pivoting creates.  After :func:`band_factor` the diagonal entries hold 1/U[j, j]
(a division on the solve's critical path costs more than the rest of its row).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["band_factor", "band_solve"]

#: Floating-point licences for the elimination loops: contraction to FMA, reassociation and
#: reciprocals (10-15 % faster), but not "no NaN / no inf" -- a failing Newton iterate must
#: still show up as non-finite, not as an arbitrary pivot choice.
_FAST = {"contract", "reassoc", "arcp"}


@numba.njit(cache=True, fastmath=_FAST)
def band_factor(ab: np.ndarray, kl: int, ku: int, piv: np.ndarray) -> int:
    """Factor ``ab`` in place as P L U; ``piv`` (n,) receives the row interchanges.

    Returns 0, or j + 1 if U[j, j] is exactly zero (the matrix is singular).
    """
    n = ab.shape[0]
    kv = kl + ku
    for j in range(n):          # clear the fill-in entries (callers may reuse ``ab``)
        for i in range(kl):
            ab[j, i] = 0.0
    info = 0
    ju = 0
    for j in range(n):
        km = min(kl, n - 1 - j)
        jp = 0
        big = abs(ab[j, kv])
        for i in range(1, km + 1):
            if abs(ab[j, kv + i]) > big:
                big = abs(ab[j, kv + i])
                jp = i
        piv[j] = j + jp
        if ab[j, kv + jp] == 0.0:
            if info == 0:
                info = j + 1
            continue
        ju = max(ju, min(j + ku + jp, n - 1))
        if jp != 0:             # swap rows j and j + jp over columns j … ju
            for c in range(j, ju + 1):
                a = ab[c, kv + j - c]
                ab[c, kv + j - c] = ab[c, kv + j + jp - c]
                ab[c, kv + j + jp - c] = a
        if km > 0:
            inv = 1.0 / ab[j, kv]
            for i in range(1, km + 1):
                ab[j, kv + i] *= inv
            for c in range(j + 1, ju + 1):
                a = ab[c, kv + j - c]
                if a != 0.0:
                    for i in range(1, km + 1):
                        ab[c, kv + j + i - c] -= ab[j, kv + i] * a
        ab[j, kv] = 1.0 / ab[j, kv]   # U[j, j] is final; keep its reciprocal for the solve
    return info


@numba.njit(cache=True, fastmath=_FAST)
def band_solve(ab: np.ndarray, kl: int, ku: int, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve A x = b in place (``b`` (n,) becomes x) with the factors of :func:`band_factor`."""
    n = ab.shape[0]
    kv = kl + ku
    for j in range(n - 1):      # L: forward substitution with the interchanges
        km = min(kl, n - 1 - j)
        p = piv[j]
        if p != j:
            b[p], b[j] = b[j], b[p]
        bj = b[j]
        for i in range(1, km + 1):
            b[j + i] -= ab[j, kv + i] * bj
    for j in range(n - 1, -1, -1):   # U: back substitution, upper bandwidth kl + ku
        bj = b[j] * ab[j, kv]
        b[j] = bj
        for i in range(max(0, j - kv), j):
            b[i] -= ab[j, kv + i - j] * bj
