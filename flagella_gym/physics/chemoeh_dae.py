"""The chemo-elastohydrodynamic (chemoEH) free swimmer, as an index-1 DAE F(t, y, y') = 0.

Lab frame; head + flagellum + motors + resistive-force theory (docs/model.md, "chemoEH model"):

    moment:            μa ζ n̄ γ_t = γ_ss − μ (γ − C s) + μa ñ + N − λ γ_t
    normal kinematics: Sp⁴ θ_t = N_ss + 3 T_s θ_s + T θ_ss − 2 N θ_s²
    inextensibility:   2 T_ss − 3 N_s θ_s − 2 N θ_ss − T θ_s² = 0
    tip (s = 1):       N = T = 0, θ_s = C (mirror node, as in the RD model)
    base (s = 0):      Sp⁴ v_t = 2 (T_s − N θ_s),  Sp⁴ v_n = N_s + T θ_s,
                       T = Sp_T v_t,  N = Sp_N (v_n − ε θ0_t),  ∫N ds + ε N(0) = Sp_Ω θ0_t

with θ = θ0 + γ, θ0 the head angle.  As in :mod:`.rd` the motors see the shear rate the moment
balance gives for the current state, V = (γ_ss − μ(γ − Cs) + μa ñ + N)/(μa ζ n̄ + λ), so y′
enters every residual linearly.

Banded layout.  The head couples to every node through θ0_t (in θ_t = γ_t + θ0_t) and through
∫N ds; both are made local with two auxiliary algebraic unknowns per node: Ω_i, a copy of
θ0_t passed along the flagellum (Ω_i = Ω_{i−1}), and I_i = ∫_{s_i}^1 N ds accumulated from the
tip (trapezoid rule).  Per node the unknowns are ``(Ω, n+, N, γ, T, n−, I)`` (see ``FIELDS``);
node 0 holds the head angle θ0 in the γ slot (γ(0) ≡ 0) and is preceded by the base position.
Read from the head, the unknowns are

    [x0, y0, Ω_0, n+_0, N_0, θ0, T_0, n−_0, I_0, Ω_1, n+_1, …, I_{m−1}]   (7m + 2 unknowns)

and residual rows use the same slots (row k + G holds node k's moment balance, k + FN its
normal kinematics, k + FT its inextensibility), except the head block, whose nine equations
are placed so that the two reaching node 2 (one-sided base derivatives) sit last.

Storage order: tip first.  ``y`` is that head-first vector reversed (``X0``, ``Y0``,
``THETA0`` index it from the end), so the Newton matrix is factored from the tip, where
N = T = 0 hold, towards the head.  Eliminated from the head instead, the internal-force
rows make partial pivoting swap every node's N and T rows with the next node's, and the
factors fill to the whole band; from the tip, with the tip conditions scaled
like the rows next to them, the diagonal pivots hold down to the head block (see
:mod:`flagella_gym.numerics.banded`).  Half-bandwidths (12, 9): 12 below the diagonal at
the head, 9 inside the flagellum.
"""

from __future__ import annotations

import numba
import numpy as np

from ..parameters import SwimmerParams
from .hydro import head_drag
from .motors import (equilibrium_bound_fraction, motor_rates, motor_relaxation,
                     motor_shear_slopes)
from .rd_dae import drag_floor_coefficients, floored_drag, floored_drag_slope

__all__ = ["NV", "HEAD", "X0", "Y0", "THETA0", "FIELDS", "LOWER_BANDWIDTH", "UPPER_BANDWIDTH",
           "pack_params", "residual", "jacobian", "relaxation_rates", "algebraic_mask",
           "motor_mask", "shape_mask", "unpack", "initial_guess"]

#: Per-node unknowns in storage order.  The order is chosen so that the unknowns a row needs
#: from the neighbouring nodes (γ, N, T) sit mid-block: half-bandwidths 9 inside, 12 at the head.
FIELDS = ("omega_head", "n_plus", "N", "gamma", "T", "n_minus", "moment_integral")
NV = len(FIELDS)
HEAD = 2  # x0, y0 precede node 0
W, NP, FN, G, FT, NM, I = range(NV)
LOWER_BANDWIDTH = 12
UPPER_BANDWIDTH = 9
#: Indices in (tip-first) y of the base position x0, y0 and the head angle θ0 (node 0's γ slot).
X0, Y0, THETA0 = -1, -2, -(HEAD + G) - 1

