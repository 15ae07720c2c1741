"""The decoupled swimmer: the RD beat in the head frame, moved as a rigid body by RFT.

Valid where viscous moments barely shape the beat (the decoupling region, Sp ≈ 1): the shape
γ(s, t) comes from the RD model, and the swimmer's translation U (of the base) and rotation Ω
follow from zero total force and torque on head + flagellum under the same resistive-force
theory and head drag as the chemoEH model.  Velocity of the flagellum at s:

    u(s) = U + Ω ẑ × R(s) + w(s),   R(s) = ∫₀ˢ t ds',   w(s) = ∫₀ˢ γ_t ẑ × t ds'

(θ = θ0 + γ, t = (cos θ, sin θ)).  Drag per length f = −Sp⁴ [(u·n) n + ½ (u·t) t]; the head
(centre ε behind the base) feels −Sp_T (u_h·t0) t0 − Sp_N (u_h·n0) n0 and torque −Sp_Ω Ω.
The balance is linear in (U, Ω): a 3 × 3 solve per time, vectorised over times.
"""

from __future__ import annotations

import numba
import numpy as np

from ..parameters import SwimmerParams
from . import rd_dae
from .hydro import head_drag

__all__ = ["rigid_body_velocity", "rigid_body_velocity_one", "body_vector", "body_velocity",
           "pose_step", "balance_block", "BALANCE_LANES"]


def _cross_z(a: np.ndarray) -> np.ndarray:
    """ẑ × a for vectors along the last axis (2,)."""
    return np.stack([-a[..., 1], a[..., 0]], axis=-1)


def rigid_body_velocity(gamma: np.ndarray, gamma_t: np.ndarray, theta0: np.ndarray,
                        params: SwimmerParams) -> tuple[np.ndarray, np.ndarray]:
    """Base velocity U (..., 2) and rotation rate Ω (...) for shapes γ, γ_t of shape (..., m)."""
    # scipy.integrate costs a command 0.5 s to import; only this reference form needs it
    from scipy.integrate import cumulative_trapezoid, trapezoid
    m = gamma.shape[-1]
    s = np.linspace(0.0, 1.0, m)
    theta = theta0[..., None] + gamma
    tangent = np.stack([np.cos(theta), np.sin(theta)], axis=-1)       # (..., m, 2)
    normal = _cross_z(tangent)
    arm = cumulative_trapezoid(tangent, s, axis=-2, initial=0.0)      # R(s)
    deform = cumulative_trapezoid(gamma_t[..., None] * normal, s, axis=-2, initial=0.0)
    sp4 = params.sp**4
    # Drag operator D v = −Sp⁴ [(v·n) n + ½ (v·t) t] as a 2 × 2 matrix per point.
    drag = -sp4 * (normal[..., :, None] * normal[..., None, :]
                   + 0.5 * tangent[..., :, None] * tangent[..., None, :])  # (..., m, 2, 2)
    # Force/torque from each unknown: U_x, U_y (unit translations) and Ω (ẑ × R).
    rot = _cross_z(arm)
    basis = [np.broadcast_to(np.array([1.0, 0.0]), arm.shape),
             np.broadcast_to(np.array([0.0, 1.0]), arm.shape), rot, deform]
    forces = [np.einsum("...ij,...j->...i", drag, b) for b in basis]   # each (..., m, 2)

    def moment(f: np.ndarray) -> np.ndarray:  # ∫ R × f ds about the base
        return trapezoid(arm[..., 0] * f[..., 1] - arm[..., 1] * f[..., 0], s, axis=-1)

    head = head_drag(params)
    t0, n0 = tangent[..., 0, :], normal[..., 0, :]
    head_op = -(head.tangential * t0[..., :, None] * t0[..., None, :]
                + head.normal * n0[..., :, None] * n0[..., None, :])   # (..., 2, 2)
    lever = -params.head_major * t0                                     # head centre − base
    head_basis = [np.broadcast_to(np.array([1.0, 0.0]), t0.shape),
                  np.broadcast_to(np.array([0.0, 1.0]), t0.shape), _cross_z(lever)]
    a = np.zeros(gamma.shape[:-1] + (3, 3))
    for col, (f, hb) in enumerate(zip(forces[:3], head_basis)):
        fh = np.einsum("...ij,...j->...i", head_op, hb)
        a[..., 0:2, col] = trapezoid(f, s, axis=-2) + fh
        a[..., 2, col] = moment(f) + lever[..., 0] * fh[..., 1] - lever[..., 1] * fh[..., 0]
    a[..., 2, 2] -= head.rotational
    b = np.zeros(gamma.shape[:-1] + (3,))
    b[..., 0:2] = -trapezoid(forces[3], s, axis=-2)
    b[..., 2] = -moment(forces[3])
    sol = np.linalg.solve(a, b[..., None])[..., 0]
    return sol[..., 0:2], sol[..., 2]


