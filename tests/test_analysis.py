"""Fourier-mode analysis on signals with known answers."""

import numpy as np
import pytest

from flagella_gym.analysis import fundamental_mode, r_squared, wave_direction

S = np.linspace(0, 1, 101)
T = np.arange(0, 60, 0.01)


def _wave(omega=2.0, q=2 * np.pi, amp=0.5, direction=+1):
    return amp * np.cos(omega * T[:, None] - direction * q * S[None, :]) + 0.1 * S


def test_frequency_amplitude_and_mean_are_recovered():
    fm = fundamental_mode(_wave(omega=2.3), T)
    assert fm.omega == pytest.approx(2.3, rel=1e-3)
    assert np.abs(fm.mode) == pytest.approx(np.full(S.size, 0.25), abs=5e-3)  # A/2
    assert fm.mean == pytest.approx(0.1 * S, abs=5e-3)


def test_wave_direction():
    assert wave_direction(fundamental_mode(_wave(direction=+1), T).mode) == "base_to_tip"
    assert wave_direction(fundamental_mode(_wave(direction=-1), T).mode) == "tip_to_base"
    standing = np.sin(np.pi * S / 2)[None, :] * np.cos(2.0 * T)[:, None]
    assert wave_direction(fundamental_mode(standing, T).mode) == "standing"


def test_r_squared_identical_phase_shifted_and_unrelated():
    mode = fundamental_mode(_wave(), T).mode
    assert r_squared(mode, mode) == pytest.approx(1.0, abs=1e-12)
    assert r_squared(mode, mode * np.exp(1.3j)) == pytest.approx(1.0, abs=1e-12)
    other = np.exp(-1j * 6 * np.pi * S) * (1 - S)
    assert r_squared(mode, other) < 0.3
    with pytest.raises(ValueError):
        r_squared(mode, mode[:10])