(P_MU, P_MU_A, P_ETA, P_ZETA, P_FSTAR, P_LAM, P_C, P_FEEDBACK, P_H, P_SP4, P_SPT, P_SPN,
 P_SPW, P_EPS, P_DRAG_KNEE, P_DRAG_BEND) = range(16)


def pack_params(params: SwimmerParams, points: int) -> np.ndarray:
    """Parameter vector for :func:`residual`; shape (16,)."""
    drag = head_drag(params)
    return np.array([params.mu, params.mu_a, params.eta, params.zeta, params.f_star,
                     params.lam, params.curvature, float(params.feedback), 1.0 / (points - 1),
                     params.sp**4, drag.tangential, drag.normal, drag.rotational,
                     params.head_major, *drag_floor_coefficients(params)])


@numba.njit(cache=True)
def _gamma(y: np.ndarray, i: int) -> float:
    """γ_i (γ_0 ≡ 0: node 0's slot holds the head angle)."""
    return 0.0 if i == 0 else y[HEAD + NV * i + G]


@numba.njit(cache=True, inline="always")
def _moment_balance(y: np.ndarray, i: int, m: int, p: np.ndarray
                    ) -> tuple[float, float, float, float, float]:
    """At flagellum node i ≥ 1 (head-first storage): (γ_{i−1}, γ_{i+1}, γ_ss, drive, drag) of
    the moment balance drag·γ_t = drive -- the mirror node γ_{m} = γ_{m−2} + 2hC at the tip
    (γ_s(1) = C), the drag held above its floor (rd.floored_drag: the singular limit n̄ → 0)."""
    mu, mu_a, zeta, lam, curv, h = p[P_MU], p[P_MU_A], p[P_ZETA], p[P_LAM], p[P_C], p[P_H]
    k = HEAD + NV * i
    g, npl, nmi = y[k + G], y[k + NP], y[k + NM]
    g_prev = _gamma(y, i - 1)
    g_next = g_prev + 2.0 * h * curv if i == m - 1 else y[k + NV + G]
    gss = (g_next - 2.0 * g + g_prev) / (h * h)
    drive = gss - mu * (g - curv * i * h) + mu_a * (nmi - npl) + y[k + FN]
    drag = floored_drag(mu_a * zeta * (npl + nmi) + lam, p[P_DRAG_KNEE], p[P_DRAG_BEND])
    return g_prev, g_next, gss, drive, drag


@numba.njit(cache=True)
def residual(t: float, y: np.ndarray, yp: np.ndarray, r: np.ndarray, p: np.ndarray) -> None:
    """Residual of the discretised chemoEH model, written into ``r``; all of shape (7m + 2,),
    tip first (see the module docstring)."""
    _residual_head_first(t, y[::-1], yp[::-1], r[::-1], p)