def body_vector(params: SwimmerParams) -> np.ndarray:
    """What the compiled balance needs of the swimmer: (Sp⁴, head drag coefficients
    tangential, normal, rotational, head semi-major axis ε); shape (5,)."""
    head = head_drag(params)
    return np.array([params.sp**4, head.tangential, head.normal, head.rotational,
                     params.head_major])


def rigid_body_velocity_one(gamma: np.ndarray, gamma_t: np.ndarray, theta0: float,
                            params: SwimmerParams) -> np.ndarray:
    """(U_x, U_y, Ω) for one shape γ, γ_t (m,): the same balance as
    :func:`rigid_body_velocity`, compiled."""
    b = body_vector(params)
    return _one(np.ascontiguousarray(gamma, float), np.ascontiguousarray(gamma_t, float),
                float(theta0), b[0], b[1], b[2], b[3], b[4])


@numba.njit(cache=True)
def body_velocity(y: np.ndarray, p: np.ndarray, body: np.ndarray) -> np.ndarray:
    """Head-frame (U_x, U_y, Ω) of the decoupled swimmer in RD state y (3m,) with RD
    parameter vector p and :func:`body_vector` ``body``.

    γ_t comes from the moment balance for y (exact for the model), not from an integrator's
    y′, which at an output time is the derivative of an interpolant and noticeably noisier.
    """
    m = y.shape[0] // rd_dae.NV
    gamma = np.empty(m)
    for i in range(m):
        gamma[i] = y[rd_dae.NV * i]
    gamma_t = np.empty(m)
    rd_dae.shear_rate_into(y, p, gamma_t)
    return _one(gamma, gamma_t, 0.0, body[0], body[1], body[2], body[3], body[4])


@numba.njit(cache=True)
def pose_step(pose: np.ndarray, before: np.ndarray, after: np.ndarray, dt: float) -> None:
    """Trapezoid rule for the lab pose (x0, y0, θ0) (3,) over dt τ, given head-frame
    velocities (U_x, U_y, Ω) at the start and the end of the interval; updates ``pose``."""
    th0 = pose[2]
    th1 = th0 + 0.5 * dt * (before[2] + after[2])
    c0, s0, c1, s1 = np.cos(th0), np.sin(th0), np.cos(th1), np.sin(th1)
    pose[0] += 0.5 * dt * ((c0 * before[0] - s0 * before[1]) + (c1 * after[0] - s1 * after[1]))
    pose[1] += 0.5 * dt * ((s0 * before[0] + c0 * before[1]) + (s1 * after[0] + c1 * after[1]))
    pose[2] = th1


