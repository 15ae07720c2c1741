"""Measured fidelity of the phase model against the model it stands for.

Two kinds of cases, none of them table grid points or sequences the model was tuned on:

* constant controls at the centres of grid cells (the worst place for interpolation): mean
  swimming speed and turning rate over whole periods, and γ at the sensors (R² after aligning
  the phase) -- :func:`constant_case`;
* random piecewise-constant controls held ``hold`` τ for ``duration`` τ from the same start
  (cached snapshot k of the base cycle ↔ φ = k/16, same pose) -- :func:`sequence_case`: head
  position error at the end (relative to the start) over the path length (head positions at
  every control switch), and heading error.

Controls are normalised grid coordinates (a, c, v) ∈ [-1, 1]³ (the env's actions: activity,
asymmetry, viscosity) mapped through the table's spec.
"""

from __future__ import annotations

import numpy as np

from ..simulation.driver import Simulation
from ..simulation.limit_cycle import limit_cycle, place
from .swimmer import PhaseSwimmers, _freq_at
from .table import PhaseTables

__all__ = [
    "constant_case",
    "cycle_phase",
    "head_of",
    "mechanistic_path",
    "path_gap",
    "phase_path",
    "physical",
    "random_controls",
    "self_gap",
    "sequence_case",
]


def physical(tables: PhaseTables, u: np.ndarray) -> np.ndarray:
    """Normalised (…, 3) = (a, c, v) → physical (…, 3) = (μa, Sp, C)."""
    s = tables.spec
    u = np.asarray(u, float)
    return np.stack([s.params.mu_a * s.activity_span ** u[..., 0],
                     s.params.sp * s.viscosity_span ** u[..., 2],
                     s.max_curvature * u[..., 1]], axis=-1)


def head_of(pose: np.ndarray, eps: float) -> np.ndarray:
    """Head centre (…, 2) of base pose (…, 3) = (x0, y0, θ0): base − ε (cos θ0, sin θ0)."""
    return pose[..., :2] - eps * np.stack([np.cos(pose[..., 2]), np.sin(pose[..., 2])], -1)


