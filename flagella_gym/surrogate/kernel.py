"""The surrogate's compiled steps: the learned map, the shape it decodes to, and the pose.

One map step advances a swimmer's z by the spec's ``step`` τ at a held control; swimmers
are stepped in blocks of :data:`BLOCK` (:func:`_map_block`: the network in float32, its
training precision; z and the pose in float64).  The pose follows from the decoded shape with
the decoupled balance: over a step the head-frame velocity is A(γ̄)·γ̇ at the mean shape
γ̄ = (γ₀ + γ₁)/2 with γ̇ = (γ₁ − γ₀)/step (:func:`flagella_gym.physics.rigid_body._one`), and
the pose turns by the midpoint rule (:func:`pose_along` applies it to any shape series; on the
decoupled model's own shapes every 0.1 τ it ends 100 τ of random switching within about
0.5 % of the path and 0.01 rad of the model's pose, docs/surrogate.md).

Every loop over swimmers runs each swimmer's arithmetic in the same order whatever the batch
(matrix products are written out, not handed to BLAS), so a swimmer in a batch of 1024 and the
same swimmer alone give the same numbers bit for bit; the parallel kernels are the serial ones
under ``prange``, compiled after them (:func:`serial_first`).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..physics.rigid_body import _one

__all__ = ["Network", "BLOCK", "advance", "advance_parallel", "decode", "decode_parallel",
           "pose_along", "serial_first"]


class Network(NamedTuple):
    """The compiled kernels' view of :class:`~.weights.SurrogateWeights`."""

    w0: np.ndarray         # (d + 2, w) float32 (the network's own precision)
    b0: np.ndarray         # (w,) float32
    w1: np.ndarray         # (w, w) float32
    b1: np.ndarray         # (w,) float32
    w2: np.ndarray         # (w, d) float32
    b2: np.ndarray         # (d,) float32
    z_inv: np.ndarray      # (d,) 1 / z_scale
    step_scale: np.ndarray  # (d,)
    gamma_mean: np.ndarray  # (m,) γ's mean
    gamma_basis: np.ndarray  # (d, m) the basis' γ columns, times γ's scale
    body: np.ndarray       # (5,) rigid_body.body_vector
    step: float            # τ


#: swimmers whose map steps run together: each weight row is read once per block, not once
#: per swimmer (the weights do not fit in L1; a block's activations do)
BLOCK = 16


@numba.njit(cache=True)
def _dense_silu(x, w, b, out):  # pragma: no cover - compiled
    """out (k, o) = silu(x (k, i) · w (i, o) + b); per row the sum runs over i in order (the
    inner loop runs over outputs, and vectorises without reordering any sum)."""
    for r in range(x.shape[0]):
        for o in range(out.shape[1]):
            out[r, o] = b[o]
    for i in range(x.shape[1]):
        for r in range(x.shape[0]):
            xi = x[r, i]
            for o in range(out.shape[1]):
                out[r, o] += w[i, o] * xi
    for r in range(x.shape[0]):
        for o in range(out.shape[1]):
            v = out[r, o]
            out[r, o] = v / (np.float32(1.0) + np.exp(-v))


@numba.njit(cache=True)
def _map_block(z, rows, controls, net, x, h0, h1, y):  # pragma: no cover - compiled
    """y (k, d) float32: one step's change of z for swimmers ``rows`` (k,) at their controls;
    x (k, d+2), h0, h1 (k, w), scratch."""
    d = z.shape[1]
    for r in range(rows.size):
        for i in range(d):
            x[r, i] = np.float32(z[rows[r], i] * net.z_inv[i])
        x[r, d] = np.float32(controls[rows[r], 0])
        x[r, d + 1] = np.float32(controls[rows[r], 1])
    _dense_silu(x, net.w0, net.b0, h0)
    _dense_silu(h0, net.w1, net.b1, h1)
    for r in range(rows.size):
        for o in range(d):
            y[r, o] = net.b2[o]
    for i in range(h1.shape[1]):
        for r in range(rows.size):
            hi = h1[r, i]
            for o in range(d):
                y[r, o] += net.w2[i, o] * hi


@numba.njit(cache=True)
def _gamma(z, net, out):  # pragma: no cover - compiled
    """γ (m,) of latent state z (d,)."""
    for j in range(out.size):
        out[j] = net.gamma_mean[j]
    for k in range(z.size):
        zk = z[k]
        for j in range(out.size):
            out[j] += net.gamma_basis[k, j] * zk


