"""Linear stability of the quiescent state γ = 0, n± = n0 (docs/model.md, "Linear stability").

Time unit τ̄ = 1/(π0 + ε0 e^{f*}) is the motor time scale; τ/τ̄ = η + (1 − η) e^{f*} converts.
All rates and frequencies returned here are **per τ̄** unless the name says ``per_tau``.
The growth-rate and frequency formulas hold near onset (|ε| small).
"""

from __future__ import annotations

import math

from ..parameters import MotorParams
from .motors import equilibrium_bound_fraction

__all__ = ["tau_ratio", "omega0_squared", "zeta_bar", "critical_activity",
           "critical_element_activity", "bifurcation_parameter", "growth_rate",
           "frequency", "frequency_per_tau", "growth_rate_per_tau", "activity_for_epsilon"]


def tau_ratio(eta: float, f_star: float) -> float:
    """τ/τ̄ = η + (1 − η) e^{f*}."""
    return eta + (1.0 - eta) * math.exp(f_star)


def omega0_squared(eta: float, f_star: float) -> float:
    """ω0² = (1 − n0) f* − 1 (per τ̄²); positive is needed for any oscillation."""
    return (1.0 - equilibrium_bound_fraction(eta, f_star)) * f_star - 1.0


def zeta_bar(zeta: float, eta: float, f_star: float) -> float:
    """ζ̄ = ζ τ/τ̄, the motor drag in units of τ̄."""
    return zeta * tau_ratio(eta, f_star)


def _hopf_denominator(eta: float, zeta: float, f_star: float) -> float:
    w2 = omega0_squared(eta, f_star)
    if w2 <= 0.0:
        raise ValueError(f"no Hopf bifurcation: omega0^2 = (1 - n0) f_star - 1 = {w2:.4g} <= 0 "
                         f"(f_star must exceed 1/(1 - n0))")
    return 8.0 * equilibrium_bound_fraction(eta, f_star) * zeta_bar(zeta, eta, f_star) * w2


def critical_activity(mu: float, eta: float, zeta: float, f_star: float = 2.0) -> float:
    """μa_crit = (π² + 4μ) / (8 n0 ζ̄ ω0²): onset of the flagellar beat."""
    return (math.pi ** 2 + 4.0 * mu) / _hopf_denominator(eta, zeta, f_star)


def critical_element_activity(eta: float, zeta: float, f_star: float = 2.0) -> float:
    """νa_crit = (2 ζ̄ n0 ω0²)⁻¹: onset for an isolated shearing element (νa = μa/μ)."""
    return 4.0 / _hopf_denominator(eta, zeta, f_star)


def bifurcation_parameter(params: MotorParams) -> float:
    """ε = (μa − μa_crit)/μa_crit for ``params``."""
    crit = critical_activity(params.mu, params.eta, params.zeta, params.f_star)
    return (params.mu_a - crit) / crit


def activity_for_epsilon(epsilon: float, mu: float, eta: float, zeta: float,
                         f_star: float = 2.0) -> float:
    """μa that puts (μ, η, ζ, f*) at distance ε from onset."""
    return (1.0 + epsilon) * critical_activity(mu, eta, zeta, f_star)


def growth_rate(epsilon: float, eta: float, f_star: float = 2.0) -> float:
    """α = ε ω0² / (2(1 + ε)), per τ̄."""
    return epsilon * omega0_squared(eta, f_star) / (2.0 * (1.0 + epsilon))


def frequency(epsilon: float, eta: float, f_star: float = 2.0) -> float:
    """Angular frequency ω, per τ̄: ω² = ω0² (1 + ε − ω0² ε²/4) / (1 + ε)².

    Raises ValueError where ω² < 0 (far from onset the formula does not apply).
    """
    w02 = omega0_squared(eta, f_star)
    w2 = w02 * (1.0 + epsilon - 0.25 * w02 * epsilon ** 2) / (1.0 + epsilon) ** 2
    if w2 < 0.0:
        raise ValueError(f"omega^2 = {w2:.4g} < 0 at epsilon = {epsilon:.4g}: the near-onset "
                         "frequency formula does not apply this far from onset")
    return math.sqrt(w2)


def growth_rate_per_tau(epsilon: float, eta: float, f_star: float = 2.0) -> float:
    """α in units of 1/τ."""
    return growth_rate(epsilon, eta, f_star) * tau_ratio(eta, f_star)


def frequency_per_tau(epsilon: float, eta: float, f_star: float = 2.0) -> float:
    """ω in units of rad/τ."""
    return frequency(epsilon, eta, f_star) * tau_ratio(eta, f_star)
