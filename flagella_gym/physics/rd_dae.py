"""The reaction-diffusion (RD) beat model in the head frame, as an index-1 DAE F(t, y, y') = 0.

    μa ζ n̄ γ_t = γ_ss − μ (γ − C s) + μa ñ − λ γ_t ,   0 < s ≤ 1
    n±_t      = η (1 − n±) − (1 − η) n± exp[f* (1 ± ζ γ_t)]
    γ_t(0) + γ(0) = 0 (base, the paper's penalised form of γ(0) = 0),   γ_s(1) = C (tip)

Discretisation (docs/model.md): m equally spaced nodes, h = 1/(m − 1), centred second differences,
and a mirror node beyond the tip (γ_m = γ_{m−2} + 2hC) so the tip keeps its own moment
balance.

Why the shear rate is not taken from y′: written with γ_t = y′ inside the detachment
exponentials the residual is strongly nonlinear in y′ and IDA stalls at the paper's fitted
sets.  Here the motor residuals use the shear rate the moment balance gives for the current
state, V(y) = (γ_ss − μ(γ − Cs) + μa ñ)/(μa ζ n̄ + λ), so y′ enters every residual linearly.
(Carrying V as an extra algebraic unknown does the same, with 101 more unknowns, and was
measured slower on the paper grid.)

Unknowns are interleaved per node, ``y[3i:3i+3] = (γ_i, n+_i, n−_i)``, giving a banded
Jacobian: ∂F/∂y has half-bandwidths (5, 3) (node i's motor rows see γ_{i±1} through V),
∂F/∂y' is diagonal.  All unknowns are differential.
"""

from __future__ import annotations

import numba
import numpy as np

from ..parameters import MotorParams
from .motors import (equilibrium_bound_fraction, motor_rates, motor_rates_array,
                     motor_relaxation, motor_shear_slopes)

__all__ = ["FIELDS", "NV", "LOWER_BANDWIDTH", "UPPER_BANDWIDTH", "pack_params",
           "residual", "jacobian", "relaxation_rates", "node_drive_drag", "shear_rate",
           "shear_rate_into", "pack_state",
           "initial_state", "algebraic_mask", "motor_mask", "unpack"]

#: Per-node unknowns, in storage order.
FIELDS = ("gamma", "n_plus", "n_minus")
NV = len(FIELDS)
LOWER_BANDWIDTH = 5
UPPER_BANDWIDTH = 3

# Indices into the parameter vector read by the compiled residual.
(P_MU, P_MU_A, P_ETA, P_ZETA, P_FSTAR, P_LAM, P_C, P_FEEDBACK, P_H, P_DRAG_KNEE,
 P_DRAG_BEND) = range(11)


def pack_params(params: MotorParams, points: int) -> np.ndarray:
    """Parameter vector for :func:`residual`; shape (11,)."""
    return np.array([params.mu, params.mu_a, params.eta, params.zeta, params.f_star,
                     params.lam, params.curvature, float(params.feedback),
                     1.0 / (points - 1), *drag_floor_coefficients(params)])


#: The smallest sliding drag, as a fraction of the drag at rest μa ζ·2n₀ (both teams at their
#: equilibrium n₀).  The moment balance drag·γ_t = drive is singular where both teams detach
#: at a node and there is no internal friction (λ = 0, the paper's model): the shear rate
#: ∝ 1/n̄ and the detachment it drives (e^{f*(1 + ζγ_t)}) run away together, and no
#: integrator passes it.  Below this floor the drag is held at it, a minimal internal
#: friction that only acts there; states whose drag stays above twice it are computed exactly
#: as without it (docs/model.md §3.2; the paper grid's beats stay above 15 % of the rest drag).
DRAG_FLOOR_FRACTION = 1e-2


def sliding_drag_floor(params: MotorParams) -> float:
    """The drag floor DRAG_FLOOR_FRACTION·μa ζ·2n₀ (dimensionless, as μa ζ n̄)."""
    n0 = equilibrium_bound_fraction(params.eta, params.f_star)
    return DRAG_FLOOR_FRACTION * params.mu_a * params.zeta * 2.0 * n0