def random_controls(seed: int, steps: int, axes: tuple[bool, bool, bool]) -> np.ndarray:
    """(steps, 3) normalised controls, uniform in [-1, 1] on the ``axes`` used, 0 elsewhere."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0, size=(steps, 3))
    return u * np.asarray(axes, float)


def _mechanistic(model: str, tables: PhaseTables, u: np.ndarray):
    """A Simulation of ``model`` at normalised control u, parameters only."""
    return tables.spec.point_params(u[0], u[1], u[2])


def constant_case(tables: PhaseTables, u: np.ndarray, *, model: str = "decoupled",
                  periods: int = 4, sensors: int = 8, swimmers_kw: dict | None = None) -> dict:
    """Phase model vs ``model`` on the limit cycle of constant normalised control u (3,).

    Returns speeds (L/τ), turning rates (rad/τ), their errors and γ R² at ``sensors``."""
    spec = tables.spec
    params = spec.point_params(*u)
    cycle = limit_cycle(model, params, spec.options(), settle=spec.settle)
    sim = Simulation.restore(cycle.snapshots[0])
    t0, T = sim.t, cycle.period
    idx = np.rint(np.linspace(0, spec.points - 1, sensors + 1)[1:]).astype(int)
    samples = 64
    ref_gamma = np.empty((samples, sensors))
    for j in range(samples):
        if j:
            sim.advance(t0 + j * T / samples)
        ref_gamma[j] = sim.fields()["gamma"][idx]
    sim.advance(t0 + periods * T)
    start, end = cycle.snapshots[0].pose, sim.pose
    ref = _rates(start, end, periods * T, spec.params.head_major)

    ps = PhaseSwimmers(tables, 1, **(swimmers_kw or {}))
    ctrl = physical(tables, np.asarray(u, float)[None, :])
    # the phase of the mechanistic cycle's snapshot 0: best match of its γ series
    phi0 = cycle_phase(tables, u, ref_gamma, idx)
    ps.reset(np.ones(1, bool), np.array([phi0]), start[None, :].copy(), ctrl)
    T_phase = 1.0 / _freq(ps, u)
    gam = np.empty((samples, sensors))
    for j in range(samples):
        gam[j] = ps.fields(idx)["gamma"][0]
        ps.step(ctrl, T_phase / samples)
    ps.step(ctrl, (periods - 1) * T_phase)
    got = _rates(start, ps.pose[0], periods * T_phase, spec.params.head_major)
    r2 = _aligned_r2(ref_gamma, gam)
    speed_err = abs(got["speed"] - ref["speed"]) / ref["speed"]
    return {"u": list(map(float, u)), "period": T, "period_phase": T_phase,
            "speed": ref["speed"], "speed_phase": got["speed"], "speed_rel_err": speed_err,
            "turn_rate": ref["turn_rate"], "turn_rate_phase": got["turn_rate"],
            "turn_rate_err": abs(got["turn_rate"] - ref["turn_rate"]),
            "turn_rate_rel_err": abs(got["turn_rate"] - ref["turn_rate"])
            / max(abs(ref["turn_rate"]), 1e-12), "gamma_r2": r2}


def cycle_phase(tables: PhaseTables, u, gamma: np.ndarray, index: np.ndarray,
                resolution: int = 1024) -> float:
    """Phase φ ∈ [0, 1) of the first of ``gamma`` (S, K): γ at nodes ``index`` sampled at S
    equal steps over one period of the cycle of normalised control u (3,); least squares
    over the whole series against the table's cycle at u."""
    S = gamma.shape[0]
    grid = np.arange(resolution) / resolution
    ps = PhaseSwimmers(tables, resolution)
    ps.effective[:] = np.asarray(u, float)
    errs = np.zeros(resolution)
    for j in range(S):
        ps.phase[:] = np.mod(grid + j / S, 1.0)
        errs += np.sum((ps.fields(index)["gamma"] - gamma[j]) ** 2, axis=1)
    return float(grid[int(np.argmin(errs))])


def _freq(ps: PhaseSwimmers, u) -> float:
    return float(_freq_at(ps._aux, np.asarray(u, float), ps._shape))


def _rates(start: np.ndarray, end: np.ndarray, duration: float, eps: float) -> dict:
    d = head_of(end, eps) - head_of(start, eps)
    return {"speed": float(np.hypot(*d)) / duration,
            "turn_rate": float(end[2] - start[2]) / duration}


def _aligned_r2(ref: np.ndarray, got: np.ndarray) -> float:
    """R² of ``got`` (M, K) against ``ref`` (M, K) at the best circular shift of ``got``."""
    ss_tot = float(np.sum((ref - ref.mean(axis=0)) ** 2))
    best = min(float(np.sum((ref - np.roll(got, k, axis=0)) ** 2)) for k in range(len(got)))
    return 1.0 - best / ss_tot


def sequence_case(tables: PhaseTables, controls: np.ndarray, *, hold: float = 2.0,
                  snapshot: int = 0, heading: float = 0.0, model: str = "decoupled",
                  reference: dict | None = None, swimmers_kw: dict | None = None) -> dict:
    """Phase model vs ``model`` under piecewise-constant normalised ``controls`` (S, 3) held
    ``hold`` τ each, both from the base cycle's cached snapshot ``snapshot`` placed at the
    origin with head angle ``heading``.  ``reference``: a previous result's ``ref`` entry
    (reuse the mechanistic run).  Errors are at the end, relative to the start."""
    eps = tables.spec.params.head_major
    ref = reference or mechanistic_path(tables, controls, hold=hold, snapshot=snapshot,
                                        heading=heading, model=model)
    phase = phase_path(tables, controls, hold=hold, snapshot=snapshot, heading=heading,
                       swimmers_kw=swimmers_kw)
    heads = ref["heads"]
    path = float(np.sum(np.hypot(*np.diff(heads, axis=0).T)))
    err = float(np.hypot(*(phase["heads"][-1] - heads[-1])))
    return {"path_length": path, "displacement": float(np.hypot(*(heads[-1] - heads[0]))),
            "position_err": err, "path_rel_err": err / path,
            "heading_err": abs(float(phase["poses"][-1, 2] - ref["poses"][-1, 2])),
            "ref": ref, "phase": phase, "eps": eps}


