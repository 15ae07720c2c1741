"""Linear stability formulas against the check values of MODEL.md and the paper."""

import math

import pytest

from flagella_gym.parameters import preset
from flagella_gym.physics import stability as st


def test_critical_activity_check_value():
    assert st.critical_activity(100.0, 0.14, 0.3) == pytest.approx(1275.0, rel=1e-3)


@pytest.mark.parametrize("name, epsilon", [("bull-sperm", 5.92), ("wild-type", 21.6),
                                           ("mbo2", 19.1)])
def test_paper_epsilons(name, epsilon):
    assert st.bifurcation_parameter(preset(name)) == pytest.approx(epsilon, abs=0.05)


def test_element_threshold_is_flagellum_threshold_without_bending():
    # μa_crit = (π² + 4μ)/(8 n0 ζ̄ ω0²); dropping π² leaves μ νa_crit.
    mu, eta, zeta = 100.0, 0.14, 0.3
    nu = st.critical_element_activity(eta, zeta)
    full = st.critical_activity(mu, eta, zeta)
    assert full - mu * nu == pytest.approx(math.pi ** 2 * nu / 4.0, rel=1e-12)


def test_onset_frequency_and_growth_limits():
    eta = 0.14
    assert st.growth_rate(0.0, eta) == 0.0
    assert st.frequency(0.0, eta) == pytest.approx(math.sqrt(st.omega0_squared(eta, 2.0)))
    assert st.frequency_per_tau(0.1, eta) == pytest.approx(6.05, abs=0.01)
    with pytest.raises(ValueError, match="does not apply"):
        st.frequency(5.92, 0.34)