def drag_floor_coefficients(params: MotorParams) -> tuple[float, float]:
    """(knee 2f, bend 1/(4f)) of :func:`floored_drag` for the floor f of ``params`` ((0, 0)
    for f = 0: every drag as it is)."""
    floor = sliding_drag_floor(params)
    return (2.0 * floor, 0.25 / floor) if floor > 0.0 else (0.0, 0.0)


@numba.njit(cache=True)
def shear_stencil(g_prev: float, g: float, g_next: float, is_tip: bool, h: float,
                  curvature: float) -> float:
    """γ_ss at one node; at the tip the mirror node γ_m = γ_{m-2} + 2hC replaces g_next."""
    if is_tip:
        return 2.0 * (g_prev - g + h * curvature) / (h * h)
    return (g_next - 2.0 * g + g_prev) / (h * h)


#: Stand-in for a sliding drag μa ζ n̄ + λ of exactly 0 where there is no drag floor (a floor
#: of 0: no motors, μa ζ = 0): a finite, huge shear rate -- the integrator fails its step --
#: instead of a ZeroDivisionError inside the solver.
DRAG_FLOOR = 1e-300


@numba.njit(cache=True, inline="always")
def balance_coefficients(p: np.ndarray) -> tuple[float, float, float, float, float, float,
                                                  float, float]:
    """(μ, μa, ζ, λ, C, h, knee, bend) of the moment balance, read from ``p`` once per
    residual rather than at every node (the residual writes into an array numba cannot prove
    distinct from p, so loads inside the node loop are repeated)."""
    return (p[P_MU], p[P_MU_A], p[P_ZETA], p[P_LAM], p[P_C], p[P_H], p[P_DRAG_KNEE],
            p[P_DRAG_BEND])


@numba.njit(cache=True, inline="always")
def floored_drag(drag: float, knee: float, bend: float) -> float:
    """The sliding drag held above the floor f (see DRAG_FLOOR_FRACTION), with knee = 2f and
    bend = 1/(4f) (:func:`drag_floor_coefficients`): unchanged above 2f, f + drag²/(4f) =
    drag + (2f − drag)²/(4f) below (continuous with its first derivative, so Newton sees no
    kink), f for drag ≤ 0 (a Newton iterate with negative bound fractions).  knee = bend = 0
    leaves every drag as it is, but for a drag of exactly 0: DRAG_FLOOR."""
    if drag <= knee:
        if drag > 0.0:
            gap = knee - drag
            drag += gap * gap * bend
        elif knee > 0.0:
            drag = 0.5 * knee
        elif drag == 0.0:
            drag = DRAG_FLOOR
    return drag


@numba.njit(cache=True, inline="always")
def node_drive_drag(y: np.ndarray, i: int, m: int, c: tuple) -> tuple[float, float]:
    """Moment balance at node i ≥ 1: (drive, drag) with drag·γ_t = drive; ``c`` the
    :func:`balance_coefficients`."""
    mu, mu_a, zeta, lam, curv, h, knee, bend = c
    k = NV * i
    g, npl, nmi = y[k], y[k + 1], y[k + 2]
    g_next = y[k + NV] if i < m - 1 else 0.0
    gss = shear_stencil(y[k - NV], g, g_next, i == m - 1, h, curv)
    drive = gss - mu * (g - curv * i * h) + mu_a * (nmi - npl)
    return drive, floored_drag(mu_a * zeta * (npl + nmi) + lam, knee, bend)


@numba.njit(cache=True, inline="always")
def _node_balance(y: np.ndarray, i: int, m: int, c: tuple) -> tuple[float, float, float]:
    """(shear rate V, drive, drag) at node i: the base condition γ_t(0) = −γ(0) at i = 0
    (drive −γ(0), drag 1), else the moment balance drag·γ_t = drive solved for V."""
    if i == 0:
        return -y[0], -y[0], 1.0
    drive, drag = node_drive_drag(y, i, m, c)
    return drive / drag, drive, drag


