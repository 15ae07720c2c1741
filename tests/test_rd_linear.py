"""RD model near γ = 0: decay without sliding feedback, and the Hopf bifurcation."""

import numpy as np
import pytest

from flagella_gym.analysis import r_squared, summarize
from flagella_gym.analysis.summary import mode_of
from flagella_gym.parameters import MotorParams, preset
from flagella_gym.physics import rd_dae
from flagella_gym.physics.motors import equilibrium_bound_fraction
from flagella_gym.physics.stability import (
    activity_for_epsilon,
    frequency_per_tau,
    growth_rate_per_tau,
)
from flagella_gym.simulation import SolverOptions, simulate_rd

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("rd-linear")

MU, ETA, ZETA = 100.0, 0.14, 0.3


@pytest.mark.parametrize("k", [0, 1, 2])
def test_no_feedback_modes_decay_at_the_diffusion_rate(k):
    params = preset("bull-sperm", feedback=False)
    m = 101
    s = np.linspace(0.0, 1.0, m)
    shape = np.sin((k + 0.5) * np.pi * s)
    n0 = np.full(m, equilibrium_bound_fraction(params.eta, params.f_star))
    y0, yp0 = rd_dae.pack_state(1e-2 * shape, n0, n0.copy(), params)
    ds = simulate_rd(params, 2.0, initial=(y0, yp0), save_every=0.05)
    amplitude = ds["gamma"].values @ shape / (shape @ shape)
    measured = -np.polyfit(ds["time"].values, np.log(amplitude), 1)[0]
    expected = (params.mu + ((k + 0.5) * np.pi) ** 2) / (2 * params.mu_a * params.zeta * n0[0])
    assert measured == pytest.approx(expected, rel=0.01)


def _near_onset(epsilon: float, t_end: float, options: SolverOptions = SolverOptions()):
    mu_a = activity_for_epsilon(epsilon, MU, ETA, ZETA)
    return simulate_rd(MotorParams(mu=MU, mu_a=mu_a, eta=ETA, zeta=ZETA), t_end,
                       options=options)


def test_below_onset_perturbations_decay_at_the_linear_rate():
    # Amplitudes fall to 1e-6: tolerances well below that, so noise does not set the floor.
    ds = _near_onset(-0.1, 20.0, SolverOptions(rtol=1e-8, atol_shape=1e-12, atol_motors=1e-12))
    t = ds["time"].values
    amp = np.abs(ds["gamma"].values).max(axis=1)
    window = (t >= 3) & (t <= 15)
    rate = np.polyfit(t[window], np.log(amp[window]), 1)[0]
    assert amp[-1] < 1e-2 * amp[0]
    assert rate == pytest.approx(growth_rate_per_tau(-0.1, ETA), rel=0.1)


@pytest.fixture(scope="module")
def above_onset():
    return _near_onset(0.1, 80.0)


def test_above_onset_perturbations_grow_at_the_linear_rate(above_onset):
    t = above_onset["time"].values
    amp = np.abs(above_onset["gamma"].values).max(axis=1)
    early = (t >= 5) & (t <= 15)  # after the Gaussian's decaying modes, before saturation
    rate = np.polyfit(t[early], np.log(amp[early]), 1)[0]
    assert amp[-1] > 100 * amp[0]
    assert rate == pytest.approx(growth_rate_per_tau(0.1, ETA), rel=0.1)


def test_near_onset_frequency_and_standing_shape(above_onset):
    fm = mode_of(above_onset)
    assert fm.omega == pytest.approx(frequency_per_tau(0.1, ETA), rel=0.05)
    s = above_onset["s"].values
    magnitude = np.abs(fm.mode) / np.abs(fm.mode).max()
    assert r_squared(np.sin(np.pi * s / 2), magnitude) > 0.95
    assert summarize(above_onset)["wave_direction"] == "standing"


def test_far_from_onset_the_wave_travels_base_to_tip():
    ds = simulate_rd(preset("notebook"), 30.0)  # ε ≈ 0.96
    summary = summarize(ds)
    assert summary["wave_direction"] == "base_to_tip"
    assert summary["phase_drop"] > np.pi / 2
