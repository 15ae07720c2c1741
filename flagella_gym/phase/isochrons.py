"""Isochron calibration of a phase table: the offset o(u) that makes the table's phase the
beat's asymptotic phase after a switch.

The mode-aligned phase of :mod:`.assembly` is not where the mechanics land: after a switch
base → u the beat settles at a phase offset from the model's (up to ~0.2 of a period at the
activity bounds).  o(u) is the circular mean, over switches from SWITCH_SNAPSHOTS of the base
cycle, of the projected phase of the landed γ on cycle u minus the phase model's own phase after
the same switch.
"""

from __future__ import annotations

import numpy as np

from .fidelity_cases import physical
from .sampling import SWITCH_SNAPSHOTS
from .table_spec import grid_indices
from .swimmer import PhaseSwimmers
from .table import PhaseTables

__all__ = ["isochron_offsets"]


def _cycle_gamma(tables: PhaseTables, u: np.ndarray, resolution: int) -> np.ndarray:
    """γ (resolution, m) of the table's cycle at normalised control u (3,) at phases
    k / resolution."""
    shapes = PhaseSwimmers(tables, resolution)
    shapes.effective[:] = u
    shapes.phase[:] = np.arange(resolution) / resolution
    return shapes.fields(np.arange(tables.spec.points))["gamma"]


def _project(cycle: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Phases (S,) of the states γ (S, m) on a cycle sampled as ``cycle`` (R, m)."""
    grid = np.arange(cycle.shape[0]) / cycle.shape[0]
    return np.array([_refine_min(grid, np.sum((cycle - g) ** 2, axis=1)) for g in gamma])


def isochron_offsets(tables: PhaseTables, landed: dict, starts: dict) -> np.ndarray:
    """o(u) (na, nc, nv): circular mean of (projected phase of the landed γ on cycle u) −
    (the phase model's phase after the same switch); 0 at the base point.  The model starts
    at φ = k/16 for switches of the table's model (snapshot k, the phase convention) and at the
    projected phase of the base snapshots γ ``starts[ix]`` (S, m) where they are given (the
    viscosity model's own base cycle)."""
    spec = tables.spec
    S = len(SWITCH_SNAPSHOTS)
    offsets = np.zeros(tables.period.shape)
    resolution = 1024
    base_cycle = _cycle_gamma(tables, np.zeros(3), resolution)
    for ix in grid_indices(spec):
        if ix == tables.base_index():
            continue
        u = np.array([ax[i] for ax, i in zip(spec.axes(), ix)])
        start = (_project(base_cycle, starts[ix]) if len(starts[ix])
                 else np.array(SWITCH_SNAPSHOTS) / 16.0)
        model = PhaseSwimmers(tables, S, shape_velocity=0.0)
        model.reset(np.ones(S, bool), start, np.zeros((S, 3)))
        model.step(physical(tables, np.tile(u, (S, 1))), spec.switch_time)
        diff = _project(_cycle_gamma(tables, u, resolution), landed[ix]) - model.phase
        offsets[ix] = np.angle(np.mean(np.exp(2j * np.pi * diff))) / (2 * np.pi)
    return offsets


def _refine_min(grid: np.ndarray, dist: np.ndarray) -> float:
    """Periodic argmin of dist over the uniform grid, refined by a parabola."""
    i = int(np.argmin(dist))
    d0, d1, d2 = dist[i - 1], dist[i], dist[(i + 1) % dist.size]
    h = grid[1] - grid[0]
    curv = d0 - 2 * d1 + d2
    return float(grid[i] + (0.5 * h * (d0 - d2) / curv if curv > 0 else 0.0))