@numba.njit(cache=True)
def residual(t: float, y: np.ndarray, yp: np.ndarray, r: np.ndarray, p: np.ndarray) -> None:
    """Residual F(t, y, y') of the discretised RD model, written into ``r`` (shape (3m,))."""
    eta, zeta, f_star, feedback = p[P_ETA], p[P_ZETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    m = y.shape[0] // NV
    c = balance_coefficients(p)
    for i in range(m):
        k = NV * i
        rate, drive, drag = _node_balance(y, i, m, c)
        r[k] = yp[k] - rate if i == 0 else drag * yp[k] - drive
        dp, dm = motor_rates(y[k + 1], y[k + 2], rate, eta, f_star, zeta, feedback)
        r[k + 1] = yp[k + 1] - dp
        r[k + 2] = yp[k + 2] - dm


@numba.njit(cache=True, inline="always")
def floored_drag_slope(drag: float, knee: float, bend: float) -> float:
    """d(floored_drag)/d(drag) at ``drag`` (see :func:`floored_drag`)."""
    if drag <= knee:
        if drag > 0.0:
            return 1.0 - 2.0 * (knee - drag) * bend
        if knee > 0.0 or drag == 0.0:
            return 0.0
    return 1.0


@numba.njit(cache=True)
def jacobian(t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray, uband: int,
             fy: np.ndarray, fyp: np.ndarray) -> None:
    """The exact ∂F/∂y and ∂F/∂y' of :func:`residual` at (t, y, y'), in the BDF kernel's
    band storage by column, ``fy[j, uband + i − j] = ∂F_i/∂y_j`` (fy (3m, lband + uband + 1),
    fyp likewise; entries off the residual's structure are left as they are: zero).

    Replaces 7 residual calls of a difference-quotient Jacobian by one pass; differentiates
    the floored drag and the capped exponents as the residual evaluates them."""
    eta, zeta, f_star, feedback = p[P_ETA], p[P_ZETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    m = y.shape[0] // NV
    c = balance_coefficients(p)
    mu, mu_a, lam, h, knee, bend = c[0], c[1], c[3], c[5], c[6], c[7]
    inv_h2 = 1.0 / (h * h)
    for i in range(m):
        k = NV * i
        npl, nmi = y[k + 1], y[k + 2]
        # the shear rate V and its derivatives by γ_{i-1}, γ_i, γ_{i+1}, n+_i, n-_i
        if i == 0:
            rate = -y[0]
            dv_prev, dv_self, dv_next, dv_plus, dv_minus = 0.0, -1.0, 0.0, 0.0, 0.0
            # the base row γ_0' + γ_0 sees γ_0 alone
            fy[k, uband] = 1.0
            fy[k + 1, uband - 1] = 0.0
            fy[k + 2, uband - 2] = 0.0
            fyp[k, uband] = 1.0
        else:
            drive, drag = node_drive_drag(y, i, m, c)
            rate = drive / drag
            slope = (floored_drag_slope(mu_a * zeta * (npl + nmi) + lam, knee, bend)
                     * mu_a * zeta)     # ∂drag/∂n±
            is_tip = i == m - 1
            d_prev = 2.0 * inv_h2 if is_tip else inv_h2
            d_next = 0.0 if is_tip else inv_h2
            d_self = -2.0 * inv_h2 - mu
            dv_prev, dv_self, dv_next = d_prev / drag, d_self / drag, d_next / drag
            dv_plus = (-mu_a - rate * slope) / drag
            dv_minus = (mu_a - rate * slope) / drag
            # γ row: drag(n±) γ' − drive(γ, n±)
            fy[k - NV, uband + NV] = -d_prev
            fy[k, uband] = -d_self
            if not is_tip:
                fy[k + NV, uband - NV] = -d_next
            fy[k + 1, uband - 1] = slope * yp[k] + mu_a
            fy[k + 2, uband - 2] = slope * yp[k] - mu_a
            fyp[k, uband] = drag
        # motor rows: n±' − η(1 − n±) + (1 − η) n± e^{a±(V)}; ∂F±/∂V, ∂F±/∂n± at fixed V
        w_plus, w_minus = motor_shear_slopes(npl, nmi, rate, eta, f_star, zeta, feedback)
        relax_plus, relax_minus = motor_relaxation(rate, eta, f_star, zeta, feedback)
        for row, w in ((k + 1, w_plus), (k + 2, w_minus)):
            if i > 0:
                fy[k - NV, uband + row - (k - NV)] = w * dv_prev
                if i < m - 1:
                    fy[k + NV, uband + row - (k + NV)] = w * dv_next
            fy[k, uband + row - k] = w * dv_self
            fy[k + 1, uband + row - k - 1] = w * dv_plus
            fy[k + 2, uband + row - k - 2] = w * dv_minus
        fy[k + 1, uband] += relax_plus
        fy[k + 2, uband] += relax_minus
        fyp[k + 1, uband] = 1.0
        fyp[k + 2, uband] = 1.0


@numba.njit(cache=True)
def relaxation_rates(y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Each unknown's own relaxation rate at the state y, per τ, into ``out`` (3m,): for the
    bound fractions K = η + (1 − η) e^{f*(1 ± ζ V)} (∂F/∂n± over ∂F/∂n±', the motor team's
    attachment plus detachment rate at the shear rate V the moment balance gives), 0 for γ
    (not reported).  The BDF kernel's stiff-decay error test reads it (see
    :func:`flagella_gym.numerics.bdf_kernel.advance`)."""
    eta, zeta, f_star, feedback = p[P_ETA], p[P_ZETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    m = y.shape[0] // NV
    c = balance_coefficients(p)
    for i in range(m):
        k = NV * i
        rate = _node_balance(y, i, m, c)[0]
        out[k] = 0.0
        out[k + 1], out[k + 2] = motor_relaxation(rate, eta, f_star, zeta, feedback)


@numba.njit(cache=True)
def shear_rate_into(y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """γ_t (m,) from the moment balance for one state y (3m,), compiled (cf. shear_rate)."""
    m = y.shape[0] // NV
    out[0] = -y[0]
    c = balance_coefficients(p)
    for i in range(1, m):
        drive, drag = node_drive_drag(y, i, m, c)
        out[i] = drive / drag


def algebraic_mask(points: int) -> np.ndarray:
    """Boolean mask (3m,) of algebraic unknowns: none in this formulation."""
    return np.zeros(points * NV, dtype=bool)


def motor_mask(points: int) -> np.ndarray:
    """Boolean mask (3m,) of the bound fractions n± (kept non-negative by the solver)."""
    mask = np.zeros((points, NV), dtype=bool)
    mask[:, 1:] = True
    return mask.ravel()


def shear_rate(gamma: np.ndarray, n_plus: np.ndarray, n_minus: np.ndarray,
               params: MotorParams) -> np.ndarray:
    """γ_t from the moment balance for states of shape (..., m); same shape out (the
    compiled :func:`shear_rate_into` per state: one formula for residual and analysis)."""
    m = gamma.shape[-1]
    states = np.stack([gamma, n_plus, n_minus], axis=-1).reshape(-1, NV * m)
    rates = np.empty((states.shape[0], m))
    _shear_rates(states, pack_params(params, m), rates)
    return rates.reshape(gamma.shape)


@numba.njit(cache=True)
def _shear_rates(states: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    for k in range(states.shape[0]):
        shear_rate_into(states[k], p, out[k])


def pack_state(gamma: np.ndarray, n_plus: np.ndarray, n_minus: np.ndarray,
               params: MotorParams) -> tuple[np.ndarray, np.ndarray]:
    """Consistent (y, y') from the fields, each of shape (m,)."""
    rate = shear_rate(gamma, n_plus, n_minus, params)
    dp, dm = motor_rates_array(n_plus, n_minus, rate, params.eta, params.f_star, params.zeta,
                               params.feedback)
    y = np.stack([gamma, n_plus, n_minus], axis=1).ravel()
    yp = np.stack([rate, dp, dm], axis=1).ravel()
    return y, yp


def initial_state(params: MotorParams, points: int, amplitude: float = 1e-3
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The paper's start: γ = A exp(−((s − 0.5)/0.1)²) (γ(0) = 0), n± = n0; consistent (y, y')."""
    s = np.linspace(0.0, 1.0, points)
    gamma = amplitude * np.exp(-(((s - 0.5) / 0.1) ** 2))
    gamma[0] = 0.0
    n0 = np.full(points, equilibrium_bound_fraction(params.eta, params.f_star))
    return pack_state(gamma, n0, n0.copy(), params)


def unpack(y: np.ndarray) -> dict[str, np.ndarray]:
    """Split a state (3m,) or a stack (..., 3m) into the per-node fields, each (..., m)."""
    fields = y.reshape(y.shape[:-1] + (-1, NV))
    return {name: fields[..., j] for j, name in enumerate(FIELDS)}
