"""One grid point of a phase table: a limit cycle sampled over one period
(:func:`build_point`), and the switches from the base cycle that calibrate its isochron.

The cached cycle's period is refined to the state's return time (:func:`refined_period`), the
cycle is sampled OVERSAMPLE× finer than stored and low-passed to the stored harmonics, and its
fundamental Fourier mode of γ is kept to align phases across cycles (:mod:`.assembly`).
"""

from __future__ import annotations

import numpy as np

from ..parameters import SwimmerParams
from ..simulation.driver import Simulation
from ..simulation.limit_cycle import limit_cycle
from .table_spec import OVERSAMPLE, TableSpec

__all__ = ["build_point", "refined_period", "SWITCH_SNAPSHOTS"]


def build_point(spec: TableSpec, a: float, c: float, v: float, *,
                model: str | None = None, switches: bool = True) -> dict[str, np.ndarray]:
    """Sample the limit cycle of ``model`` (default: ``spec.point_model(v)``) at normalised
    control (a, c, v) over one period.

    Returns arrays in the cycle's own phase (φ' = 0 at its cached snapshot 0): ``velocity``
    (M, 3), ``gamma``, ``n_plus``, ``n_minus`` (M, m), ``period`` (), ``mode`` (m,) complex
    fundamental Fourier mode of γ over φ' (used to align phases across cycles), and (with
    ``switches``) the isochron calibration's ``switch_gamma`` and ``switch_start`` (S, m).
    """
    model = model or spec.point_model(v)
    params = spec.point_params(a, c, v)
    cycle = limit_cycle(model, params, spec.options(), settle=spec.settle)
    period = refined_period(Simulation.restore(cycle.snapshots[0]), cycle.period)
    sim = Simulation.restore(cycle.snapshots[0])
    t0, m = sim.t, spec.points
    # Sample OVERSAMPLE× finer and keep harmonics below M/2: the 51-node beat carries a few %
    # at harmonic ~60 (the wave crossing the nodes) that M samples would alias onto harmonic 3.
    fine = spec.phases * OVERSAMPLE
    velocity = np.empty((fine, 3))
    fields = {k: np.empty((fine, m)) for k in ("gamma", "n_plus", "n_minus")}
    for j in range(fine):
        if j:
            sim.advance(t0 + j * period / fine)
        velocity[j] = sim.body.head_frame_velocity(sim.solver)
        f = sim.fields()
        for k in fields:
            fields[k][j] = f[k]
    out = {k: low_pass(x, spec.phases) for k, x in (("velocity", velocity), *fields.items())}
    phase = np.exp(-2j * np.pi * np.arange(spec.phases) / spec.phases)
    mode = phase @ out["gamma"] / spec.phases
    landed, start = (switch_responses(spec, params, model) if switches
                     else (np.zeros((0, m)), np.zeros((0, m))))
    return {**out, "period": np.array(period), "cycle_period": np.array(cycle.period),
            "mode": mode, "switch_gamma": landed, "switch_start": start}


#: base-cycle snapshots the isochron calibration switches from (half a period: the beat's
#: γ → −γ symmetry repeats the phase response every half period)
SWITCH_SNAPSHOTS = (0, 2, 4, 6)


def switch_responses(spec: TableSpec, params: SwimmerParams,
                      model: str) -> tuple[np.ndarray, np.ndarray]:
    """γ (S, m) ``switch_time`` τ after switching ``model``'s base-cycle snapshots
    SWITCH_SNAPSHOTS to ``params``, and γ (S, m) of those snapshots at the switch -- empty
    (0, m) for the table's own model, whose snapshot k is φ = k/16 by the phase convention
    (both empty without calibration)."""
    empty = np.zeros((0, spec.points))
    if spec.switch_time == 0:
        return empty, empty
    base = limit_cycle(model, spec.params, spec.options(), settle=spec.settle)
    out, start = [], []
    for k in SWITCH_SNAPSHOTS:
        sim = Simulation.restore(base.snapshots[k])
        start.append(sim.fields()["gamma"])
        sim.set_params(params)
        sim.advance(sim.t + spec.switch_time)
        out.append(sim.fields()["gamma"])
    return np.array(out), (empty if model == spec.model else np.array(start))


def refined_period(sim, estimate: float, window: float = 0.08, samples: int = 81) -> float:
    """The return time of ``sim``'s state (on its cycle) near ``estimate``, τ.

    The cached cycles' period comes from a spectral peak over a few periods (error ~1e-3);
    tabulating one period with it would leave a seam at φ = 1 and bias the mean velocity.
    Here: the minimum of |γ(t) − γ(t0)|² over t0 + estimate·(1 ± window), refined by a
    parabola through the three samples around it.
    """
    t0 = sim.t
    g0 = sim.fields()["gamma"]
    times = t0 + estimate * np.linspace(1 - window, 1 + window, samples)
    dist = np.empty(samples)
    for i, t in enumerate(times):
        sim.advance(t)
        dist[i] = np.sum((sim.fields()["gamma"] - g0) ** 2)
    i = int(np.clip(np.argmin(dist), 1, samples - 2))
    d0, d1, d2 = dist[i - 1:i + 2]
    h = times[1] - times[0]
    shift = 0.5 * h * (d0 - d2) / (d0 - 2 * d1 + d2) if d0 - 2 * d1 + d2 > 0 else 0.0
    return float(times[i] - t0 + shift)


def low_pass(samples: np.ndarray, phases: int) -> np.ndarray:
    """Periodic samples (F, …) → (phases, …) samples of their Fourier series truncated to
    harmonics < phases/2."""
    coef = np.fft.rfft(samples, axis=0) / samples.shape[0]
    keep = np.zeros((phases // 2 + 1,) + coef.shape[1:], complex)
    keep[:phases // 2] = coef[:phases // 2]
    return np.fft.irfft(keep * phases, n=phases, axis=0)