@numba.njit(cache=True)
def _one(gamma, gamma_t, theta0, sp4, head_t, head_n, head_rot, eps):  # pragma: no cover
    m = gamma.size
    h = 1.0 / (m - 1)
    a = np.zeros((3, 3))
    b = np.zeros(3)
    rx = ry = wx = wy = 0.0          # R(s) and w(s), accumulated by the trapezoid rule
    cp = sp = 0.0                    # the previous node's tangent (cos, sin), reused
    for i in range(m):
        th = theta0 + gamma[i]
        tx, ty = np.cos(th), np.sin(th)
        nx, ny = -ty, tx
        if i > 0:
            rx += 0.5 * h * (cp + tx)
            ry += 0.5 * h * (sp + ty)
            wx += 0.5 * h * (-gamma_t[i - 1] * sp + gamma_t[i] * nx)
            wy += 0.5 * h * (gamma_t[i - 1] * cp + gamma_t[i] * ny)
        cp, sp = tx, ty
        weight = h * (0.5 if i == 0 or i == m - 1 else 1.0)
        # columns: unit U_x, unit U_y, Ω (ẑ × R), then the deformation velocity w
        vx = (1.0, 0.0, -ry, wx)
        vy = (0.0, 1.0, rx, wy)
        for col in range(4):
            vn = vx[col] * nx + vy[col] * ny
            vt = vx[col] * tx + vy[col] * ty
            fx = -sp4 * (vn * nx + 0.5 * vt * tx)
            fy = -sp4 * (vn * ny + 0.5 * vt * ty)
            torque = rx * fy - ry * fx
            if col < 3:
                a[0, col] += weight * fx
                a[1, col] += weight * fy
                a[2, col] += weight * torque
            else:
                b[0] -= weight * fx
                b[1] -= weight * fy
                b[2] -= weight * torque
    t0x, t0y = np.cos(theta0 + gamma[0]), np.sin(theta0 + gamma[0])
    n0x, n0y = -t0y, t0x
    lx, ly = -eps * t0x, -eps * t0y                       # head centre − base
    hvx = (1.0, 0.0, -ly)
    hvy = (0.0, 1.0, lx)
    for col in range(3):
        vt = hvx[col] * t0x + hvy[col] * t0y
        vn = hvx[col] * n0x + hvy[col] * n0y
        fx = -(head_t * vt * t0x + head_n * vn * n0x)
        fy = -(head_t * vt * t0y + head_n * vn * n0y)
        a[0, col] += fx
        a[1, col] += fy
        a[2, col] += lx * fy - ly * fx
    a[2, 2] -= head_rot
    return np.linalg.solve(a, b)


#: swimmers a :func:`balance_block` call takes: its loops run across them, so they vectorise
#: (8 float64 lanes of AVX-512 twice) with each swimmer's sums still taken node by node
BALANCE_LANES = 16

#: the scratch rows of :func:`balance_block`: 15 trapezoid sums, then the running tangent,
#: R and w
_SUMS, _RUNNING = 15, 6


@numba.njit(cache=True, error_model="numpy", inline="always")
def _cos_sin(theta):  # pragma: no cover - compiled
    """(cos θ, sin θ) by arithmetic alone, so that a loop of them vectorises (libm's do not).

    θ is reduced to [−π, π] by whole turns, the Taylor series (to u¹⁴ and u¹³) taken at
    u = θ/8 and the angle doubled three times: within 2e-15 of libm for |θ| ≤ 40 (a
    flagellum's tangent angles are a few radians); the reduction loses about |θ|·1e-16."""
    k = np.rint(theta * (0.5 / np.pi))
    r = (theta - k * 6.283185307179586) - k * 2.4492935982947064e-16    # 2π in two parts
    u = 0.125 * r
    q = u * u
    c = 1.0 + q * (-1 / 2 + q * (1 / 24 + q * (-1 / 720 + q * (1 / 40320 + q * (
        -1 / 3628800 + q * (1 / 479001600 + q * (-1 / 87178291200)))))))
    s = u * (1.0 + q * (-1 / 6 + q * (1 / 120 + q * (-1 / 5040 + q * (1 / 362880 + q * (
        -1 / 39916800 + q * (1 / 6227020800)))))))
    for _ in range(3):
        c, s = (c - s) * (c + s), 2.0 * s * c
    return c, s


