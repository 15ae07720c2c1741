"""Limit-cycle cache and rigid placement of swimmer states."""

import numpy as np
import pytest

import flagella_gym.simulation.limit_cycle as lc
from flagella_gym.simulation.limit_cycle import limit_cycle, place
from flagella_gym.parameters import SwimmerParams, preset
from flagella_gym.simulation import Simulation


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))
    return tmp_path


def test_limit_cycle_is_periodic_and_cached(cache, monkeypatch):
    computed = []
    compute = lc._compute

    def compute_once(*args):   # a second computation of the same cycle is an error
        if computed:
            raise AssertionError("limit cycle computed again instead of read from the cache")
        computed.append(args)
        return compute(*args)
    monkeypatch.setattr(lc, "_compute", compute_once)
    params = SwimmerParams(**preset("bull-sperm").as_dict())
    cycle = limit_cycle("decoupled", params, phases=8, settle=40.0)
    assert cycle.period == pytest.approx(3.39, rel=0.02)
    files = list(cache.glob("decoupled-*.npz"))
    assert len(files) == 1
    again = limit_cycle("decoupled", params, phases=8, settle=40.0)   # a hit: no computation
    assert len(computed) == 1
    for a, b in zip(cycle.snapshots, again.snapshots):
        np.testing.assert_array_equal(a.y, b.y)
    # another parameter set is another entry, not a stale hit
    with pytest.raises(AssertionError, match="computed again"):
        limit_cycle("decoupled", params.replace(mu_a=2100.0), phases=8, settle=40.0)
    # one period after the first phase the shape returns (limit cycle)
    sim = Simulation.restore(cycle.snapshots[0])
    sim.advance(cycle.snapshots[0].t + cycle.period)
    gamma = slice(0, None, 3)
    assert np.abs(sim.state[0][gamma] - cycle.snapshots[0].y[gamma]).max() < 0.05


def test_placing_a_chemoeh_state_is_a_rigid_motion():
    params = SwimmerParams(**preset("bull-sperm").as_dict())
    sim = Simulation("chemoeh", params)
    sim.advance(4.0)
    snap = sim.snapshot()
    moved = Simulation.restore(place(snap, 3.0, -2.0, sim.pose[2] + 0.7))
    start, start_moved = sim.pose, moved.pose
    sim.advance(6.0)
    moved.advance(6.0)
    f, g = sim.fields(), moved.fields()
    # To solver accuracy: the rotated system rounds differently, and at t = 6 the global
    # error of either integrator (rtol 1e-6) against an rtol-1e-9 run is ~2e-4 in γ.
    tol = 5e-4
    np.testing.assert_allclose(g["gamma"], f["gamma"], atol=tol)
    np.testing.assert_allclose(g["N"], f["N"], atol=tol)
    d, d_moved = sim.pose[:2] - start[:2], moved.pose[:2] - start_moved[:2]
    c, s = np.cos(0.7), np.sin(0.7)
    np.testing.assert_allclose(d_moved, [c * d[0] - s * d[1], s * d[0] + c * d[1]], atol=tol)
    assert moved.pose[2] - start_moved[2] == pytest.approx(sim.pose[2] - start[2], abs=tol)
