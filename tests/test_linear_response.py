"""Linear response models (Sartori et al. 2016): solver limits, boundary conditions, round trips."""

import numpy as np
import pytest
from scipy.integrate import trapezoid
from scipy.optimize import brentq

from flagella_gym.fitting.linear_response import (
    amplitude_r_squared,
    boundary_matrix,
    characteristic_roots,
    fit_linear,
    linear_mode,
    mode_shape,
    omega_bar_from,
)
from flagella_gym.analysis.modes import wave_direction
from flagella_gym.analysis.waveforms import ModeData

S = np.linspace(0.0, 1.0, 101)


def test_without_activity_the_roots_are_those_of_the_passive_sperm_equation():
    # χ = β = 0: ψ'''' + iω̄ψ = 0, so k = (−iω̄)^{1/4} times the fourth roots of unity.
    for omega_bar in (3.0, 67.6, 900.0):
        k = characteristic_roots(0.0, 0.0, omega_bar)
        expected = (-1j * omega_bar) ** 0.25 * np.array([1, 1j, -1, -1j])
        assert np.allclose(np.sort_complex(k), np.sort_complex(expected), rtol=1e-10)


def test_without_activity_only_the_free_free_beam_modes_decay_with_q4():
    # χ = β = 0 and ψ ∝ e^{−σ t}: iω̄ = −σ.  The free-free angle problem ψ'''' = q⁴ψ,
    # ψ' = ψ'' = 0 at both ends, has solutions only where cos q cosh q = 1 (q = 4.730, 7.853):
    # the 4×4 block of the boundary matrix on the amplitudes is singular exactly at σ = q⁴.
    def smallest(sigma: float) -> float:
        sv = np.linalg.svd(boundary_matrix(0.0, 0.0, 1j * sigma)[1][:, :4], compute_uv=False)
        return sv[-1] / sv[0]

    for bracket in ((4.0, 5.0), (7.5, 8.2)):
        q = brentq(lambda x: np.cos(x) * np.cosh(x) - 1.0, *bracket)
        sigma = q ** 4
        assert smallest(sigma) < 1e-10
        assert smallest(0.9 * sigma) > 1e-4 and smallest(1.1 * sigma) > 1e-4
        k, m = boundary_matrix(0.0, 0.0, 1j * sigma)
        a = np.linalg.svd(m[:, :4])[2][-1].conj()
        psi = mode_shape(k, a, S)
        r = (np.sinh(q) - np.sin(q)) / (np.cosh(q) - np.cos(q))
        beam = np.cos(q * S) + np.cosh(q * S) + r * (np.sin(q * S) - np.sinh(q * S))
        assert amplitude_r_squared(beam, psi)[0] > 1 - 1e-9


@pytest.mark.parametrize("chi, beta, omega_bar", [(-20.0 - 3.0j, 0.0, 30.0),
                                                  (20.0, 10.0j, 30.0)])
def test_the_mode_satisfies_the_boundary_conditions(chi, beta, omega_bar):
    # Free ends, compliant base (docs/linear-models.md), checked on the returned mode with the
    # force f = χ(ψ − ψ(0) + Δb) + βψ' and a trapezoidal ∫f on a fine grid.
    mode = linear_mode(chi, beta, omega_bar, S)
    k, a, db = mode.roots, mode.coefficients, mode.delta_b
    s = np.linspace(0.0, 1.0, 20001)
    psi, d1, d2 = (mode_shape(k, a, s, n) for n in (0, 1, 2))
    d4, d3 = mode_shape(k, a, s, 4), mode_shape(k, a, s, 3)
    scale = np.abs(d2).max()
    assert np.abs(d4 - beta * d3 - chi * d2 + 1j * omega_bar * psi).max() < 1e-9 * np.abs(d4).max()
    f = chi * (psi - psi[0] + db) + beta * d1
    assert abs(d2[0] - f[0]) < 1e-9 * scale
    assert abs(d1[-1]) < 1e-9 * scale
    assert abs(d2[-1] - f[-1]) < 1e-9 * scale
    assert abs(d1[0] + trapezoid(f, s)) < 1e-6 * scale     # ψ'(0) = χb Δb = −∫ f
    assert np.isclose(mode.chi_b, d1[0] / db)


