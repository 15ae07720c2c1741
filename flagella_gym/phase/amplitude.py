"""The beat-amplitude coordinate of the phase model: velocity tables of amplitude-scaled cycles.

After an activity step the decoupled beat's amplitude settles within ~0.5 τ while its waveform
and frequency (the nearest cycle of the family) follow over several τ (docs/phase-model.md).
The model carries an amplitude ratio r per swimmer and takes the shape

    γ(s, t) = Γ̄(s; ũ) + r (Γ(s; ψ, ũ) − Γ̄(s; ũ))            (Γ̄: the cycle's mean over ψ)

(r = 1 on a cycle).  The rigid-body velocity is the decoupled balance A(γ) applied to
γ_t = r Γ_ψ ψ̇ + (Γ − Γ̄) ṙ + Σ_k (r ∂Γ/∂ũ_k + (1 − r) ∂Γ̄/∂ũ_k) ũ̇_k, so per (grid point,
phase) it needs three functions of r: V_r (the velocity per unit of T ψ̇), W_r (per unit ṙ)
and W_k (per unit ũ̇_k).  They are smooth in r; this module fits each by a quadratic in r − 1
over :data:`AMPLITUDES` from the table's own γ samples.  The r⁰ term of V_r is the table's
measured cycle velocity, so on a cycle the model is the table exactly.
"""

from __future__ import annotations

import numpy as np

from .tables import PhaseTables

__all__ = ["AMPLITUDES", "DEGREE", "amplitude_velocity_table", "beat_amplitude"]

#: amplitude ratios r the quadratic fit is made over (the ratio of beat amplitudes between
#: the activity bounds of the shipped table is 0.62–1.63)
AMPLITUDES = np.linspace(0.5, 1.8, 14)
#: degree of the fit in r − 1
DEGREE = 2
#: numbers per (grid point, phase) and power of (r − 1): V_r (3), W_r (3), W_k (3 × 3)
BLOCK = 15


def beat_amplitude(tables: PhaseTables) -> np.ndarray:
    """RMS over arclength and phase of γ − Γ̄ per grid point (na, nc, nv), rad."""
    g = tables.gamma.astype(np.float64)
    return np.sqrt(np.mean((g - g.mean(axis=3, keepdims=True)) ** 2, axis=(3, 4)))


def _phase_derivative(samples: np.ndarray) -> np.ndarray:
    """∂/∂ψ (per period) of periodic samples along axis 3 (band-limited, Nyquist term dropped)."""
    M = samples.shape[3]
    coef = np.fft.rfft(samples, axis=3)
    k = np.arange(coef.shape[3]).astype(float)
    k[-1] = 0.0 if M % 2 == 0 else k[-1]
    shape = [1] * samples.ndim
    shape[3] = -1
    return np.fft.irfft(coef * (2j * np.pi * k).reshape(shape), n=M, axis=3)


def amplitude_velocity_table(tables: PhaseTables) -> np.ndarray:
    """Coefficients (na, nc, nv, M, DEGREE + 1, BLOCK): power j of (r − 1) of [V_r (3),
    W_r (3), W_k (k = activity, asymmetry, viscosity; 3 each)], head-frame (U_x, U_y, Ω) in
    L/τ and rad/τ per unit of T ψ̇, of ṙ and of ũ̇_k.  W_k is 0 along a one-point axis."""
    from ..physics.decoupled import body_vector
    from .swimmer import _apply_body
    spec = tables.spec
    body = body_vector(spec.params)
    gamma = tables.gamma.astype(np.float64)
    shape, m = gamma.shape[:4], gamma.shape[-1]
    mean = np.broadcast_to(gamma.mean(axis=3, keepdims=True), gamma.shape)
    dev = gamma - mean
    dpsi = _phase_derivative(gamma) / tables.period[..., None, None]
    axes = spec.axes()
    dgrid = []
    for k in range(3):
        if gamma.shape[k] == 1:
            dgrid.append(None)
            continue
        step = axes[k][1] - axes[k][0]
        dgrid.append((np.gradient(gamma, step, axis=k), np.gradient(mean, step, axis=k)))
    R = AMPLITUDES.size
    samples = np.zeros((R,) + shape + (BLOCK,))
    flat = int(np.prod(shape))

    def balance(g, rate, out):
        _apply_body(np.ascontiguousarray(g.reshape(flat, m)),
                    np.ascontiguousarray(rate.reshape(flat, m)), body, out)

    for i, r in enumerate(AMPLITUDES):
        g = mean + r * dev
        buf = np.empty((flat, 3))
        balance(g, r * dpsi, buf)
        samples[i, ..., 0:3] = buf.reshape(shape + (3,))
        balance(g, dev, buf)
        samples[i, ..., 3:6] = buf.reshape(shape + (3,))
        for k in range(3):
            if dgrid[k] is None:
                continue
            balance(g, r * dgrid[k][0] + (1.0 - r) * dgrid[k][1], buf)
            samples[i, ..., 6 + 3 * k:9 + 3 * k] = buf.reshape(shape + (3,))
    # least squares in (r − 1); the V_r part without a constant (its r⁰ term is the table's)
    x = AMPLITUDES - 1.0
    full = np.vander(x, DEGREE + 1, increasing=True)                    # (R, D+1)
    coef = np.linalg.lstsq(full, samples.reshape(R, -1), rcond=None)[0]
    coef = coef.reshape((DEGREE + 1,) + shape + (BLOCK,))
    one = int(np.argmin(np.abs(AMPLITUDES - 1.0)))
    drift = np.linalg.lstsq(full[:, 1:], (samples[..., 0:3] - samples[one, ..., 0:3])
                            .reshape(R, -1), rcond=None)[0]
    coef[1:, ..., 0:3] = drift.reshape((DEGREE,) + shape + (3,))
    coef[0, ..., 0:3] = tables.velocity
    return np.moveaxis(coef, 0, 4)
