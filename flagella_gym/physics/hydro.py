"""Resistive-force theory (RFT) and prolate-spheroid head drag (docs/model.md, "chemoEH model").

Flagellum: ξt = ξn/2, non-dimensionalised so that the normal drag per length is Sp⁴ u_n.
Head: a prolate spheroid with semi-axes ε (along the head axis) and εb, drag coefficients
c_T, c_N, c_Ω from the eccentricity e = √(1 − (εb/ε)²), scaled by the RFT log factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..parameters import SwimmerParams

__all__ = ["HeadDrag", "head_drag"]


@dataclass(frozen=True)
class HeadDrag:
    """Non-dimensional head resistances (force / velocity, torque / angular velocity)."""

    tangential: float  # Sp_T
    normal: float      # Sp_N
    rotational: float  # Sp_Ω


def spheroid_coefficients(major: float, minor: float) -> tuple[float, float, float]:
    """(c_T, c_N, c_Ω) of a prolate spheroid with semi-axes ``major`` > ``minor``."""
    e = math.sqrt(1.0 - (minor / major) ** 2)
    ell = math.log((1.0 + e) / (1.0 - e))
    c_t = 8.0 * e**3 / (3.0 * (-2.0 * e + (1.0 + e**2) * ell))
    c_n = 16.0 * e**3 / (3.0 * (2.0 * e + (3.0 * e**2 - 1.0) * ell))
    c_r = 4.0 * e**3 * (2.0 - e**2) / (3.0 * (1.0 - e**2) * (-2.0 * e + (1.0 + e**2) * ell))
    return c_t, c_n, c_r


def head_drag(params: SwimmerParams) -> HeadDrag:
    """Sp_T = 1.5 ε ln(1/εf) c_T Sp⁴, Sp_N likewise with c_N, Sp_Ω = 2 ε εb² ln(1/εf) c_Ω Sp⁴."""
    c_t, c_n, c_r = spheroid_coefficients(params.head_major, params.head_minor)
    log_factor = math.log(1.0 / params.flagellum_radius)
    sp4 = params.sp**4
    eps = params.head_major
    return HeadDrag(tangential=1.5 * eps * log_factor * c_t * sp4,
                    normal=1.5 * eps * log_factor * c_n * sp4,
                    rotational=2.0 * eps * params.head_minor**2 * log_factor * c_r * sp4)
