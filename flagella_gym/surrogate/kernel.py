"""The surrogate's compiled steps: the learned map, the shape it decodes to, and the pose.

One map step advances a swimmer's z by the spec's ``step`` τ at a held control; swimmers
are stepped in blocks of :data:`BLOCK` (:func:`_advance_block`): the network in float32, its
training precision (:func:`_map_block`); z, the shapes and the pose in float64.  The pose
follows from the decoded shape with the decoupled balance: over a step the head-frame velocity
is A(γ̄)·γ̇ at the mean shape γ̄ = (γ₀ + γ₁)/2 with γ̇ = (γ₁ − γ₀)/step
(:func:`flagella_gym.physics.rigid_body.balance_block`, for the whole block at once), and the
pose turns by the midpoint rule (:func:`pose_along` applies it to any shape series; on the
decoupled model's own shapes every 0.1 τ it ends 100 τ of random switching within about
0.5 % of the path and 0.01 rad of the model's pose, docs/surrogate.md).

Every swimmer's arithmetic runs in the same order whatever the batch (matrix products are
written out, not handed to BLAS, and loops that vectorise run across outputs or swimmers,
never inside a sum), so a swimmer in a batch of 1024 and the same swimmer alone give the same
numbers bit for bit; the parallel kernel is the serial one under ``prange``, compiled after
it (:func:`serial_first`).  What each piece costs is on docs/benchmarks.md (``bench env``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .._numba_cache import serial_first
from ..physics.rigid_body import BALANCE_LANES, balance_block

__all__ = ["Network", "BLOCK", "advance", "advance_parallel", "decode", "pose_along",
           "serial_first"]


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
#: per swimmer (the weights do not fit in L1; a block's activations do), and the balance runs
#: across the block's swimmers in vector lanes
BLOCK = BALANCE_LANES

#: inputs added per pass over a layer's outputs (:func:`_dense`)
_UNROLL = 8


@numba.njit(cache=True, error_model="numpy")
def _dense(x, w, b, out):  # pragma: no cover - compiled
    """out (k, o) = x (k, i) · w (i, o) + b for an even number of rows k, each sum
    b + w₀x₀ + w₁x₁ + … taken in input order.

    Each pass over two rows of ``out`` adds eight inputs, ((out + w_i x_i) + w_{i+1} x_{i+1})
    + …: the same sums in the same order as one input at a time, with an eighth of the loads
    and stores of ``out`` and each weight loaded once for both rows (loads, not
    multiplications, bound the one-at-a-time loop).  The inner loop runs over outputs and
    vectorises without reordering any sum."""
    k, n_in, n_out = x.shape[0], x.shape[1], out.shape[1]
    for r in range(k):
        for o in range(n_out):
            out[r, o] = b[o]
    i = 0
    while i + _UNROLL <= n_in:
        for r in range(0, k, 2):
            a0, a1, a2, a3 = x[r, i], x[r, i + 1], x[r, i + 2], x[r, i + 3]
            a4, a5, a6, a7 = x[r, i + 4], x[r, i + 5], x[r, i + 6], x[r, i + 7]
            c0, c1, c2, c3 = x[r + 1, i], x[r + 1, i + 1], x[r + 1, i + 2], x[r + 1, i + 3]
            c4, c5, c6, c7 = x[r + 1, i + 4], x[r + 1, i + 5], x[r + 1, i + 6], x[r + 1, i + 7]
            for o in range(n_out):
                w0, w1, w2, w3 = w[i, o], w[i + 1, o], w[i + 2, o], w[i + 3, o]
                w4, w5, w6, w7 = w[i + 4, o], w[i + 5, o], w[i + 6, o], w[i + 7, o]
                out[r, o] = (((((((out[r, o] + w0 * a0) + w1 * a1) + w2 * a2) + w3 * a3)
                               + w4 * a4) + w5 * a5) + w6 * a6) + w7 * a7
                out[r + 1, o] = (((((((out[r + 1, o] + w0 * c0) + w1 * c1) + w2 * c2)
                                   + w3 * c3) + w4 * c4) + w5 * c5) + w6 * c6) + w7 * c7
        i += _UNROLL
    while i < n_in:
        for r in range(k):
            xi = x[r, i]
            for o in range(n_out):
                out[r, o] += w[i, o] * xi
        i += 1


@numba.njit(cache=True, error_model="numpy")
def _silu(out):  # pragma: no cover - compiled
    """out ← out / (1 + exp(−out)) in place, (k, o) float32, within 1.5 float32 ulps of
    max(|SiLU|, 1) (libm's exp in float32 is within 2.3 ulps of |SiLU|).

    exp(−v) = 2ᵏ·2ᶠ with k = round(−v log₂e) put into a float's exponent bits and 2ᶠ
    (|f| ≤ ½) by its Taylor series to degree 7: arithmetic, so the loops vectorise, where a
    call to exp per element was half the network's time."""
    n = out.shape[1]
    bits = np.empty(n, np.int32)
    power = bits.view(np.float32)                 # 2ᵏ, read through the bits
    frac = np.empty(n, np.float32)
    for r in range(out.shape[0]):
        for o in range(n):
            # past ±126 halvings SiLU is v or 0 to float32 precision either way
            t = min(max(-out[r, o] * np.float32(1.4426950408889634), np.float32(-126.0)),
                    np.float32(126.0))
            k = np.rint(t)
            f = (t - k) * np.float32(0.6931471805599453)
            frac[o] = np.float32(1.0) + f * (np.float32(1.0) + f * (np.float32(1 / 2) + f * (
                np.float32(1 / 6) + f * (np.float32(1 / 24) + f * (np.float32(1 / 120) + f * (
                    np.float32(1 / 720) + f * np.float32(1 / 5040)))))))
            bits[o] = (np.int32(k) + np.int32(127)) << 23
        for o in range(n):
            out[r, o] = out[r, o] / (np.float32(1.0) + frac[o] * power[o])


@numba.njit(cache=True, error_model="numpy")
def _map_block(z, u, net, x, h0, h1, y):  # pragma: no cover - compiled
    """y (k, d) float32: one step's change of the block's z (k, d) at its normalised
    controls u (k, 2), k even (:func:`_dense` takes rows in pairs); x (k, d+2), h0, h1 (k, w)
    scratch."""
    d = z.shape[1]
    for r in range(z.shape[0]):
        for i in range(d):
            x[r, i] = np.float32(z[r, i] * net.z_inv[i])
        x[r, d] = np.float32(u[r, 0])
        x[r, d + 1] = np.float32(u[r, 1])
    _dense(x, net.w0, net.b0, h0)
    _silu(h0)
    _dense(h0, net.w1, net.b1, h1)
    _silu(h1)
    _dense(h1, net.w2, net.b2, y)


@numba.njit(cache=True)
def _turn_pose(pose, ux, uy, om, h):  # pragma: no cover - compiled
    """Pose (3,) moved h τ at head-frame velocity (U_x, U_y, Ω), turned by the midpoint rule."""
    th = pose[2] + 0.5 * h * om
    c, s = np.cos(th), np.sin(th)
    pose[0] += h * (c * ux - s * uy)
    pose[1] += h * (s * ux + c * uy)
    pose[2] += h * om


@numba.njit(cache=True, error_model="numpy")
def _over_step(g0, g1, k, inv_h, mean_shape, rate):  # pragma: no cover - compiled
    """γ̄ = (γ₀ + γ₁)/2 and γ̇ = (γ₁ − γ₀)/step of rows r < k of shapes g0, g1 (·, m) into
    column r of mean_shape, rate (m, BLOCK), the layout :func:`balance_block` reads."""
    for r in range(k):
        for j in range(g0.shape[1]):
            mean_shape[j, r] = 0.5 * (g0[r, j] + g1[r, j])
            rate[j, r] = (g1[r, j] - g0[r, j]) * inv_h


@numba.njit(cache=True, error_model="numpy")
def pose_along(gammas, pose, net):  # pragma: no cover - compiled
    """Pose (3,) moved along shapes ``gammas`` (T, m) one map step apart (the rule the map's
    swimmers move by, on any shape series: e.g. the decoupled model's own)."""
    m, h = gammas.shape[1], net.step
    mean_shape, rate = np.zeros((m, BLOCK)), np.zeros((m, BLOCK))   # one column used
    velocity = np.empty((3, BLOCK))
    for k in range(gammas.shape[0] - 1):
        _over_step(gammas[k:k + 1], gammas[k + 1:k + 2], 1, 1.0 / h, mean_shape, rate)
        balance_block(mean_shape, rate, net.body, velocity)
        _turn_pose(pose, velocity[0, 0], velocity[1, 0], velocity[2, 0], h)


@numba.njit(cache=True, error_model="numpy")
def _advance_block(z, pose, controls, steps, rows, net):  # pragma: no cover - compiled
    """Swimmers ``rows`` (k ≤ BLOCK,) advanced steps[row] map steps each, together.

    The block's z is copied out (one row more when k is odd: the network takes rows in
    pairs) and per step goes through the network, the decoding to γ (the same product,
    :func:`_dense`) and the balance on the block's shapes; a row whose steps are done keeps
    its z, so its γ̇ is 0 and its pose is not moved."""
    k, d, w, m, h = rows.size, z.shape[1], net.b0.size, net.gamma_mean.size, net.step
    paired = k + k % 2
    zb, ub = np.zeros((paired, d)), np.zeros((paired, 2))
    left = np.zeros(paired, np.int64)
    for r in range(k):
        zb[r], ub[r], left[r] = z[rows[r]], controls[rows[r]], steps[rows[r]]
    x = np.empty((paired, d + 2), np.float32)
    h0, h1 = np.empty((paired, w), np.float32), np.empty((paired, w), np.float32)
    y = np.empty((paired, d), np.float32)
    g0, g1 = np.empty((paired, m)), np.empty((paired, m))
    # γ̄ and γ̇ over the step, (m, BLOCK); absent swimmers' columns: a straight, still flagellum
    mean_shape, rate = np.zeros((m, BLOCK)), np.zeros((m, BLOCK))
    velocity = np.empty((3, BLOCK))
    _dense(zb, net.gamma_basis, net.gamma_mean, g0)
    for n in range(left.max()):
        _map_block(zb, ub, net, x, h0, h1, y)
        for r in range(k):
            if n < left[r]:
                for o in range(d):
                    zb[r, o] += net.step_scale[o] * y[r, o]
        _dense(zb, net.gamma_basis, net.gamma_mean, g1)
        _over_step(g0, g1, k, 1.0 / h, mean_shape, rate)
        balance_block(mean_shape, rate, net.body, velocity)
        for r in range(k):
            if n < left[r]:
                _turn_pose(pose[rows[r]], velocity[0, r], velocity[1, r], velocity[2, r], h)
        g0, g1 = g1, g0
    for r in range(k):
        z[rows[r]] = zb[r]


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


@numba.njit(cache=True, error_model="numpy")
def decode(z, rows, mean, basis, out):  # pragma: no cover - compiled
    """out (k, c) = mean (c,) + z[rows] (k, d) · basis (d, c): chosen columns of the state
    (on one thread: for an env's sensors it is too little work to share)."""
    for r in range(rows.size):
        i = rows[r]
        for j in range(out.shape[1]):
            out[r, j] = mean[j]
        for k in range(z.shape[1]):
            zk = z[i, k]
            for j in range(out.shape[1]):
                out[r, j] += basis[k, j] * zk
