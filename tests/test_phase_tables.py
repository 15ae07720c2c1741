"""Phase-model tables: the phase convention, the builder (Dask, resumable), stale-table
detection and input validation."""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest

from flagella_gym.phase import (
    DEFAULT_TABLE,
    FORMAT,
    StaleTableError,
    TableSpec,
    build_tables,
    default_spec,
    default_tables,
    field_codec,
    load_tables,
)
from flagella_gym.phase.swimmer import PhaseSwimmers
from flagella_gym.simulation import Simulation
from flagella_gym.simulation.limit_cycle import limit_cycle

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("phase-tables")


def test_phase_k_over_16_is_the_base_cycles_snapshot_k(small_tables):
    # The decoupled env resets on snapshot k of the base cycle; φ = k/16 must be that state.
    spec = small_tables.spec
    cycle = limit_cycle("decoupled", spec.params, spec.options(), settle=spec.settle)
    ps = PhaseSwimmers(small_tables, 16)
    ps.reset(np.ones(16, bool), np.arange(16) / 16, np.zeros((16, 3)))
    got = ps.fields(np.arange(spec.points))["gamma"]
    for k, snap in enumerate(cycle.snapshots):
        gamma = Simulation.restore(snap).fields()["gamma"]
        amplitude = np.ptp(gamma)
        assert np.max(np.abs(got[k] - gamma)) < 0.02 * amplitude, k
    # the snapshots are spaced by the cached cycle's period estimate (~1e-4 off the refined one)
    assert np.allclose(small_tables.snapshot_phases(small_tables.base_index()),
                       np.arange(16) / 16, rtol=0, atol=1e-3)


def test_phases_aligned_across_cycles(small_tables):
    # Every cycle's fundamental mode of γ is in phase with the base cycle's (least squares);
    # the isochron offset is applied at lookup (ψ = φ + o), not to the samples.
    g = small_tables.gamma.astype(float)
    M = g.shape[3]
    modes = np.einsum("abvjm,j->abvm", g, np.exp(-2j * np.pi * np.arange(M) / M))
    base = modes[small_tables.base_index()]
    for ix in np.ndindex(*modes.shape[:3]):
        assert abs(np.angle(np.vdot(base, modes[ix]))) < 1e-5, ix


def test_save_load_roundtrip_and_stale_tables_are_refused(small_tables, tmp_path):
    path = tmp_path / "t.npz"
    small_tables.save(path)
    back = load_tables(path, small_tables.spec)
    assert back.key == small_tables.key
    assert np.array_equal(back.velocity, small_tables.velocity)
    assert np.array_equal(back.gamma, small_tables.gamma)
    # another spec (parameters, solver option, grid) than asked for
    for change in (dict(points=41), dict(rtol=1e-7), dict(n_asymmetry=5),
                   dict(params=small_tables.spec.params.replace(mu_a=2100.0))):
        other = dataclasses.replace(small_tables.spec, **change)
        with pytest.raises(StaleTableError, match="phase-tables"):
            load_tables(path, other)
    # a header edited so that it no longer matches its own key
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(str(arrays["header"]))
    header["spec"]["max_curvature"] = 0.5
    arrays["header"] = np.array(json.dumps(header))
    np.savez(tmp_path / "edited.npz", **arrays)
    with pytest.raises(StaleTableError, match="does not match"):
        load_tables(tmp_path / "edited.npz")
    # another format version
    header = json.loads(str(np.load(path)["header"]))
    header["format"] = FORMAT + 1
    arrays["header"] = np.array(json.dumps(header))
    np.savez(tmp_path / "old.npz", **arrays)
    with pytest.raises(StaleTableError, match="format"):
        load_tables(tmp_path / "old.npz")