@numba.njit(cache=True, error_model="numpy")
def balance_block(gamma, gamma_t, body, out):  # pragma: no cover - compiled
    """Head-frame (U_x, U_y, Ω) → out (3, L) of the shapes γ, γ_t (m, L) (θ₀ = 0; one column
    per swimmer, L = :data:`BALANCE_LANES`), ``body`` from :func:`body_vector`.

    The balance of :func:`_one` (same nodes, same trapezoid rules) with its arithmetic
    rearranged to run across swimmers.  RFT drag on a velocity v is −Sp⁴ (v − ½ (v·t) t), so
    every entry of the symmetric resistance matrix and of the deformation's force is a
    trapezoid sum of a few products of t, R and w (q = R × t, p = w·t), accumulated in one
    pass over the nodes; the 3 × 3 system is solved by cofactors.  Each swimmer's numbers do
    not depend on its column or the others'.  Agrees with :func:`rigid_body_velocity` to
    1e-13 (``tests/test_swimmer.py``); the cost per swimmer is on docs/benchmarks.md."""
    m, lanes = gamma.shape[0], BALANCE_LANES
    h = 1.0 / (m - 1)
    sp4, head_t, head_n, head_rot, eps = body[0], body[1], body[2], body[3], body[4]
    # allocated here, the scratch provably aliases no argument, which lets the loops vectorise
    acc = np.zeros((_SUMS + _RUNNING, lanes))
    for i in range(m):
        wgt = h * (0.5 if i == 0 or i == m - 1 else 1.0)
        for r in range(lanes):
            tx, ty = _cos_sin(gamma[i, r])
            if i == 0:
                rx = ry = wx = wy = 0.0
            else:                                  # R and w by the trapezoid rule
                ux, uy, g_prev = acc[15, r], acc[16, r], gamma_t[i - 1, r]
                rx = acc[17, r] + 0.5 * h * (ux + tx)
                ry = acc[18, r] + 0.5 * h * (uy + ty)
                wx = acc[19, r] + 0.5 * h * (-g_prev * uy - gamma_t[i, r] * ty)
                wy = acc[20, r] + 0.5 * h * (g_prev * ux + gamma_t[i, r] * tx)
            acc[15, r], acc[16, r], acc[17, r], acc[18, r] = tx, ty, rx, ry
            acc[19, r], acc[20, r] = wx, wy
            q = rx * ty - ry * tx
            p = wx * tx + wy * ty
            wtx, wty = wgt * tx, wgt * ty
            acc[0, r] += wtx * tx
            acc[1, r] += wtx * ty
            acc[2, r] += wty * ty
            acc[3, r] += wgt * rx
            acc[4, r] += wgt * ry
            acc[5, r] += q * wtx
            acc[6, r] += q * wty
            acc[7, r] += wgt * (rx * rx + ry * ry)
            acc[8, r] += wgt * q * q
            acc[9, r] += wgt * wx
            acc[10, r] += wgt * wy
            acc[11, r] += p * wtx
            acc[12, r] += p * wty
            acc[13, r] += wgt * (rx * wy - ry * wx)
            acc[14, r] += wgt * p * q
    for r in range(lanes):
        # flagellum: −Sp⁴ [∫(I − ½ttᵀ), ∫(ẑ×R − ½ q t); ·, ∫(|R|² − ½ q²)]; w on the right
        a00 = -sp4 * (1.0 - 0.5 * acc[0, r])
        a01 = -sp4 * (-0.5 * acc[1, r])
        a11 = -sp4 * (1.0 - 0.5 * acc[2, r])
        a02 = -sp4 * (-acc[4, r] - 0.5 * acc[5, r])
        a12 = -sp4 * (acc[3, r] - 0.5 * acc[6, r])
        a22 = -sp4 * (acc[7, r] - 0.5 * acc[8, r])
        b0 = sp4 * (acc[9, r] - 0.5 * acc[11, r])
        b1 = sp4 * (acc[10, r] - 0.5 * acc[12, r])
        b2 = sp4 * (acc[13, r] - 0.5 * acc[14, r])
        # head: −Sp_T (u·t₀) t₀ − Sp_N (u·n₀) n₀ at its centre l = −ε t₀, which Ω moves by
        # ẑ × l; torque about the base l × f, and −Sp_Ω Ω
        t0x, t0y = _cos_sin(gamma[0, r])
        lx, ly = -eps * t0x, -eps * t0y
        kxx = head_t * t0x * t0x + head_n * t0y * t0y
        kxy = (head_t - head_n) * t0x * t0y
        kyy = head_t * t0y * t0y + head_n * t0x * t0x
        fx, fy = kxx * -ly + kxy * lx, kxy * -ly + kyy * lx
        a00 -= kxx
        a01 -= kxy
        a11 -= kyy
        a02 -= fx
        a12 -= fy
        a22 -= (lx * fy - ly * fx) + head_rot
        c00 = a11 * a22 - a12 * a12
        c01 = a02 * a12 - a01 * a22
        c02 = a01 * a12 - a02 * a11
        c11 = a00 * a22 - a02 * a02
        c12 = a01 * a02 - a00 * a12
        c22 = a00 * a11 - a01 * a01
        det = a00 * c00 + a01 * c01 + a02 * c02
        out[0, r] = (c00 * b0 + c01 * b1 + c02 * b2) / det
        out[1, r] = (c01 * b0 + c11 * b1 + c12 * b2) / det
        out[2, r] = (c02 * b0 + c12 * b1 + c22 * b2) / det