@numba.njit(cache=True)
def _pose_step(pose, g0, g1, net, gm, gt):  # pragma: no cover - compiled
    """Pose (3,) over one step from shape g0 to g1 (m,): velocity A(γ̄)·γ̇, midpoint turn."""
    h = net.step
    for j in range(g0.size):
        gm[j] = 0.5 * (g0[j] + g1[j])
        gt[j] = (g1[j] - g0[j]) / h
    b = net.body
    v = _one(gm, gt, 0.0, b[0], b[1], b[2], b[3], b[4])
    th = pose[2] + 0.5 * h * v[2]
    c, s = np.cos(th), np.sin(th)
    pose[0] += h * (c * v[0] - s * v[1])
    pose[1] += h * (s * v[0] + c * v[1])
    pose[2] += h * v[2]


@numba.njit(cache=True)
def pose_along(gammas, pose, net):  # pragma: no cover - compiled
    """Pose (3,) moved along shapes ``gammas`` (T, m) one map step apart (the rule the map's
    swimmers move by, on any shape series: e.g. the decoupled model's own)."""
    m = gammas.shape[1]
    gm, gt = np.empty(m), np.empty(m)
    for k in range(gammas.shape[0] - 1):
        _pose_step(pose, gammas[k], gammas[k + 1], net, gm, gt)


@numba.njit(cache=True)
def _advance_block(z, pose, controls, steps, rows, net):  # pragma: no cover - compiled
    """Swimmers ``rows`` (k ≤ BLOCK,) advanced steps[row] map steps each, together."""
    k, d, w, m = rows.size, z.shape[1], net.b0.size, net.gamma_mean.size
    x = np.empty((k, d + 2), np.float32)
    h0, h1 = np.empty((k, w), np.float32), np.empty((k, w), np.float32)
    y = np.empty((k, d), np.float32)
    g0, g1 = np.empty((k, m)), np.empty((k, m))
    gm, gt = np.empty(m), np.empty(m)
    most = 0
    for r in range(k):
        _gamma(z[rows[r]], net, g0[r])
        most = max(most, steps[rows[r]])
    for n in range(most):
        _map_block(z, rows, controls, net, x, h0, h1, y)
        for r in range(k):
            i = rows[r]
            if n < steps[i]:
                for o in range(d):
                    z[i, o] += net.step_scale[o] * y[r, o]
                _gamma(z[i], net, g1[r])
                _pose_step(pose[i], g0[r], g1[r], net, gm, gt)
                g0[r, :] = g1[r]


@numba.njit(cache=True)
def advance(z, pose, controls, steps, net):  # pragma: no cover - compiled
    """Swimmers i with steps[i] > 0: z (N, d), pose (N, 3) advanced steps[i] map steps at
    normalised controls (N, 2) = (a, c), in blocks of BLOCK."""
    moving = np.flatnonzero(steps > 0)
    for b in range(0, moving.size, BLOCK):
        _advance_block(z, pose, controls, steps, moving[b:b + BLOCK], net)


@numba.njit(cache=True, parallel=True)
def advance_parallel(z, pose, controls, steps, net):  # pragma: no cover - compiled
    """:func:`advance` with the blocks on all numba threads (the same numbers)."""
    moving = np.flatnonzero(steps > 0)
    blocks = (moving.size + BLOCK - 1) // BLOCK
    for b in numba.prange(blocks):
        _advance_block(z, pose, controls, steps, moving[b * BLOCK:(b + 1) * BLOCK], net)


@numba.njit(cache=True)
def _decode_row(z, mean, basis, out):  # pragma: no cover - compiled
    for j in range(out.size):
        out[j] = mean[j]
    for k in range(z.size):
        zk = z[k]
        for j in range(out.size):
            out[j] += basis[k, j] * zk


@numba.njit(cache=True)
def decode(z, rows, mean, basis, out):  # pragma: no cover - compiled
    """out (k, c) = mean (c,) + z[rows] (k, d) · basis (d, c): chosen columns of the state."""
    for r in range(rows.size):
        _decode_row(z[rows[r]], mean, basis, out[r])


@numba.njit(cache=True, parallel=True)
def decode_parallel(z, rows, mean, basis, out):  # pragma: no cover - compiled
    """:func:`decode` on all numba threads (the same numbers)."""
    for r in numba.prange(rows.size):
        _decode_row(z[rows[r]], mean, basis, out[r])


def serial_first(parallel, serial, args: tuple) -> None:
    """Have ``serial`` compiled (or loaded) for ``args`` before its parallel twin first runs
    in this process: numba's parfor analysis can fail on a fresh cache when a parallel kernel
    is the first to compile the helpers it inlines (the phase rung's measured failure)."""
    if not parallel.signatures:
        serial.compile(tuple(numba.typeof(a) for a in args))