def test_stored_fields_are_16_bit_levels_read_back_exactly(small_tables, tmp_path):
    # Rounding: each grid point's samples sit on 2^16 - 1 equal steps between their own min and
    # max, so a value is within half a step of its float32 build value.  Checked against an
    # independent rounding of a random field, then the table's own file: bytes -> same numbers.
    rng = np.random.default_rng(3)
    raw = (rng.normal(size=(2, 3, 1, 8, 5)) * rng.uniform(0.01, 10, (2, 3, 1, 1, 1))
           ).astype(np.float32)
    q = field_codec.quantise(raw)
    span = raw.max(axis=(3, 4), keepdims=True) - raw.min(axis=(3, 4), keepdims=True)
    assert np.all(np.abs(q - raw.astype(float)) <= 0.5 * span / 65535 * (1 + 1e-3) + 1e-7 * span)
    levels = (q - raw.min(axis=(3, 4), keepdims=True)) / (span / 65535)
    assert np.allclose(levels, np.rint(levels), atol=1e-2)
    assert len(np.unique(np.rint(levels))) > 40   # levels used, not collapsed
    assert np.array_equal(field_codec.decode(field_codec.encode(q)), q)
    with pytest.raises(ValueError, match="levels"):
        field_codec.encode(raw)                    # saving must never change a table
    small_tables.save(tmp_path / "t.npz")
    back = load_tables(tmp_path / "t.npz")
    for name in ("gamma", "n_plus", "n_minus"):
        assert np.array_equal(getattr(back, name), getattr(small_tables, name)), name
    with np.load(DEFAULT_TABLE) as data:   # the shipped table is stored this way too
        assert data["header"] and "gamma.levels" in data.files and "gamma" not in data.files


def test_no_table_for_a_spec_says_what_to_run(monkeypatch, tmp_path):
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))
    with pytest.raises(StaleTableError, match="flagella-gym phase-tables"):
        default_tables(TableSpec(points=31, activity_span=1.7))


def test_shipped_table_matches_its_spec():
    if not DEFAULT_TABLE.exists():
        pytest.skip("no shipped table in this checkout")
    tables = load_tables(DEFAULT_TABLE, default_spec())
    assert tables.spec.points == 51 and tables.spec.max_curvature == 1.0
    assert default_tables() is default_tables()   # read once, shared by every model on it
    assert np.all(np.isfinite(tables.velocity)) and np.all(tables.period > 0)


@pytest.mark.parametrize("change, name", [
    (dict(n_activity=4), "n_activity"), (dict(n_asymmetry=0), "n_asymmetry"),
    (dict(phases=7), "phases"), (dict(activity_span=1.0), "activity_span"),
    (dict(max_curvature=0.0), "max_curvature"), (dict(model="rd"), "model"),
    (dict(points=3), "points"), (dict(relaxation=(1.0, 0.0, 1.0)), "relaxation"),
    (dict(phase_relaxation=(1.0, 1.0)), "phase_relaxation"), (dict(switch_time=-1.0), "switch_time")])
def test_bad_spec_names_the_parameter(change, name):
    with pytest.raises(ValueError, match=name):
        TableSpec(**change)


def test_builder_is_resumable_and_reproducible(small_tables, tmp_path):
    # Dask build of a 1 × 3 table; a second build computes nothing and writes the same table;
    # a point whose record is lost is recomputed alone.
    spec = dataclasses.replace(small_tables.spec, n_activity=1)
    store = tmp_path / "store"
    first = build_tables(spec, str(store), str(tmp_path / "a.npz"), workers=1,
                         log=lambda *_: None)
    assert (first["computed"], first["failed"]) == (3, 0)
    again = build_tables(spec, str(store), str(tmp_path / "b.npz"), workers=1,
                         log=lambda *_: None)
    assert again["computed"] == 0
    os.unlink(next((store / "records").iterdir()))
    third = build_tables(spec, str(store), str(tmp_path / "c.npz"), workers=1,
                         log=lambda *_: None)
    assert third["computed"] == 1
    a, b, c = (load_tables(tmp_path / f"{x}.npz", spec) for x in "abc")
    for k in ("velocity", "gamma", "n_plus", "period", "snapshot_phase"):
        assert np.array_equal(getattr(a, k), getattr(b, k))
        assert np.array_equal(getattr(a, k), getattr(c, k))