def test_omega_bar_of_the_article_wild_type():
    # ξn ω L⁴/κ with the article's constants: 0.0049 · 427 · 11.7⁴ / 580 = 67.6.
    assert omega_bar_from(427.0, 11.7) == pytest.approx(0.0049 * 427 * 11.7 ** 4 / 580)
    assert omega_bar_from(427.0, 11.7) == pytest.approx(67.6, abs=0.05)


def test_sliding_mode_is_fitted_back_and_its_chi_recovered():
    # mbo2-like ω̄ = 10.65 and the article's wild-type sliding χ (a²L²/κ-scaled: −12.5 − 1.13i),
    # where the base is passive; 1 % noise, unknown amplitude and phase.
    truth = -12.5 - 1.13j
    mode = linear_mode(truth, 0.0, 10.65, S)
    assert mode.chi_b.real > 0 and mode.chi_b.imag > 0
    rng = np.random.default_rng(3)
    noise = 0.01 * np.abs(mode.relative).max() * (rng.normal(size=S.size)
                                                  + 1j * rng.normal(size=S.size))
    data = ModeData(0.4 * np.exp(0.7j) * mode.relative + noise, S, float("nan"), 10.65)
    fit = fit_linear(data, "sliding")
    assert not fit.omega_bar_fitted and fit.omega_bar == 10.65
    assert fit.r2 > 0.99
    assert fit.r2 >= amplitude_r_squared(data.mode, mode.relative)[0] - 1e-9  # ≥ the truth's
    assert abs(fit.chi - truth) < 1.0
    assert fit.chi_b.real >= 0 and fit.chi_b.imag >= 0
    # the curvature closure cannot make this standing-like sliding mode better than sliding does
    assert fit_linear(data, "curvature").r2 <= fit.r2 + 1e-3


def test_curvature_mode_is_fitted_back_with_omega_bar_unknown():
    # (χ, β) = (20, 10i) at ω̄ = 30 has a passive base; the data carry no ω̄, so it is fitted.
    mode = linear_mode(20.0, 10.0j, 30.0, S)
    assert mode.chi_b.real > 0 and mode.chi_b.imag > 0
    data = ModeData(0.3 * mode.relative, S, float("nan"))
    fit = fit_linear(data, "curvature")
    assert fit.omega_bar_fitted
    assert fit.r2 > 0.99
    assert abs(fit.chi.real - 20.0) < 2.0 and abs(fit.beta.imag - 10.0) < 1.0


def test_bad_model_names_the_parameter():
    with pytest.raises(ValueError, match="model must be one of"):
        fit_linear(ModeData(np.ones(5, complex), np.linspace(0, 1, 5), 1.0), "normal")


def test_sign_convention_against_the_article_wild_type_fits():
    # ψ e^{+iωt}: the article's wild-type curvature-control fit (χ′ 19.8 nN µm⁻², β″ −6.5 nN;
    # dimensionless with a = 66 nm, L = 11.7 µm, κ = 580 pN µm²: χ = 20.4, β = −8.65i; ω̄ = 67.6)
    # must travel base to tip like the Chlamydomonas beat it fits (the conjugate, i.e. the
    # e^{−iωt} convention, travels tip to base); its sliding-control fit (−12.5 − 1.13i) gives
    # the standing-like mode that makes sliding control fit Chlamydomonas poorly.
    a, length, kappa = 0.066, 11.7, 580.0
    chi, beta = a ** 2 * length ** 2 * 19.8e3 / kappa, a * length * -6.5e3 / kappa * 1j
    assert chi == pytest.approx(20.4, abs=0.05) and beta.imag == pytest.approx(-8.65, abs=0.01)
    omega_bar = omega_bar_from(427.0, length)
    curvature = linear_mode(chi, beta, omega_bar, S).relative
    assert wave_direction(curvature) == "base_to_tip"
    assert wave_direction(curvature.conj()) == "tip_to_base"
    sliding = linear_mode(a ** 2 * length ** 2 * (-12.2e3 - 1.1e3j) / kappa, 0.0, omega_bar, S)
    assert wave_direction(sliding.relative) == "standing"
