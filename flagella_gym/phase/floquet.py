"""Floquet multipliers of a decoupled limit cycle: how long the beat remembers a perturbation.

The monodromy matrix M = ∂y(T)/∂y(0) of the RD state y (3m: γ, n⁺, n⁻ per node) over one
period T of the cycle of normalised control u, by forward differences (one run per state
coordinate, tolerances far below the perturbation).  Its eigenvalues λ_j are the Floquet
multipliers: one is 1 (the phase direction), the others decay per period by |λ_j|, i.e. with
e-folding time T / ln(1/|λ_j|), while rotating by arg λ_j / 2π of a cycle per period.  These
set what a phase–amplitude (isostable) reduction has to carry: docs/phase-model.md.

Cost: 3m + 1 runs of one period.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..simulation.driver import Simulation
from ..simulation.limit_cycle import limit_cycle
from .sampling import refined_period
from .table_spec import TableSpec

__all__ = ["floquet_multipliers", "monodromy"]


def monodromy(spec: TableSpec, u: np.ndarray, *, eps: float = 1e-5,
              rtol: float = 1e-10, atol: float = 1e-12) -> tuple[np.ndarray, float]:
    """M (3m, 3m) of the decoupled cycle at normalised control u (3,) from its cached
    snapshot 0, and the period T (τ) it is taken over (the refined return time).

    ``eps``: perturbation of each state coordinate; ``rtol``/``atol``: the propagation's
    tolerances (γ and n± alike), which must sit well below ``eps``."""
    params = spec.point_params(*np.asarray(u, float))
    cycle = limit_cycle(spec.model, params, spec.options(), settle=spec.settle)
    snap = cycle.snapshots[0]
    period = refined_period(Simulation.restore(snap), cycle.period)
    options = spec.options().replace(rtol=rtol, atol_shape=atol, atol_motors=atol)

    def flow(y: np.ndarray) -> np.ndarray:
        sim = Simulation(spec.model, params, options,
                         snapshot=dataclasses.replace(snap, y=y, history=None))
        sim.set_params(params)            # consistent rates for the perturbed state
        sim.advance(sim.t + period)
        return sim.state[0]

    y0 = snap.y.copy()
    end = flow(y0)
    out = np.empty((y0.size, y0.size))
    for j in range(y0.size):
        y = y0.copy()
        y[j] += eps
        out[:, j] = (flow(y) - end) / eps
    return out, period


def floquet_multipliers(spec: TableSpec, u: np.ndarray, *, modes: int = 8,
                        **kw) -> dict[str, np.ndarray | float]:
    """The ``modes`` largest Floquet multipliers of the cycle at u (sorted by modulus):
    ``multipliers`` (complex), ``modulus``, ``rotation`` (arg λ / 2π, cycles per period),
    ``decay_time`` (T / ln(1/|λ|), τ; ~inf for the phase direction) and ``period`` (τ).
    ``kw`` goes to :func:`monodromy`."""
    m, period = monodromy(spec, u, **kw)
    lam = np.linalg.eigvals(m)
    lam = lam[np.argsort(-np.abs(lam))][:modes]
    modulus = np.abs(lam)
    with np.errstate(divide="ignore"):
        decay = np.where(modulus < 1.0, period / np.log(1.0 / modulus), np.inf)
    return {"multipliers": lam, "modulus": modulus, "rotation": np.angle(lam) / (2 * np.pi),
            "decay_time": decay, "period": period}