@numba.njit(cache=True)
def _residual_head_first(t: float, y: np.ndarray, yp: np.ndarray, r: np.ndarray,
                         p: np.ndarray) -> None:
    """:func:`residual` on the head-first views of its arrays."""
    eta, zeta, f_star = p[P_ETA], p[P_ZETA], p[P_FSTAR]
    feedback, h = p[P_FEEDBACK] != 0.0, p[P_H]
    sp4, sp_t, sp_n, sp_w, eps = p[P_SP4], p[P_SPT], p[P_SPN], p[P_SPW], p[P_EPS]
    m = (y.shape[0] - HEAD) // NV
    h2 = h * h

    # Flagellum nodes 1 … m−1.
    for i in range(1, m):
        k = HEAD + NV * i
        tip = i == m - 1
        npl, nmi, n_c, t_c = y[k + NP], y[k + NM], y[k + FN], y[k + FT]
        g_prev, g_next, gss, drive, drag = _moment_balance(y, i, m, p)
        r[k + G] = drag * yp[k + G] - drive
        dp, dm = motor_rates(npl, nmi, drive / drag, eta, f_star, zeta, feedback)
        r[k + NP] = yp[k + NP] - dp
        r[k + NM] = yp[k + NM] - dm
        r[k + W] = y[k + W] - y[k - NV + W]
        if tip:
            # N = T = 0, scaled like the N_ss and T_ss rows of the node before, whose pivots
            # they must not undercut (the factorisation starts here).
            r[k + FN] = 2.0 * n_c / h2
            r[k + FT] = 4.0 * t_c / h2
            r[k + I] = y[k + I]
            continue
        n_prev, n_next = y[k - NV + FN], y[k + NV + FN]
        t_prev, t_next = y[k - NV + FT], y[k + NV + FT]
        gs = (g_next - g_prev) / (2.0 * h)
        ns = (n_next - n_prev) / (2.0 * h)
        ts = (t_next - t_prev) / (2.0 * h)
        nss = (n_next - 2.0 * n_c + n_prev) / h2
        tss = (t_next - 2.0 * t_c + t_prev) / h2
        r[k + FN] = sp4 * (yp[k + G] + y[k + W]) - (nss + 3.0 * ts * gs + t_c * gss
                                                    - 2.0 * n_c * gs * gs)
        r[k + FT] = 2.0 * tss - 3.0 * ns * gs - 2.0 * n_c * gss - t_c * gs * gs
        r[k + I] = y[k + I] - y[k + NV + I] - 0.5 * h * (n_c + n_next)

    # Head and base, node 0 (rows permuted to keep the band narrow, see module docstring).
    k = HEAD
    theta0 = y[k + G]
    c, s = np.cos(theta0), np.sin(theta0)
    v_t = yp[0] * c + yp[1] * s
    v_n = -yp[0] * s + yp[1] * c
    n0, t0, w0, i0 = y[k + FN], y[k + FT], y[k + W], y[k + I]
    n1, t1 = y[k + NV + FN], y[k + NV + FT]
    n2, t2 = y[k + 2 * NV + FN], y[k + 2 * NV + FT]
    gs0 = (4.0 * _gamma(y, 1) - _gamma(y, 2)) / (2.0 * h)
    ns0 = (-3.0 * n0 + 4.0 * n1 - n2) / (2.0 * h)
    ts0 = (-3.0 * t0 + 4.0 * t1 - t2) / (2.0 * h)
    dp, dm = motor_rates(y[k + NP], y[k + NM], 0.0, eta, f_star, zeta, feedback)
    r[0] = t0 - sp_t * v_t                                  # head drag, tangential
    r[1] = n0 - sp_n * (v_n - eps * w0)                     # head drag, normal
    r[2] = w0 - yp[k + G]                                   # Ω_0 = θ0_t
    r[3] = yp[k + NP] - dp
    r[4] = i0 + eps * n0 - sp_w * w0                        # torque on the head
    r[5] = i0 - y[k + NV + I] - 0.5 * h * (n0 + n1)         # ∫N ds, last trapezoid
    r[6] = yp[k + NM] - dm
    r[7] = sp4 * v_n - (ns0 + t0 * gs0)                     # base moves with the flagellum
    r[8] = sp4 * v_t - 2.0 * (ts0 - n0 * gs0)


@numba.njit(cache=True, inline="always")
def _put(band: np.ndarray, uband: int, row: int, col: int, value: float) -> None:
    """∂F_row/∂y_col, both head first, into ``band`` = the kernel's tip-first band storage
    reversed along its columns (``fy[::-1]``): tip-first row n−1−row and column n−1−col sit at
    fy[n−1−col, uband + col − row], i.e. band[col, uband + col − row]."""
    band[col, uband + col - row] = value


@numba.njit(cache=True)
def jacobian(t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray, uband: int,
             fy: np.ndarray, fyp: np.ndarray) -> None:
    """The exact ∂F/∂y and ∂F/∂y' of :func:`residual` at (t, y, y') (tip first, (7m + 2,)),
    in the BDF kernel's band storage by column, ``fy[j, uband + i − j] = ∂F_i/∂y_j`` (fy
    (7m + 2, lband + uband + 1), fyp likewise).

    Every entry of the residual's structure is written at every call, whatever the state
    (a slope of 0 without sliding feedback, beyond the exponent cap or below the drag floor
    is written as 0), so the set written never changes; entries off it are left as they are:
    zero.  One pass in place of the 17 residual calls of a grouped difference-quotient
    Jacobian; differentiates the floored drag and the capped exponents as the residual
    evaluates them.  The BDF kernel refreshes it with every factorisation (docs/model.md
    §7.3 for what it changed, and the limit it needs on detached starts)."""
    _jacobian_head_first(y[::-1], yp[::-1], p, uband, fy[::-1], fyp[::-1])


