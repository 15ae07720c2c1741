"""Banded LU factorisation with threshold partial pivoting, compiled (after LAPACK's dgbtf2 /
dgbtrs, in numba).

Used by the compiled BDF integrator, whose Newton matrices are banded and small enough that an
unblocked factorisation inside the integrator loop beats a round trip through scipy.

Storage: LAPACK's band layout transposed, so that each column of A is contiguous -- a matrix
A (n × n) with kl sub- and ku super-diagonals is held in ``ab`` of shape (n, 2 kl + ku + 1)
with ``ab[j, kl + ku + i − j] = A[i, j]``; the first kl entries of each row are workspace for
the fill-in pivoting creates.  After :func:`band_factor` the diagonal entries hold 1/U[j, j]
(a division on the solve's critical path costs more than the rest of its row).

Pivoting.  A row interchange lets U fill up to kl + ku super-diagonals; a long enough run of
interchanges fills every later column, and the solve then does more work.  So, as sparse
direct solvers do (the threshold u = 0.01 is HSL MA48's default), the diagonal is kept as the
pivot unless it is below ``PIVOT_THRESHOLD`` times the largest entry below it; the growth of
the factors stays bounded by (1 + 1/u) per step.  ``piv[1, j]`` records the first row of
column j of U (above j − ku only where interchanges filled it), ``piv[2, j]`` how far below
the diagonal column j of L reaches (a band declared for the worst rows is narrower
elsewhere), so neither the elimination nor the solve runs over known zeros.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["PIVOT_THRESHOLD", "band_factor", "band_solve", "pivots"]

#: Floating-point licences for the elimination loops: contraction to FMA, reassociation and
#: reciprocals (10-15 % faster), but not "no NaN / no inf" -- a failing Newton iterate must
#: still show up as non-finite, not as an arbitrary pivot choice.
_FAST = {"contract", "reassoc", "arcp"}

#: Keep the diagonal pivot while |A[j, j]| ≥ PIVOT_THRESHOLD · max_i |A[i, j]| (i > j).
PIVOT_THRESHOLD = 0.01


@numba.njit(cache=True)
def pivots(n: int) -> np.ndarray:
    """Pivot record for an n × n factorisation, int64 (3, n), written by :func:`band_factor`:
    the row interchanges, the first row of each column of U, and how many rows below the
    diagonal each column of L reaches."""
    return np.zeros((3, n), dtype=np.int64)


@numba.njit(cache=True, fastmath=_FAST)
def band_factor(ab: np.ndarray, kl: int, ku: int, piv: np.ndarray) -> int:
    """Factor ``ab`` in place as P L U; ``piv`` (3, n) receives the row interchanges and the
    extent of each column of U and L (see :func:`pivots`).

    Returns 0, or j + 1 if U[j, j] is exactly zero (the matrix is singular).
    """
    n = ab.shape[0]
    kv = kl + ku
    for j in range(n):          # clear the fill-in entries (callers may reuse ``ab``)
        for i in range(kl):
            ab[j, i] = 0.0
        piv[1, j] = max(0, j - ku)
        piv[2, j] = 0
    # Column j of L, copied out of ``ab``: read from a buffer the updated columns cannot
    # alias, the update loop compiles tighter (chemoEH's matrix factors ~15 % faster).
    lcol = np.empty(kl + 1)
    info = 0
    ju = 0
    marked = 0                  # columns up to here have their top row
    for j in range(n):
        km = min(kl, n - 1 - j)
        jp = 0
        diag = abs(ab[j, kv])
        big = diag
        for i in range(1, km + 1):
            if abs(ab[j, kv + i]) > big:
                big = abs(ab[j, kv + i])
                jp = i
        if diag >= PIVOT_THRESHOLD * big and diag != 0.0:
            jp = 0
        piv[0, j] = j + jp
        if ab[j, kv + jp] == 0.0:
            if info == 0:
                info = j + 1
            continue
        ju = max(ju, min(j + ku + jp, n - 1))
        # Row j of U reaches column ju; the first row to reach a column is its top row.
        for c in range(max(j + ku, marked) + 1, ju + 1):
            piv[1, c] = j
        marked = max(marked, ju)
        if jp != 0:             # swap rows j and j + jp over columns j … ju
            for c in range(j, ju + 1):
                a = ab[c, kv + j - c]
                ab[c, kv + j - c] = ab[c, kv + j + jp - c]
                ab[c, kv + j + jp - c] = a
        while km > 0 and ab[j, kv + km] == 0.0:
            km -= 1             # rows below the last nonzero of L's column need no update
        piv[2, j] = km
        if km > 0:
            inv = 1.0 / ab[j, kv]
            for i in range(1, km + 1):
                ab[j, kv + i] *= inv
                lcol[i] = ab[j, kv + i]
            for c in range(j + 1, ju + 1):
                col = ab[c]
                base = kv + j - c
                a = col[base]
                if a != 0.0:
                    for i in range(1, km + 1):
                        col[base + i] -= lcol[i] * a
        ab[j, kv] = 1.0 / ab[j, kv]   # U[j, j] is final; keep its reciprocal for the solve
    return info


@numba.njit(cache=True, fastmath=_FAST)
def band_solve(ab: np.ndarray, kl: int, ku: int, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve A x = b in place (``b`` (n,) becomes x) with the factors of :func:`band_factor`."""
    n = ab.shape[0]
    kv = kl + ku
    for j in range(n - 1):      # L: forward substitution with the interchanges
        km = piv[2, j]
        p = piv[0, j]
        if p != j:
            b[p], b[j] = b[j], b[p]
        bj = b[j]
        for i in range(1, km + 1):
            b[j + i] -= ab[j, kv + i] * bj
    for j in range(n - 1, -1, -1):   # U: back substitution over each column's filled rows
        bj = b[j] * ab[j, kv]
        b[j] = bj
        for i in range(piv[1, j], j):
            b[i] -= ab[j, kv + i - j] * bj
