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
(Carrying V as an extra algebraic unknown does the same; measured on the paper grid it is
1.2-1.5x slower, with 101 more unknowns.)

Unknowns are interleaved per node, ``y[3i:3i+3] = (γ_i, n+_i, n−_i)``, giving a banded
Jacobian: ∂F/∂y has half-bandwidths (5, 3) (node i's motor rows see γ_{i±1} through V),
∂F/∂y' is diagonal.  All unknowns are differential.
"""

from __future__ import annotations

import numba
import numpy as np

from ..parameters import MotorParams
from .motors import (equilibrium_bound_fraction, motor_rates, motor_rates_array,
                     motor_relaxation)

__all__ = ["FIELDS", "NV", "LOWER_BANDWIDTH", "UPPER_BANDWIDTH", "pack_params",
           "residual", "relaxation_rates", "node_drive_drag", "shear_rate", "shear_rate_into",
           "pack_state",
           "initial_state", "algebraic_mask", "motor_mask", "unpack"]

#: Per-node unknowns, in storage order.
FIELDS = ("gamma", "n_plus", "n_minus")
NV = len(FIELDS)
LOWER_BANDWIDTH = 5
UPPER_BANDWIDTH = 3

# Indices into the parameter vector read by the compiled residual.
P_MU, P_MU_A, P_ETA, P_ZETA, P_FSTAR, P_LAM, P_C, P_FEEDBACK, P_H = range(9)


def pack_params(params: MotorParams, points: int) -> np.ndarray:
    """Parameter vector for :func:`residual`; shape (9,)."""
    return np.array([params.mu, params.mu_a, params.eta, params.zeta, params.f_star,
                     params.lam, params.curvature, float(params.feedback),
                     1.0 / (points - 1)])


@numba.njit(cache=True)
def shear_stencil(g_prev: float, g: float, g_next: float, is_tip: bool, h: float,
                  curvature: float) -> float:
    """γ_ss at one node; at the tip the mirror node γ_m = γ_{m-2} + 2hC replaces g_next."""
    if is_tip:
        return 2.0 * (g_prev - g + h * curvature) / (h * h)
    return (g_next - 2.0 * g + g_prev) / (h * h)


#: Stand-in for a sliding drag μa ζ n̄ + λ of exactly 0.  The balance drag·γ_t = drive is
#: singular where every motor at a node has detached and there is no internal friction
#: (λ = 0); a state on that limit (both bound fractions clipped to 0) then gives a finite, huge
#: shear rate -- the integrator fails its step and the env ends the episode -- instead of a
#: ZeroDivisionError inside the solver.  Any other drag (negative ones at Newton iterates
#: included) is used as it is.
DRAG_FLOOR = 1e-300


@numba.njit(cache=True, inline="always")
def node_drive_drag(y: np.ndarray, i: int, m: int, p: np.ndarray) -> tuple[float, float]:
    """Moment balance at node i ≥ 1: (drive, drag) with drag·γ_t = drive."""
    mu, mu_a, zeta, lam, curv, h = p[P_MU], p[P_MU_A], p[P_ZETA], p[P_LAM], p[P_C], p[P_H]
    k = NV * i
    g, npl, nmi = y[k], y[k + 1], y[k + 2]
    g_next = y[k + NV] if i < m - 1 else 0.0
    gss = shear_stencil(y[k - NV], g, g_next, i == m - 1, h, curv)
    drive = gss - mu * (g - curv * i * h) + mu_a * (nmi - npl)
    drag = mu_a * zeta * (npl + nmi) + lam
    if drag == 0.0:
        drag = DRAG_FLOOR
    return drive, drag


@numba.njit(cache=True, inline="always")
def _node_balance(y: np.ndarray, i: int, m: int, p: np.ndarray) -> tuple[float, float, float]:
    """(shear rate V, drive, drag) at node i: the base condition γ_t(0) = −γ(0) at i = 0
    (drive −γ(0), drag 1), else the moment balance drag·γ_t = drive solved for V."""
    if i == 0:
        return -y[0], -y[0], 1.0
    drive, drag = node_drive_drag(y, i, m, p)
    return drive / drag, drive, drag


@numba.njit(cache=True)
def residual(t: float, y: np.ndarray, yp: np.ndarray, r: np.ndarray, p: np.ndarray) -> None:
    """Residual F(t, y, y') of the discretised RD model, written into ``r`` (shape (3m,))."""
    eta, zeta, f_star, feedback = p[P_ETA], p[P_ZETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    m = y.shape[0] // NV
    for i in range(m):
        k = NV * i
        rate, drive, drag = _node_balance(y, i, m, p)
        r[k] = yp[k] - rate if i == 0 else drag * yp[k] - drive
        dp, dm = motor_rates(y[k + 1], y[k + 2], rate, eta, f_star, zeta, feedback)
        r[k + 1] = yp[k + 1] - dp
        r[k + 2] = yp[k + 2] - dm


@numba.njit(cache=True)
def relaxation_rates(y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Each unknown's own relaxation rate at the state y, per τ, into ``out`` (3m,): for the
    bound fractions K = η + (1 − η) e^{f*(1 ± ζ V)} (∂F/∂n± over ∂F/∂n±', the motor team's
    attachment plus detachment rate at the shear rate V the moment balance gives), 0 for γ
    (not reported).  The BDF kernel's stiff-decay error test reads it (see
    :func:`flagella_gym.numerics.bdf_kernel.advance`)."""
    eta, zeta, f_star, feedback = p[P_ETA], p[P_ZETA], p[P_FSTAR], p[P_FEEDBACK] != 0.0
    m = y.shape[0] // NV
    for i in range(m):
        k = NV * i
        rate = _node_balance(y, i, m, p)[0]
        out[k] = 0.0
        out[k + 1], out[k + 2] = motor_relaxation(rate, eta, f_star, zeta, feedback)


@numba.njit(cache=True)
def shear_rate_into(y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """γ_t (m,) from the moment balance for one state y (3m,), compiled (cf. shear_rate)."""
    m = y.shape[0] // NV
    out[0] = -y[0]
    for i in range(1, m):
        drive, drag = node_drive_drag(y, i, m, p)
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
