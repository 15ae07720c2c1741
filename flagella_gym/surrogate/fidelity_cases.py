"""Measured fidelity of the surrogate against the decoupled model, on cases it was not trained
on: the cases of :mod:`flagella_gym.phase.fidelity_cases` (constant controls at grid-cell
centres; random 2 τ controls over 100 τ from the base cycle's snapshot k), played by the
surrogate.

Controls are normalised (a, c, v) ∈ [-1, 1]³ (the env's actions); v is ignored (the decoupled
beat does not depend on Sp).
"""

from __future__ import annotations

import numpy as np

from ..phase.fidelity_cases import head_of
from ..simulation.driver import Simulation
from ..simulation.limit_cycle import limit_cycle
from .swimmers import SurrogateSwimmers
from .weights import SurrogateWeights

__all__ = ["physical", "surrogate_paths", "constant_case", "encode"]


def physical(weights: SurrogateWeights, u: np.ndarray) -> np.ndarray:
    """Normalised (…, ≥2) = (a, c, …) → physical (…, 3) = (μa, Sp, C)."""
    s = weights.spec
    u = np.asarray(u, float)
    return np.stack([s.params.mu_a * s.activity_span ** u[..., 0],
                     np.full(u.shape[:-1], s.params.sp), s.max_curvature * u[..., 1]], axis=-1)


def encode(weights: SurrogateWeights, y: np.ndarray) -> np.ndarray:
    """Latent z (…, d) of RD states y (…, n)."""
    return ((np.asarray(y, float) - weights.mean) / weights.scale) @ weights.basis.T


def surrogate_paths(weights: SurrogateWeights, controls: np.ndarray, hold: float,
                    snapshots: np.ndarray, headings: np.ndarray) -> list[dict]:
    """Poses (S+1, 3) and heads (S+1, 2) at every switch of each of B sequences: controls
    (B, S, ≥2) normalised, each held ``hold`` τ, from the base cycle's cached snapshots (B,)
    placed at the origin with head angles (B,) -- all B swimmers as one array."""
    controls = np.asarray(controls, float)
    b, steps = controls.shape[:2]
    swimmers = SurrogateSwimmers(weights, b)
    pose = np.zeros((b, 3))
    pose[:, 2] = headings
    swimmers.reset(np.ones(b, bool), np.asarray(snapshots, np.int64), pose)
    poses = [swimmers.pose.copy()]
    for k in range(steps):
        swimmers.step(physical(weights, controls[:, k]), hold)
        poses.append(swimmers.pose.copy())
    poses = np.stack(poses, axis=1)
    eps = weights.spec.params.head_major
    return [{"poses": p, "heads": head_of(p, eps)} for p in poses]


def constant_case(weights: SurrogateWeights, u: np.ndarray, periods: int = 8,
                  sensors: int = 8) -> dict:
    """Surrogate vs decoupled on the limit cycle of constant normalised control u, both from
    the decoupled cycle's snapshot 0, poses sampled every map step for ``periods`` periods.
    Mean speed (L/τ) and turning rate (rad/τ): the change of the head position and angle
    averaged over the first and over the last period (the beat's wobble, ±0.3 rad, averages
    out; an end-point difference would measure the wobble's phase), over the time between;
    γ at ``sensors`` nodes over the last period: R² of the surrogate's against the model's
    at the best circular shift (``gamma_r2``, as the phase bench measures it) and without one
    (``gamma_r2_unaligned``: with the phase the surrogate lost over the periods)."""
    spec = weights.spec
    params = spec.point_params(u[0], u[1])
    cycle = limit_cycle("decoupled", params, spec.options())
    start = cycle.snapshots[0]
    step = spec.step
    n, last = round(periods * cycle.period / step), round(cycle.period / step)
    idx = np.rint(np.linspace(0, spec.points - 1, sensors + 1)[1:]).astype(int)
    sim = Simulation.restore(start)
    t0 = sim.t
    swimmers = SurrogateSwimmers(weights, 1)
    swimmers.z[0] = encode(weights, start.y)
    swimmers.pose[0] = start.pose
    control = physical(weights, np.asarray(u, float)[None, :2])
    poses, poses_s = [start.pose.copy()], [start.pose.copy()]
    ref, got = np.empty((last, sensors)), np.empty((last, sensors))
    for j in range(1, n + 1):
        sim.advance(t0 + j * step)
        swimmers.step(control, step)
        poses.append(sim.pose)
        poses_s.append(swimmers.pose[0].copy())
        if j > n - last:
            ref[j - (n - last) - 1] = sim.fields()["gamma"][idx]
            got[j - (n - last) - 1] = swimmers.fields(idx)["gamma"][0]
    eps = spec.params.head_major
    between = (n + 1 - last) * step   # from the first window's mean time to the last's

    def rates(p: list[np.ndarray]) -> tuple[float, float]:
        p = np.array(p)
        head = head_of(p, eps)
        first, final = slice(0, last), slice(n + 1 - last, n + 1)
        d = head[final].mean(axis=0) - head[first].mean(axis=0)
        return (float(np.hypot(*d)) / between,
                float(p[final, 2].mean() - p[first, 2].mean()) / between)

    (speed, turn), (speed_s, turn_s) = rates(poses), rates(poses_s)
    ss = float(np.sum((ref - ref.mean(axis=0)) ** 2))
    r2 = 1.0 - float(np.sum((got - ref) ** 2)) / ss
    # aligned as the phase bench aligns (best circular shift of the last period's samples):
    # the shape's fidelity apart from the phase drift r2 also carries
    aligned = 1.0 - min(float(np.sum((np.roll(got, k, axis=0) - ref) ** 2))
                        for k in range(last)) / ss
    return {"u": list(map(float, u)), "period": cycle.period, "speed": speed,
            "speed_phase": speed_s, "speed_rel_err": abs(speed_s - speed) / speed,
            "turn_rate": turn, "turn_rate_phase": turn_s, "turn_rate_err": abs(turn_s - turn),
            "turn_rate_rel_err": abs(turn_s - turn) / max(abs(turn), 1e-12), "gamma_r2": aligned,
            "gamma_r2_unaligned": r2}
