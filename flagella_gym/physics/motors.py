"""Dynein kinetics shared by every model: two teams in a tug-of-war.

    n±_t = η (1 − n±) − (1 − η) n± exp[f* (1 ± ζ γ_t)]

Bound fractions n± are anchored in place (no diffusion); γ_t is the local shear rate.  With the
sliding feedback switched off the detachment rate is the constant (1 − η) e^{f*}.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["equilibrium_bound_fraction", "motor_rates", "motor_relaxation",
           "motor_shear_slopes", "EXPONENT_CAP"]

#: Largest exponent evaluated in the detachment rate.  Newton iterates far from the solution
#: can carry absurd shear rates; capping keeps the residual finite so the solver just cuts its step.
EXPONENT_CAP = 300.0


def equilibrium_bound_fraction(eta: float, f_star: float) -> float:
    """n0 = η / (η + (1 − η) e^{f*}): bound fraction of a motor team at rest."""
    return eta / (eta + (1.0 - eta) * math.exp(f_star))


@numba.njit(cache=True, inline="always")
def _exponents(shear_rate: float, f_star: float, zeta: float,
               feedback: bool) -> tuple[float, float]:
    """Detachment exponents f*(1 ± ζ γ_t) of the two teams, capped at EXPONENT_CAP (f* for
    both without sliding feedback)."""
    if feedback:
        return (min(f_star * (1.0 + zeta * shear_rate), EXPONENT_CAP),
                min(f_star * (1.0 - zeta * shear_rate), EXPONENT_CAP))
    return f_star, f_star


@numba.njit(cache=True, inline="always")
def motor_rates(n_plus: float, n_minus: float, shear_rate: float, eta: float, f_star: float,
                zeta: float, feedback: bool) -> tuple[float, float]:
    """Time derivatives (dn+/dt, dn-/dt) per τ at one node for shear rate γ_t (per τ)."""
    a_plus, a_minus = _exponents(shear_rate, f_star, zeta, feedback)
    detach = 1.0 - eta
    dn_plus = eta * (1.0 - n_plus) - detach * n_plus * math.exp(a_plus)
    dn_minus = eta * (1.0 - n_minus) - detach * n_minus * math.exp(a_minus)
    return dn_plus, dn_minus


@numba.njit(cache=True, inline="always")
def motor_relaxation(shear_rate: float, eta: float, f_star: float, zeta: float,
                     feedback: bool) -> tuple[float, float]:
    """The teams' own relaxation rates η + (1 − η) e^{f*(1 ± ζ γ_t)} per τ (−∂ṅ±/∂n± at
    fixed shear rate), exponent capped as in :func:`motor_rates`."""
    a_plus, a_minus = _exponents(shear_rate, f_star, zeta, feedback)
    detach = 1.0 - eta
    return eta + detach * math.exp(a_plus), eta + detach * math.exp(a_minus)


@numba.njit(cache=True, inline="always")
def motor_shear_slopes(n_plus: float, n_minus: float, shear_rate: float, eta: float,
                       f_star: float, zeta: float, feedback: bool) -> tuple[float, float]:
    """−∂ṅ±/∂γ_t per τ: the detachment terms' change with the shear rate,
    (1 − η) n± e^{a±} da±/dγ_t with da±/dγ_t = ±f*ζ (0 where the exponent is capped, and
    without sliding feedback), exponents as in :func:`motor_rates`."""
    if not feedback:
        return 0.0, 0.0
    a_plus, a_minus = _exponents(shear_rate, f_star, zeta, feedback)
    slope = f_star * zeta
    detach = 1.0 - eta
    s_plus = slope if f_star * (1.0 + zeta * shear_rate) < EXPONENT_CAP else 0.0
    s_minus = -slope if f_star * (1.0 - zeta * shear_rate) < EXPONENT_CAP else 0.0
    return (detach * n_plus * math.exp(a_plus) * s_plus,
            detach * n_minus * math.exp(a_minus) * s_minus)


def motor_rates_array(n_plus: np.ndarray, n_minus: np.ndarray, shear_rate: np.ndarray,
                      eta: float, f_star: float, zeta: float,
                      feedback: bool) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`motor_rates` for arrays of equal shape (numpy, not compiled)."""
    if feedback:
        a_plus = np.minimum(f_star * (1.0 + zeta * shear_rate), EXPONENT_CAP)
        a_minus = np.minimum(f_star * (1.0 - zeta * shear_rate), EXPONENT_CAP)
    else:
        a_plus = a_minus = np.full_like(shear_rate, f_star)
    detach = 1.0 - eta
    return (eta * (1.0 - n_plus) - detach * n_plus * np.exp(a_plus),
            eta * (1.0 - n_minus) - detach * n_minus * np.exp(a_minus))
