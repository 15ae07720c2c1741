"""Linear stability formulas against docs/model.md's check values and independent linearisations:
eigenvalues of the element's ODE, of the RD model's leading mode, and of the package's own
discretised residual."""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq

from flagella_gym.parameters import MotorParams, preset
from flagella_gym.physics import rd_dae
from flagella_gym.physics import stability as st


def test_critical_activity_check_value():
    assert st.critical_activity(100.0, 0.14, 0.3) == pytest.approx(1275.0, rel=1e-3)


@pytest.mark.parametrize("name, epsilon", [("bull-sperm", 5.92), ("wild-type", 21.6),
                                           ("mbo2", 19.1)])
def test_paper_epsilons(name, epsilon):
    assert st.bifurcation_parameter(preset(name)) == pytest.approx(epsilon, abs=0.05)


# -- independent linearisations (written here from docs/model.md's equations, numerically) ----------

F_STAR = 2.0


def _n0(eta):
    return eta / (eta + (1.0 - eta) * math.exp(F_STAR))


def _jacobian(fun, x, step=1e-7):
    return np.column_stack([(fun(x + step * e) - fun(x - step * e)) / (2 * step)
                            for e in np.eye(len(x))])


def _element_eigenvalues(nu, eta, zeta):
    """Eigenvalues (per τ) of the isolated element's ODE, linearised at γ = 0, n± = n0:
    νa ζ n̄ γ_t = −γ + νa ñ, n±_t = η(1 − n±) − (1 − η) n± e^{f*(1 ± ζ γ_t)}."""
    def rhs(x):
        gamma, n_plus, n_minus = x
        gamma_t = (-gamma + nu * (n_minus - n_plus)) / (nu * zeta * (n_plus + n_minus))
        return np.array([gamma_t,
                         eta * (1 - n_plus) - (1 - eta) * n_plus * math.exp(F_STAR * (1 + zeta * gamma_t)),
                         eta * (1 - n_minus) - (1 - eta) * n_minus * math.exp(F_STAR * (1 - zeta * gamma_t))])
    n0 = _n0(eta)
    return np.linalg.eigvals(_jacobian(rhs, np.array([0.0, n0, n0])))


def _flagellum_mode_eigenvalues(mu_a, mu, eta, zeta, k=0):
    """Eigenvalues (per τ) of the RD model's mode γ ∝ sin((k + ½)πs) (γ(0) = 0, γ_s(1) = 0),
    linearised: 2 μa ζ n0 γ_t = −q γ + μa d, d_t = −κ d + 2 (1 − η) e^{f*} n0 f* ζ γ_t with
    d = δn⁻ − δn⁺, q = ((k + ½)π)² + μ, κ = η + (1 − η) e^{f*}."""
    n0, e = _n0(eta), math.exp(F_STAR)
    q = ((k + 0.5) * math.pi) ** 2 + mu
    a = 1.0 / (2.0 * mu_a * zeta * n0)
    b = 2.0 * (1.0 - eta) * e * n0 * F_STAR * zeta
    matrix = np.array([[-a * q, a * mu_a], [-b * a * q, -(eta + (1 - eta) * e) + b * a * mu_a]])
    return np.linalg.eigvals(matrix)


def _onset(eigenvalues, low, high):
    return brentq(lambda x: eigenvalues(x).real.max(), low, high, xtol=1e-12, rtol=1e-14)


ETA, ZETA = 0.14, 0.3


def test_element_threshold_against_its_linearised_ode():
    nu = _onset(lambda nu: _element_eigenvalues(nu, ETA, ZETA), 1.0, 100.0)
    assert st.critical_element_activity(ETA, ZETA) == pytest.approx(nu, rel=1e-7)
    # at onset the element oscillates at ω0 (per τ̄), i.e. ω0·τ/τ̄ per τ
    onset_frequency = np.abs(_element_eigenvalues(nu, ETA, ZETA).imag).max()
    assert st.frequency_per_tau(0.0, ETA) == pytest.approx(onset_frequency, rel=1e-7)


def test_flagellum_threshold_growth_and_frequency_against_the_linearised_mode():
    crit = _onset(lambda mu_a: _flagellum_mode_eigenvalues(mu_a, 100.0, ETA, ZETA), 100.0, 1e4)
    assert crit == pytest.approx(1275.0, rel=1e-3)                 # docs/model.md's check value
    assert st.critical_activity(100.0, ETA, ZETA) == pytest.approx(crit, rel=1e-9)
    for epsilon in (-0.1, 0.1, 0.3):
        lam = _flagellum_mode_eigenvalues((1 + epsilon) * crit, 100.0, ETA, ZETA)
        lead = lam[np.argmax(lam.real)]
        assert st.growth_rate_per_tau(epsilon, ETA) == pytest.approx(lead.real, rel=1e-7)
        assert st.frequency_per_tau(epsilon, ETA) == pytest.approx(abs(lead.imag), rel=1e-7)
    # the next mode (k = 1) needs more activity: the beat starts in the sin(πs/2) mode
    crit1 = _onset(lambda mu_a: _flagellum_mode_eigenvalues(mu_a, 100.0, ETA, ZETA, k=1),
                   100.0, 1e5)
    assert crit1 > 1.05 * crit
    with pytest.raises(ValueError, match="does not apply"):
        st.frequency(5.92, 0.34)


def test_discretised_rd_residual_has_the_continuum_threshold():
    """The package's RD residual (101 points), linearised by finite differences at the
    quiescent state: its generalised eigenvalues J_y v = −λ J_y' v cross zero at μa_crit."""
    m, mu = 101, 100.0
    n0 = _n0(ETA)
    y0 = np.zeros(rd_dae.NV * m)
    y0[1::rd_dae.NV] = n0
    y0[2::rd_dae.NV] = n0

    def eigenvalues(mu_a):
        p = rd_dae.pack_params(MotorParams(mu=mu, mu_a=mu_a, eta=ETA, zeta=ZETA), m)

        def residual(y, yp):
            r = np.zeros_like(y)
            rd_dae.residual(0.0, y, yp, r, p)
            return r
        jy = _jacobian(lambda y: residual(y, np.zeros_like(y)), y0)
        jyp = _jacobian(lambda yp: residual(y0, yp), np.zeros_like(y0))
        lam = scipy.linalg.eig(jy, -jyp, right=False)
        return lam[np.isfinite(lam)]
    crit = _onset(eigenvalues, 1000.0, 1600.0)
    assert crit == pytest.approx(st.critical_activity(mu, ETA, ZETA), rel=1e-4)
    lam = eigenvalues(crit)
    assert np.abs(lam.imag[np.argmax(lam.real)]) == pytest.approx(
        st.frequency_per_tau(0.0, ETA), rel=1e-4)