def mechanistic_path(tables: PhaseTables, controls: np.ndarray, *, hold: float = 2.0,
                     snapshot: int = 0, heading: float = 0.0, model: str = "decoupled",
                     delay: float = 0.0) -> dict:
    """Poses (S+1, 3) and heads (S+1, 2) of ``model`` at every switch (see sequence_case).

    ``delay``: start that fraction of the base period later on the base cycle (same pose and
    controls) -- against the undelayed run, the reference's own predictability
    (:func:`self_gap`)."""
    spec = tables.spec
    cycle = limit_cycle(model, spec.params, spec.options(), settle=spec.settle)
    start = cycle.snapshots[snapshot]
    if delay:
        later = Simulation.restore(start)
        later.advance(later.t + delay * cycle.period)
        start = later.snapshot()
    sim = Simulation.restore(place(start, 0.0, 0.0, heading))
    t0 = sim.t
    poses = [sim.pose]
    current = np.zeros(3)
    for k, u in enumerate(np.asarray(controls, float)):
        if not np.array_equal(u, current):
            sim.set_params(spec.point_params(*u))
            current = u
        sim.advance(t0 + (k + 1) * hold)
        poses.append(sim.pose)
    poses = np.array(poses)
    return {"poses": poses, "heads": head_of(poses, spec.params.head_major)}


def path_gap(path: dict, reference: dict) -> tuple[float, float]:
    """End-position error of ``path`` against ``reference`` over the reference's path length
    (head positions at every switch), and the end heading error (rad)."""
    heads = reference["heads"]
    length = float(np.sum(np.hypot(*np.diff(heads, axis=0).T)))
    return (float(np.hypot(*(path["heads"][-1] - heads[-1]))) / length,
            abs(float(path["poses"][-1, 2] - reference["poses"][-1, 2])))


def self_gap(tables: PhaseTables, controls: np.ndarray, reference: dict, *, delay: float,
             hold: float = 2.0, snapshot: int = 0, heading: float = 0.0,
             model: str = "decoupled") -> tuple[float, float]:
    """:func:`path_gap` of ``model`` started ``delay`` of a period later against its own
    undelayed ``reference`` run (a :func:`mechanistic_path` result): how far a phase error of
    ``delay`` carries under these controls, i.e. what worst case any reduced model can hope
    for (docs/phase-model.md; the figures: docs/benchmarks.md)."""
    late = mechanistic_path(tables, controls, hold=hold, snapshot=snapshot, heading=heading,
                            model=model, delay=delay)
    return path_gap(late, reference)


def phase_path(tables: PhaseTables, controls: np.ndarray, *, hold: float = 2.0,
               snapshot: int = 0, heading: float = 0.0, swimmers_kw: dict | None = None,
               snapshots: int = 16) -> dict:
    """The phase model's poses and heads at every switch (see sequence_case)."""
    ps = PhaseSwimmers(tables, 1, **(swimmers_kw or {}))
    ps.reset(np.ones(1, bool), np.array([snapshot / snapshots]),
             np.array([[0.0, 0.0, heading]]))
    poses = [ps.pose[0].copy()]
    for u in np.asarray(controls, float):
        ps.step(physical(tables, u[None, :]), hold)
        poses.append(ps.pose[0].copy())
    poses = np.array(poses)
    return {"poses": poses, "heads": head_of(poses, tables.spec.params.head_major)}