def test_a_wider_table_serves_a_narrower_env_and_nothing_else(small_tables, monkeypatch,
                                                               tmp_path):
    from flagella_gym.phase import cache_path, covers, tables_for
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))
    small_tables.save(cache_path(small_tables.spec))
    narrower = dataclasses.replace(small_tables.spec, max_curvature=0.5, activity_span=1.2)
    assert covers(small_tables, narrower)
    assert tables_for(narrower).key == small_tables.key
    for change in (dict(max_curvature=1.5), dict(activity_span=2.0), dict(points=41),
                   dict(params=small_tables.spec.params.replace(eta=0.3)),
                   dict(relaxation=(2.0, 0.5, 1.0))):
        other = dataclasses.replace(small_tables.spec, **change)
        assert not covers(small_tables, other)
        with pytest.raises(StaleTableError, match="flagella-gym phase-tables"):
            tables_for(other)


def test_shipped_phase_k_over_16_is_the_decoupled_envs_reset_state_k():
    # The contract the env relies on, for the shipped table and the env's own cycle cache key
    # (default parameters, 51 nodes, BDF): φ = k/16 is the state the decoupled env resets to.
    if not DEFAULT_TABLE.exists():
        pytest.skip("no shipped table in this checkout")
    from flagella_gym.envs.swim import SwimEnv  # SwimmerEnv itself is abstract (make_task)
    env = SwimEnv(model="decoupled")
    tables = default_tables()
    assert tables.spec.options() == env.options and tables.spec.params == env.base_params
    cycle = limit_cycle("decoupled", env.base_params, env.options)
    ps = PhaseSwimmers(tables, 16)
    ps.reset(np.ones(16, bool), np.arange(16) / 16, np.zeros((16, 3)))
    got = ps.fields(np.arange(tables.spec.points))
    for k, snap in enumerate(cycle.snapshots):
        f = Simulation.restore(snap).fields()
        assert np.max(np.abs(got["gamma"][k] - f["gamma"])) < 0.02 * np.ptp(f["gamma"]), k
        # the bound fractions have sharp detachment fronts that 32 harmonics round off (up to
        # ~15 % of their range at single nodes, docs/phase-model.md): bound their RMS error; a
        # phase off by one snapshot (1/16) would cost γ ~40 % of its range
        for name in ("n_plus", "n_minus"):
            rms = np.sqrt(np.mean((got[name][k] - f[name]) ** 2))
            assert rms < 0.03 * np.ptp(f[name]), (k, name)


def test_asymmetry_adds_a_static_bend_to_the_beat(small_tables):
    # The RD model is linear in C (moment γ_ss − μ(γ − C s), tip γ_s(1) = C, base γ(0) = 0
    # and the motors see γ_t only), so γ − C s obeys the C = 0 model: every cycle of
    # asymmetry c is the c = 0 cycle bent by c·s, with the same motors and period
    # (docs/phase-model.md; the phases are aligned by γ's fundamental mode, which c·s lacks).
    tables = small_tables
    spec = tables.spec
    s = np.linspace(0.0, 1.0, spec.points)
    mid = spec.n_asymmetry // 2
    for j, c in enumerate(spec.axes()[1] * spec.max_curvature):
        bent = tables.gamma[:, j].astype(float) - c * s
        beat = np.ptp(tables.gamma[:, mid])
        assert np.max(np.abs(bent - tables.gamma[:, mid])) < 0.02 * beat, c
        for name in ("n_plus", "n_minus"):
            got, ref = getattr(tables, name)[:, j], getattr(tables, name)[:, mid]
            # (RMS: a detachment front off by a fraction of a sample costs single nodes more)
            assert np.sqrt(np.mean((got - ref) ** 2)) < 0.01 * np.ptp(ref), (c, name)
        assert np.allclose(tables.period[:, j], tables.period[:, mid], rtol=1e-3)


def test_floquet_multipliers_of_a_cycle(small_tables, monkeypatch, tmp_path):
    # One multiplier is 1 (the phase direction: a perturbation along the cycle neither grows
    # nor decays), all others decay (a stable cycle); the slowest decay takes a few τ.
    from flagella_gym.phase.floquet import floquet_multipliers
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))
    f = floquet_multipliers(small_tables.spec, np.zeros(3), modes=4)
    assert abs(f["multipliers"][0] - 1.0) < 0.02
    assert np.all(f["modulus"][1:] < 0.9)
    assert 0.5 < f["decay_time"][1] < 20.0
