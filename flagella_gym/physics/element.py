"""The isolated shearing element: one pair of filaments, no neighbours, no bending.

    νa ζ n̄ γ_t = −γ + νa ñ,   n±_t = motor kinetics(γ_t)          (νa = μa/μ)

γ_t is explicit here (solve the force balance for it), so this is a plain ODE in (γ, n+, n−),
integrated with scipy's Radau.  Hopf onset at νa_crit = (2 ζ̄ n0 ω0²)⁻¹ (see
:func:`flagella_gym.physics.stability.critical_element_activity`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .motors import equilibrium_bound_fraction, motor_rates_array

__all__ = ["ElementResult", "simulate_element"]


@dataclass(frozen=True)
class ElementResult:
    """Time series of an isolated element; arrays of shape (n_times,)."""

    time: np.ndarray
    gamma: np.ndarray
    n_plus: np.ndarray
    n_minus: np.ndarray
    shear_rate: np.ndarray


def _shear_rate(gamma, n_plus, n_minus, nu_a, zeta):
    return (-gamma + nu_a * (n_minus - n_plus)) / (nu_a * zeta * (n_plus + n_minus))


def simulate_element(nu_a: float, eta: float, zeta: float, f_star: float = 2.0, *,
                     t_end: float = 100.0, dt: float = 0.01, gamma0: float = 1e-3,
                     rtol: float = 1e-8) -> ElementResult:
    """Integrate an isolated element from γ = ``gamma0``, n± = n0 to ``t_end`` (units of τ)."""
    if not nu_a > 0:
        raise ValueError(f"nu_a must be in (0, inf), got {nu_a!r}")
    n0 = equilibrium_bound_fraction(eta, f_star)

    def rhs(_t, u):
        g, npl, nmi = u
        v = _shear_rate(g, npl, nmi, nu_a, zeta)
        dp, dm = motor_rates_array(np.array(npl), np.array(nmi), np.array(v), eta, f_star,
                                   zeta, True)
        return [v, float(dp), float(dm)]

    t_eval = np.arange(0.0, t_end + 0.5 * dt, dt)
    sol = solve_ivp(rhs, (0.0, t_end), [gamma0, n0, n0], method="Radau", t_eval=t_eval,
                    rtol=rtol, atol=1e-12)
    if not sol.success:
        raise RuntimeError(f"isolated element integration failed: {sol.message}")
    g, npl, nmi = sol.y
    return ElementResult(sol.t, g, npl, nmi, _shear_rate(g, npl, nmi, nu_a, zeta))
