"""Assembling a phase table from its grid points' samples: phases aligned to the base cycle,
viscosity points combined with their references, isochron offsets calibrated.

Phase convention.  φ = ψ = 0 is snapshot 0 of the *base* control's cached cycle (actions 0;
o = 0 there), so the decoupled env's reset on snapshot k and a phase-model reset at φ = k/16
start from the same beat state.  Every other cycle's samples are shifted so that its
fundamental Fourier mode of γ(s, ψ) is in phase (least squares over s) with the base cycle's:
neighbouring cycles blend in phase and ψ is continuous in the control.  The isochron offset o(u)
(:mod:`.isochrons`) then makes φ the beat's *asymptotic* phase: a switch of the decoupled model
out of the base cycle to u lands, ``switch_time`` τ later, at ψ = φ_model + o(u).

Viscosity axis: a grid point (a, c, v ≠ 0) holds the table model's cycle at (a, c, 0) plus the
viscosity model's change from Sp_base to Sp(v) at (a, c): X(a, c, v) = X_model(a, c, 0) +
X_visc(a, c, v) − X_visc(a, c, 0) for the phase-aligned velocity and field series, T(a, c, v) =
T_model(a, c, 0)·T_visc(a, c, v) / T_visc(a, c, 0).  The slice v = 0 is the table model's alone
(bit for bit the table without a viscosity axis), the table is continuous across v = 0, and the
viscosity *effect* is the viscosity model's; the gap between the two models at Sp_base is carried
along the whole axis (docs/phase-model.md).
"""

from __future__ import annotations

import numpy as np

from . import field_codec
from .isochrons import isochron_offsets
from .table_spec import REFERENCE, TableSpec, grid_indices
from .table import PhaseTables

__all__ = ["assemble"]


def _shift(samples: np.ndarray, delta: float) -> np.ndarray:
    """Periodic samples (M, …) of f(φ') resampled as g(φ) = f(φ + delta) (exact for the
    band-limited interpolant; Nyquist term kept real)."""
    M = samples.shape[0]
    coef = np.fft.rfft(samples, axis=0)
    n = np.arange(coef.shape[0]).reshape((-1,) + (1,) * (samples.ndim - 1))
    rot = np.exp(2j * np.pi * n * delta)
    if M % 2 == 0:
        rot[-1] = np.cos(2 * np.pi * (M // 2) * delta)
    return np.fft.irfft(coef * rot, n=M, axis=0)


def assemble(spec: TableSpec, points: dict[tuple[int, int, int], dict]) -> PhaseTables:
    """Align every cycle's phase to the base cycle's (module docstring), combine the viscosity
    points with their references (X_model(a, c, 0) + X_visc(a, c, v) − X_visc(a, c, 0)) and
    stack them; ``points`` maps :func:`~.table_spec.build_indices` to
    :func:`~.sampling.build_point` outputs."""
    shape = (spec.n_activity, spec.n_asymmetry, spec.n_viscosity)
    base = (shape[0] // 2, shape[1] // 2, shape[2] // 2)
    ref = points[base]["mode"]
    M, m = spec.phases, spec.points
    names = ("velocity", "gamma", "n_plus", "n_minus")
    aligned, deltas = {}, {}
    for ix, p in points.items():
        # table g(φ) = f(φ' = φ + delta) has mode e^{2πi delta}·mode_f ∥ the base mode
        deltas[ix] = 0.0 if ix == base else -float(np.angle(np.vdot(ref, p["mode"]))) / (2 * np.pi)
        aligned[ix] = {k: _shift(p[k], deltas[ix]) for k in names}
    velocity = np.empty(shape + (M, 3))
    out = {k: np.empty(shape + (M, m), np.float32) for k in names[1:]}
    period = np.empty(shape)
    cycle_period = np.empty(shape)
    snap = np.empty(shape)
    v_axis = spec.axes()[2]
    for ix in grid_indices(spec):
        p, series = points[ix], aligned[ix]
        period[ix] = float(p["period"])
        cycle_period[ix] = float(p["cycle_period"])
        if spec.point_model(v_axis[ix[2]]) != spec.model:
            own, at_base = (ix[0], ix[1], base[2]), (ix[0], ix[1], REFERENCE)
            series = {k: aligned[own][k] + series[k] - aligned[at_base][k] for k in names}
            scale = float(points[own]["period"]) / float(points[at_base]["period"])
            period[ix] *= scale
            cycle_period[ix] *= scale   # keeps the spacing of this cycle's own snapshots
        velocity[ix] = series["velocity"]
        for k in out:
            out[k][ix] = series[k]
        snap[ix] = np.mod(-deltas[ix], 1.0)   # snapshot 0 is φ' = 0, i.e. φ = −delta
    out = {k: field_codec.quantise(v) for k, v in out.items()}   # what the file holds
    tables = PhaseTables(spec, velocity, out["gamma"], out["n_plus"], out["n_minus"], period,
                         snap, cycle_period)
    if spec.switch_time == 0:
        return tables
    # Isochron calibration: the mode-aligned phase is not the beat's asymptotic phase.  After
    # a switch base → u the beat settles at a phase offset from the model's (measured: up to
    # ~0.2 of a period at the activity bounds); o(u) is the mean offset of switches from
    # SWITCH_SNAPSHOTS, so that the model lands where the mechanics do.
    offsets = isochron_offsets(tables,
                               {ix: points[ix]["switch_gamma"] for ix in grid_indices(spec)},
                                {ix: points[ix].get("switch_start", np.zeros((0, m)))
                                 for ix in grid_indices(spec)})
    # The samples stay mode-aligned (neighbouring cycles blend in phase); the model looks
    # them up at ψ = φ + o(ũ), so a snapshot at table phase ψ_s has model phase ψ_s − o.
    snap = np.mod(snap - offsets, 1.0)
    return PhaseTables(spec, velocity, out["gamma"], out["n_plus"], out["n_minus"], period,
                       snap, cycle_period, offsets)