@numba.njit(cache=True)
def _jacobian_head_first(y: np.ndarray, yp: np.ndarray, p: np.ndarray, uband: int,
                         fy: np.ndarray, fyp: np.ndarray) -> None:
    """:func:`jacobian` on the head-first views of y, y' and of the band storage (see
    :func:`_put`)."""
    m = (y.shape[0] - HEAD) // NV
    for i in range(1, m):
        _moment_motor_rows(y, yp, p, i, m, uband, fy, fyp)
        _force_rows(y, yp, p, i, m, uband, fy, fyp)
    _head_rows(y, yp, p, uband, fy, fyp)


@numba.njit(cache=True)
def _moment_motor_rows(y: np.ndarray, yp: np.ndarray, p: np.ndarray, i: int, m: int,
                       uband: int, fy: np.ndarray, fyp: np.ndarray) -> None:
    """Rows γ, n+, n− of flagellum node i ≥ 1 (head first): the moment balance
    drag(n±)·γ_t − drive(γ_{i−1}, γ_i, γ_{i+1}, n±, N_i), and the motor rows through the shear
    rate V = drive/drag (the columns of the moment balance, no γ_{i+1} at the tip, whose
    mirror node holds γ_{i−1}; no γ_{i−1} at node 1, next to γ_0 ≡ 0)."""
    mu, mu_a, zeta, lam, h = p[P_MU], p[P_MU_A], p[P_ZETA], p[P_LAM], p[P_H]
    eta, f_star, feedback = p[P_ETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    inv_h2 = 1.0 / (h * h)
    k = HEAD + NV * i
    tip = i == m - 1
    npl, nmi = y[k + NP], y[k + NM]
    drive, drag = _moment_balance(y, i, m, p)[3:]
    rate = drive / drag
    slope = (floored_drag_slope(mu_a * zeta * (npl + nmi) + lam, p[P_DRAG_KNEE],
                                p[P_DRAG_BEND]) * mu_a * zeta)   # ∂drag/∂n±
    # ∂drive/∂γ_{i−1}, ∂γ_i, ∂γ_{i+1}: the γ_ss stencil (the mirror node at the tip) and −μ
    d_prev = 2.0 * inv_h2 if tip else inv_h2
    d_self = -2.0 * inv_h2 - mu
    d_next = 0.0 if tip else inv_h2
    row = k + G
    if i > 1:
        _put(fy, uband, row, k - NV + G, -d_prev)
    _put(fy, uband, row, k + G, -d_self)
    if not tip:
        _put(fy, uband, row, k + NV + G, -d_next)
    _put(fy, uband, row, k + NP, slope * yp[row] + mu_a)
    _put(fy, uband, row, k + NM, slope * yp[row] - mu_a)
    _put(fy, uband, row, k + FN, -1.0)
    _put(fyp, uband, row, row, drag)
    # motor rows n±' − ṅ±(n±, V): ∂F±/∂V = w± (motors.motor_shear_slopes) times
    # ∂V/∂x = (∂drive/∂x − V ∂drag/∂x)/drag, plus the own relaxation rate at fixed V
    w_plus, w_minus = motor_shear_slopes(npl, nmi, rate, eta, f_star, zeta, feedback)
    relax_plus, relax_minus = motor_relaxation(rate, eta, f_star, zeta, feedback)
    dv_plus = (-mu_a - rate * slope) / drag
    dv_minus = (mu_a - rate * slope) / drag
    for row, w, own_plus, own_minus in ((k + NP, w_plus, relax_plus, 0.0),
                                        (k + NM, w_minus, 0.0, relax_minus)):
        if i > 1:
            _put(fy, uband, row, k - NV + G, w * d_prev / drag)
        _put(fy, uband, row, k + G, w * d_self / drag)
        if not tip:
            _put(fy, uband, row, k + NV + G, w * d_next / drag)
        _put(fy, uband, row, k + NP, w * dv_plus + own_plus)
        _put(fy, uband, row, k + NM, w * dv_minus + own_minus)
        _put(fy, uband, row, k + FN, w / drag)
        _put(fyp, uband, row, row, 1.0)


@numba.njit(cache=True)
def _force_rows(y: np.ndarray, yp: np.ndarray, p: np.ndarray, i: int, m: int, uband: int,
                fy: np.ndarray, fyp: np.ndarray) -> None:
    """Rows Ω, N, T, I of flagellum node i ≥ 1 (head first): the copy Ω_i = Ω_{i−1}; at the
    tip N = T = I = 0 (scaled as in :func:`residual`); inside, normal kinematics and
    inextensibility on the centred stencils of N, T and γ (θ_s = γ_s, θ_ss = γ_ss: θ0 is
    uniform; no γ_{i−1} column at node 1, γ_0 ≡ 0), and the trapezoid of ∫N ds."""
    sp4, h = p[P_SP4], p[P_H]
    inv_h2, inv_2h = 1.0 / (h * h), 0.5 / h
    k = HEAD + NV * i
    _put(fy, uband, k + W, k + W, 1.0)
    _put(fy, uband, k + W, k - NV + W, -1.0)
    if i == m - 1:
        _put(fy, uband, k + FN, k + FN, 2.0 * inv_h2)
        _put(fy, uband, k + FT, k + FT, 4.0 * inv_h2)
        _put(fy, uband, k + I, k + I, 1.0)
        return
    n_c, t_c = y[k + FN], y[k + FT]
    g_prev, g_next = _gamma(y, i - 1), y[k + NV + G]
    gs = (g_next - g_prev) * inv_2h
    gss = (g_next - 2.0 * y[k + G] + g_prev) * inv_h2
    ns = (y[k + NV + FN] - y[k - NV + FN]) * inv_2h
    ts = (y[k + NV + FT] - y[k - NV + FT]) * inv_2h

    # Sp⁴ (γ_t + Ω) − (N_ss + 3 T_s θ_s + T θ_ss − 2 N θ_s²)
    row = k + FN
    _put(fy, uband, row, k + W, sp4)
    _put(fyp, uband, row, k + G, sp4)
    _put(fy, uband, row, k - NV + FN, -inv_h2)
    _put(fy, uband, row, k + FN, 2.0 * inv_h2 + 2.0 * gs * gs)
    _put(fy, uband, row, k + NV + FN, -inv_h2)
    _put(fy, uband, row, k - NV + FT, 3.0 * gs * inv_2h)
    _put(fy, uband, row, k + FT, -gss)
    _put(fy, uband, row, k + NV + FT, -3.0 * gs * inv_2h)
    by_gs = 3.0 * ts - 4.0 * n_c * gs           # ∂(the bracket)/∂θ_s
    if i > 1:
        _put(fy, uband, row, k - NV + G, by_gs * inv_2h - t_c * inv_h2)
    _put(fy, uband, row, k + G, 2.0 * t_c * inv_h2)
    _put(fy, uband, row, k + NV + G, -by_gs * inv_2h - t_c * inv_h2)

    # 2 T_ss − 3 N_s θ_s − 2 N θ_ss − T θ_s²
    row = k + FT
    _put(fy, uband, row, k - NV + FT, 2.0 * inv_h2)
    _put(fy, uband, row, k + FT, -4.0 * inv_h2 - gs * gs)
    _put(fy, uband, row, k + NV + FT, 2.0 * inv_h2)
    _put(fy, uband, row, k - NV + FN, 3.0 * gs * inv_2h)
    _put(fy, uband, row, k + FN, -2.0 * gss)
    _put(fy, uband, row, k + NV + FN, -3.0 * gs * inv_2h)
    by_gs = -3.0 * ns - 2.0 * t_c * gs          # ∂(the row)/∂θ_s
    if i > 1:
        _put(fy, uband, row, k - NV + G, -by_gs * inv_2h - 2.0 * n_c * inv_h2)
    _put(fy, uband, row, k + G, 4.0 * n_c * inv_h2)
    _put(fy, uband, row, k + NV + G, by_gs * inv_2h - 2.0 * n_c * inv_h2)

    # I_i − I_{i+1} − h (N_i + N_{i+1})/2
    row = k + I
    _put(fy, uband, row, k + I, 1.0)
    _put(fy, uband, row, k + NV + I, -1.0)
    _put(fy, uband, row, k + FN, -0.5 * h)
    _put(fy, uband, row, k + NV + FN, -0.5 * h)


@numba.njit(cache=True)
def _head_rows(y: np.ndarray, yp: np.ndarray, p: np.ndarray, uband: int, fy: np.ndarray,
               fyp: np.ndarray) -> None:
    """The head block's rows 0 … 8 (head first; see :func:`residual`): the base velocity in
    the head's frame, (v_t, v_n) = R(−θ0)(x0', y0'), turns with θ0 (∂v_t/∂θ0 = v_n,
    ∂v_n/∂θ0 = −v_t); node 0's motors see V = 0; the one-sided base derivatives reach node 2."""
    eta, zeta, f_star, feedback = p[P_ETA], p[P_ZETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    h, sp4, sp_t, sp_n, sp_w, eps = p[P_H], p[P_SP4], p[P_SPT], p[P_SPN], p[P_SPW], p[P_EPS]
    inv_2h = 0.5 / h
    k = HEAD
    th = k + G                                  # θ0's column
    c, s = np.cos(y[th]), np.sin(y[th])
    v_t = yp[0] * c + yp[1] * s
    v_n = -yp[0] * s + yp[1] * c
    n0, t0 = y[k + FN], y[k + FT]
    gs0 = (4.0 * _gamma(y, 1) - _gamma(y, 2)) * inv_2h
    # T0 − Sp_T v_t
    _put(fy, uband, 0, k + FT, 1.0)
    _put(fy, uband, 0, th, -sp_t * v_n)
    _put(fyp, uband, 0, 0, -sp_t * c)
    _put(fyp, uband, 0, 1, -sp_t * s)
    # N0 − Sp_N (v_n − ε Ω0)
    _put(fy, uband, 1, k + FN, 1.0)
    _put(fy, uband, 1, k + W, sp_n * eps)
    _put(fy, uband, 1, th, sp_n * v_t)
    _put(fyp, uband, 1, 0, sp_n * s)
    _put(fyp, uband, 1, 1, -sp_n * c)
    # Ω0 − θ0'
    _put(fy, uband, 2, k + W, 1.0)
    _put(fyp, uband, 2, th, -1.0)
    # node 0's motors at rest (V = 0)
    relax_plus, relax_minus = motor_relaxation(0.0, eta, f_star, zeta, feedback)
    _put(fy, uband, 3, k + NP, relax_plus)
    _put(fyp, uband, 3, k + NP, 1.0)
    _put(fy, uband, 6, k + NM, relax_minus)
    _put(fyp, uband, 6, k + NM, 1.0)
    # I0 + ε N0 − Sp_Ω Ω0
    _put(fy, uband, 4, k + I, 1.0)
    _put(fy, uband, 4, k + FN, eps)
    _put(fy, uband, 4, k + W, -sp_w)
    # I0 − I1 − h (N0 + N1)/2
    _put(fy, uband, 5, k + I, 1.0)
    _put(fy, uband, 5, k + NV + I, -1.0)
    _put(fy, uband, 5, k + FN, -0.5 * h)
    _put(fy, uband, 5, k + NV + FN, -0.5 * h)
    # Sp⁴ v_n − (N_s + T θ_s) at s = 0, one-sided: N_s = (−3N0 + 4N1 − N2)/2h, likewise T_s, θ_s
    _put(fy, uband, 7, th, -sp4 * v_t)
    _put(fyp, uband, 7, 0, -sp4 * s)
    _put(fyp, uband, 7, 1, sp4 * c)
    _put(fy, uband, 7, k + FN, 3.0 * inv_2h)
    _put(fy, uband, 7, k + NV + FN, -4.0 * inv_2h)
    _put(fy, uband, 7, k + 2 * NV + FN, inv_2h)
    _put(fy, uband, 7, k + FT, -gs0)
    _put(fy, uband, 7, k + NV + G, -4.0 * t0 * inv_2h)
    _put(fy, uband, 7, k + 2 * NV + G, t0 * inv_2h)
    # Sp⁴ v_t − 2 (T_s − N θ_s) at s = 0
    _put(fy, uband, 8, th, sp4 * v_n)
    _put(fyp, uband, 8, 0, sp4 * c)
    _put(fyp, uband, 8, 1, sp4 * s)
    _put(fy, uband, 8, k + FT, 6.0 * inv_2h)
    _put(fy, uband, 8, k + NV + FT, -8.0 * inv_2h)
    _put(fy, uband, 8, k + 2 * NV + FT, 2.0 * inv_2h)
    _put(fy, uband, 8, k + FN, 2.0 * gs0)
    _put(fy, uband, 8, k + NV + G, 8.0 * n0 * inv_2h)
    _put(fy, uband, 8, k + 2 * NV + G, -2.0 * n0 * inv_2h)

@numba.njit(cache=True)
def relaxation_rates(y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Each unknown's own relaxation rate at the state y (tip first), per τ, into ``out``
    (7m + 2,): η + (1 − η) e^{f*(1 ± ζ V)} for the bound fractions (V the shear rate of the
    moment balance, 0 at the base, as in :func:`residual`), 0 elsewhere (not reported)."""
    _relaxation_head_first(y[::-1], p, out[::-1])


@numba.njit(cache=True)
def _relaxation_head_first(y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    eta, zeta, f_star, feedback = p[P_ETA], p[P_ZETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    m = (y.shape[0] - HEAD) // NV
    out[:] = 0.0
    for i in range(m):
        k = HEAD + NV * i
        rate = 0.0
        if i > 0:
            drive, drag = _moment_balance(y, i, m, p)[3:]
            rate = drive / drag
        out[k + NP], out[k + NM] = motor_relaxation(rate, eta, f_star, zeta, feedback)


def _node_mask(points: int, slots: list[int], head: bool = False) -> np.ndarray:
    """Boolean mask (7m + 2,), tip first, of the given per-node slots (and x0, y0)."""
    mask = np.zeros(HEAD + NV * points, dtype=bool)
    mask[:HEAD] = head
    mask[HEAD:].reshape(points, NV)[:, slots] = True
    return mask[::-1].copy()


def algebraic_mask(points: int) -> np.ndarray:
    """Boolean mask (7m + 2,) of the algebraic unknowns N, T, Ω, I."""
    return _node_mask(points, [FN, FT, W, I])


def motor_mask(points: int) -> np.ndarray:
    """Boolean mask of the bound fractions n± (kept non-negative by the solver)."""
    return _node_mask(points, [NP, NM])


def shape_mask(points: int) -> np.ndarray:
    """Boolean mask of the shape and position unknowns γ (θ0 at node 0), x0, y0."""
    return _node_mask(points, [G], head=True)


def unpack(y: np.ndarray) -> dict[str, np.ndarray]:
    """Fields of a state (7m+2,) or stack (..., 7m+2): per-node arrays (..., m) and the head.

    Returns ``gamma`` (with γ_0 = 0), ``theta`` (lab-frame tangent angle), ``n_plus``,
    ``n_minus``, ``N``, ``T``, and ``x0``, ``y0``, ``theta0``, ``omega0`` (θ0_t) of shape (...).
    """
    y = y[..., ::-1]            # head first
    body = y[..., HEAD:].reshape(y.shape[:-1] + (-1, NV))
    theta0 = body[..., 0, G]
    gamma = body[..., G].copy()
    gamma[..., 0] = 0.0
    return {"gamma": gamma, "theta": gamma + theta0[..., None], "n_plus": body[..., NP],
            "n_minus": body[..., NM], "N": body[..., FN], "T": body[..., FT],
            "x0": y[..., 0], "y0": y[..., 1], "theta0": theta0, "omega0": body[..., 0, W]}


def initial_guess(params: SwimmerParams, gamma: np.ndarray, n_plus: np.ndarray,
                  n_minus: np.ndarray, x0: float = 0.0, y0: float = 0.0,
                  theta0: float = 0.0) -> np.ndarray:
    """State vector (tip first) with the given differential fields and zero algebraic
    unknowns."""
    m = gamma.shape[0]
    y = np.zeros(HEAD + NV * m)
    body = y[HEAD:].reshape(m, NV)
    body[:, G] = gamma
    body[0, G] = theta0
    body[:, NP] = n_plus
    body[:, NM] = n_minus
    y[0], y[1] = x0, y0
    return y[::-1].copy()


def paper_start(params: SwimmerParams, points: int) -> np.ndarray:
    """The paper's Gaussian perturbation at rest, n± = n0, head at the origin facing −x."""
    s = np.linspace(0.0, 1.0, points)
    gamma = 1e-3 * np.exp(-(((s - 0.5) / 0.1) ** 2))
    n0 = np.full(points, equilibrium_bound_fraction(params.eta, params.f_star))
    return initial_guess(params, gamma, n0, n0.copy())
