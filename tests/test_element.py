"""The isolated shearing element oscillates on its own above νa_crit (paper Fig. 3a)."""

import numpy as np
import pytest

from flagella_gym.analysis import fundamental_mode
from flagella_gym.physics.element import simulate_element
from flagella_gym.physics.stability import critical_element_activity

ETA, ZETA = 0.14, 0.3


@pytest.mark.parametrize("factor, grows", [(0.9, False), (1.1, True)])
def test_hopf_threshold(factor, grows):
    nu = factor * critical_element_activity(ETA, ZETA)
    res = simulate_element(nu, ETA, ZETA, t_end=60.0, gamma0=1e-3)
    late = np.abs(res.gamma[res.time > 55]).max()
    assert (late > 1e-2) if grows else (late < 1e-5)


def test_motors_lead_shear_by_about_an_eighth_period():
    nu = 1.5 * critical_element_activity(ETA, ZETA)
    res = simulate_element(nu, ETA, ZETA, t_end=150.0)
    keep = res.time > 100
    t = res.time[keep]
    signals = np.stack([res.gamma[keep], res.n_minus[keep] - res.n_plus[keep]], axis=1)
    fm = fundamental_mode(signals, t)
    lag = np.angle(fm.mode[1] / fm.mode[0]) / (2 * np.pi)  # cycles by which ñ leads γ
    assert 0.05 < lag < 0.25
