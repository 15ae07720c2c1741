"""Beat analysis: fundamental Fourier mode, fit quality R², frequency, amplitude, wave direction.

Convention (shared with the fit input format): a beat ψ(s, t) is written
ψ(s, t) = ψ̄(s) + mode(s) e^{iωt} + c.c. with ω > 0, so a pure cosine A cos ωt has mode A/2.
A wave travelling from base to tip has mode ∝ e^{−iqs}: its phase *decreases* along s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.fft import next_fast_len, rfft

__all__ = ["FundamentalMode", "fundamental_mode", "r_squared", "wave_direction",
           "tip_amplitude", "phase_drop"]


@dataclass(frozen=True)
class FundamentalMode:
    """The dominant temporal Fourier mode of a beat.

    Attributes:
        omega: angular frequency (rad per time unit of the input).
        mode: complex mode shape, shape (m,).
        mean: time-average ψ̄(s), shape (m,).
        power_ratio: power at the peak / total power of the (windowed) fluctuation spectrum.
    """

    omega: float
    mode: np.ndarray
    mean: np.ndarray
    power_ratio: float

    @property
    def frequency(self) -> float:
        """Beat frequency in cycles per time unit."""
        return self.omega / (2.0 * np.pi)

    @property
    def period(self) -> float:
        return 2.0 * np.pi / self.omega


def _project(signal: np.ndarray, time: np.ndarray, omega: float, window: np.ndarray) -> np.ndarray:
    """Windowed single-frequency transform: Σ w ψ e^{−iωt} / Σ w, shape (m,)."""
    phase = np.exp(-1j * omega * (time - time[0]))
    return (window * phase) @ signal / window.sum()


def fundamental_mode(signal: np.ndarray, time: np.ndarray, *, pad: int = 8) -> FundamentalMode:
    """Fundamental mode of ``signal`` (n_t, m) sampled at uniform ``time`` (n_t,).

    The frequency is the peak of the arclength-averaged power spectrum (Hann window,
    zero-padded at least ``pad``-fold), refined by parabolic interpolation of log-power; the
    mode is the windowed projection at that frequency.  Use > 20 periods for the paper's accuracy.
    """
    signal = np.asarray(signal, dtype=float)
    if signal.ndim != 2 or signal.shape[0] != time.shape[0] or signal.shape[0] < 8:
        raise ValueError(f"signal must be (n_t >= 8, m) matching time, got {signal.shape}")
    dt = float(np.mean(np.diff(time)))
    mean = signal.mean(axis=0)
    fluct = signal - mean
    window = np.hanning(time.shape[0])
    # A length with small prime factors: pad·n_t can hold a large prime (5001 = 3·1667), and
    # pocketfft then falls back to Bluestein's algorithm, ~30x slower.
    n_fft = next_fast_len(pad * time.shape[0], real=True)
    spectrum = rfft(fluct * window[:, None], n=n_fft, axis=0)
    power = (np.abs(spectrum) ** 2).mean(axis=1)
    power[0] = 0.0
    k = int(np.argmax(power))
    if 0 < k < power.shape[0] - 1 and np.all(power[k - 1:k + 2] > 0):
        a, b, c = np.log(power[k - 1:k + 2])
        denom = a - 2.0 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    else:
        shift = 0.0
    omega = 2.0 * np.pi * (k + shift) / (n_fft * dt)
    mode = _project(fluct, time, omega, window) if omega > 0 else np.zeros(signal.shape[1], complex)
    # mode of A cos(ωt) is A/2: the projection of e^{iωt} + c.c. picks the positive part only.
    total = power[1:].sum()
    ratio = float(power[max(k - pad, 1):k + pad + 1].sum() / total) if total > 0 else 0.0
    return FundamentalMode(float(omega), mode, mean, ratio)


def r_squared(reference: np.ndarray, candidate: np.ndarray) -> float:
    """R² = 1 − Σ|a − e^{iφ} b|² / Σ|a|² with the best phase φ (closed form).

    ``reference`` a and ``candidate`` b are complex modes of equal shape.  The optimum is
    e^{iφ} = b^H a / |b^H a|, which gives Σ|a|² + Σ|b|² − 2|b^H a| in the numerator.
    """
    a = np.asarray(reference, dtype=complex).ravel()
    b = np.asarray(candidate, dtype=complex).ravel()
    if a.shape != b.shape:
        raise ValueError(f"modes must have equal shapes, got {a.shape} and {b.shape}")
    norm_a = float(np.vdot(a, a).real)
    if norm_a == 0.0:
        raise ValueError("reference mode is identically zero")
    residual = norm_a + float(np.vdot(b, b).real) - 2.0 * abs(np.vdot(b, a))
    return 1.0 - max(residual, 0.0) / norm_a


def phase_drop(mode: np.ndarray, threshold: float = 0.1) -> float:
    """Phase lost from base to tip (rad), unwrapped over nodes where |mode| is significant.

    Positive for a base-to-tip wave.  Nodes with |mode| < threshold·max|mode| are skipped
    (the clamped base carries no phase information).
    """
    amp = np.abs(mode)
    keep = amp >= threshold * amp.max()
    if keep.sum() < 2:
        return 0.0
    phase = np.unwrap(np.angle(mode[keep]))
    return float(phase[0] - phase[-1])


def wave_direction(mode: np.ndarray, standing_below: float = np.pi / 4) -> str:
    """"base_to_tip", "tip_to_base" or "standing" from :func:`phase_drop`."""
    drop = phase_drop(mode)
    if abs(drop) < standing_below:
        return "standing"
    return "base_to_tip" if drop > 0 else "tip_to_base"


def tip_amplitude(signal: np.ndarray) -> float:
    """Half the peak-to-peak excursion of the last node of ``signal`` (n_t, m)."""
    tip = np.asarray(signal)[:, -1]
    return 0.5 * float(tip.max() - tip.min())
