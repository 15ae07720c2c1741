"""The phase tables' viscosity axis (TableSpec.viscosity_model): the decoupled slice at v = 0,
chemoEH's change with Sp off it, and tables or envs that do not match it are refused."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from flagella_gym.phase import (
    DEFAULT_TABLE,
    SHIPPED_TABLES,
    StaleTableError,
    TableSpec,
    cache_path,
    covers,
    default_spec,
    default_tables,
    load_tables,
    tables_for,
)
from flagella_gym.phase.fidelity_cases import constant_case
from flagella_gym.phase.table_spec import viscosity_spec

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("phase-tables")



def test_v0_slice_is_the_decoupled_table_bit_for_bit(small_tables, viscosity_tables):
    # same nodes and settle time: the viscosity table's v = 0 is the decoupled base cycle
    base, ix = viscosity_tables.base_index(), small_tables.base_index()
    for name in ("velocity", "gamma", "n_plus", "n_minus", "period", "snapshot_phase"):
        assert np.array_equal(getattr(viscosity_tables, name)[base],
                              getattr(small_tables, name)[ix]), name
    assert viscosity_tables.isochron_offset[base] == 0.0


@pytest.mark.skipif(not DEFAULT_TABLE.exists(), reason="no shipped table in this checkout")
def test_viscosity_changes_the_speed_as_chemoeh_does(tmp_path, monkeypatch):
    # chemoEH's speed barely depends on Sp over [0.5, 2] at most controls (≤ 0.4 %, below the
    # table's own speed resolution of 0.2-0.4 %), but at low activity and strong asymmetry it
    # drops by ≈ 2.5 % from Sp = 1 to 2 (docs/phase-model.md).  There the shipped table
    # (decoupled + chemoEH(Sp) − chemoEH(1)) must change the phase model's speed the same way:
    # same sign, to 0.5 % of the speed (the resolution) at the grid point v = 1, and at v = 0.5
    # (linear in v on the 3-point axis, chemoEH is not: measured 0.35 % apart at
    # (-0.875, 0.875)).  The decoupled model alone (v = 0 everywhere) would change by 0.
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))   # the chemoEH cycles from scratch
    tables = default_tables()
    cases = {v: constant_case(tables, np.array([-1.0, 1.0, v]), model="chemoeh")
             for v in (0.0, 0.5, 1.0)}
    base = cases[0.0]
    changes = {v: (c["speed_phase"] / base["speed_phase"] - 1, c["speed"] / base["speed"] - 1)
               for v, c in cases.items()}
    phase_1, chemo_1 = changes[1.0]
    assert chemo_1 < -0.01, changes                     # chemoEH slows down at Sp = 2
    assert phase_1 < -0.01 and abs(phase_1 - chemo_1) < 5e-3, changes
    assert abs(changes[0.5][0] - changes[0.5][1]) < 5e-3, changes


def test_the_chemoeh_isochron_calibration_moves_the_phase_little(viscosity_tables):
    # switches in chemoEH from its own base cycle: the asymptotic phase after a viscosity
    # switch is within 0.01 of a period of the mode-aligned one (measured ≤ 1e-3 at 31 nodes)
    assert np.all(np.abs(viscosity_tables.isochron_offset) < 0.01)


def test_a_viscosity_table_serves_only_viscosity_specs(viscosity_tables, tmp_path,
                                                       monkeypatch):
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))
    spec = viscosity_tables.spec
    path = cache_path(spec)
    viscosity_tables.save(path)
    assert load_tables(path, spec).key == viscosity_tables.key
    assert covers(viscosity_tables, dataclasses.replace(spec, viscosity_span=1.5))
    assert tables_for(dataclasses.replace(spec, viscosity_span=1.5)).key == spec.key()
    # the same table without the viscosity model, or a wider viscosity range: refused
    plain = dataclasses.replace(spec, viscosity_model=None)
    with pytest.raises(StaleTableError, match="viscosity_model"):
        load_tables(path, plain)
    for other in (plain, dataclasses.replace(spec, n_viscosity=1, viscosity_model=None),
                  dataclasses.replace(spec, viscosity_span=3.0)):
        assert not covers(viscosity_tables, other)
        with pytest.raises(StaleTableError, match="flagella-gym phase-tables"):
            tables_for(other)
    with pytest.raises(StaleTableError, match="--viscosity-model chemoeh"):
        tables_for(dataclasses.replace(spec, viscosity_span=3.0))


def test_the_viscosity_model_is_part_of_the_key_only_when_set():
    # tables without a viscosity model keep the keys they had before the axis existed: the
    # key hashes exactly the fields of a spec that has no viscosity_model entry
    assert "viscosity_model" not in TableSpec().as_dict()
    assert "viscosity_model" in TableSpec(viscosity_model="chemoeh", n_viscosity=3).as_dict()
    assert default_spec().key() != TableSpec(n_viscosity=3).key()
    assert TableSpec.from_dict(default_spec().as_dict()) == default_spec()


@pytest.mark.parametrize("change", [dict(viscosity_model="chemoeh", n_viscosity=1),
                                    dict(viscosity_model="decoupled"),
                                    dict(viscosity_model="rd", n_viscosity=3)])
def test_bad_viscosity_model_is_refused(change):
    with pytest.raises(ValueError, match="viscosity_model"):
        TableSpec(**change)


# -- beyond the decoupling region: the chemoEH viscosity table (viscosity_spec) ----------
VISCOSITY_TABLE = SHIPPED_TABLES["bull-sperm-viscosity"]
needs_viscosity_table = pytest.mark.skipif(not VISCOSITY_TABLE.exists(),
                                           reason="no shipped viscosity table in this checkout")


def test_one_point_axes_serve_only_envs_that_do_not_act_on_them():
    # covers() reads only the table's spec: a table with one-point activity and asymmetry axes
    # (the viscosity table) serves an env acting on the viscosity alone, whatever that env's
    # unused spans, and never one that acts on the activity or the asymmetry
    table = SimpleNamespace(spec=viscosity_spec())
    assert covers(table, viscosity_spec(activity_span=3.0, max_curvature=1.5))
    assert covers(table, viscosity_spec(viscosity_span=4.0))
    assert not covers(table, viscosity_spec(viscosity_span=9.0))
    assert not covers(table, viscosity_spec(n_activity=9))
    assert not covers(table, viscosity_spec(n_asymmetry=3, max_curvature=0.5))
    # a full table serves a one-point spec of its model within its ranges
    full = SimpleNamespace(spec=viscosity_spec(n_activity=9, n_asymmetry=9))
    assert covers(full, viscosity_spec()) and covers(full, viscosity_spec(n_asymmetry=9))


def test_the_rung_picks_chemoehs_own_cycles_beyond_the_decoupling_region():
    from flagella_gym.rungs.phase import table_spec_for
    from flagella_gym.simulation.options import SolverOptions
    params, options = default_spec().params, SolverOptions(points=51)
    inside = table_spec_for(params, options, (1.5, 2.0, 0.5), ("viscosity",))
    assert inside.model == "decoupled" and inside.viscosity_model == "chemoeh"
    beyond = table_spec_for(params, options, (1.5, 8.0, 0.5), ("viscosity",))
    assert beyond == viscosity_spec()            # one shipped table for every such env
    both = table_spec_for(params, options, (1.5, 8.0, 0.5), ("activity", "viscosity"))
    assert (both.model, both.n_activity, both.n_asymmetry) == ("chemoeh", 9, 1)
    # an env not acting on the viscosity keeps the default table's spec
    assert table_spec_for(params, options, (1.5, 2.0, 0.5), ("activity",)) == default_spec(
        activity_span=1.5, viscosity_span=2.0, max_curvature=0.5)


@needs_viscosity_table
def test_the_phase_rung_takes_sp_to_8_when_the_viscosity_is_the_only_action():
    """The contract: the fast rung accepts viscosity_span 8 (its README row says so for envs
    whose only action is the viscosity), action +1 applies Sp = 8 and the episode runs; an env
    acting on the activity too needs its own table and is told what to build."""
    env = gym.make("flagella_gym/Swim-v0", model="phase", actions=("viscosity",),
                   viscosity_span=8.0, control_interval=0.5, max_time=4.0)
    env.reset(seed=3)
    for sign in (1.0, -1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0):
        _, _, _, truncated, info = env.step(np.array([sign], np.float32))
        assert not info["solver_failed"]
        assert info["sp"] == pytest.approx(8.0 if sign > 0 else 1 / 8)
    assert truncated and info["time"] == pytest.approx(4.0)
    assert env.unwrapped._sim.tables.spec == viscosity_spec()
    with pytest.raises(ValueError, match="phase-tables .*--model chemoeh.*--n-activity 9"):
        gym.make("flagella_gym/Swim-v0", model="phase", actions=("activity", "viscosity"),
                 viscosity_span=8.0)


@needs_viscosity_table
@pytest.mark.parametrize("sp", [3.0, 5.0, 8.0])
def test_the_viscosity_table_swims_as_chemoeh_at_constant_sp(sp, tmp_path, monkeypatch):
    # constant-control fidelity against chemoEH past the decoupling region (Sp 3: Ĥ ≈ 5 %;
    # 5: the beat slows by a fifth; 8: the speed is a tenth of Sp 1's): speed within 2 %,
    # turning within 0.002 rad/τ, γ R² ≥ 0.98 -- chemoEH's limit cycle computed here from
    # scratch, not the table's cached one
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))
    tables = default_tables(viscosity_spec())
    case = constant_case(tables, np.array([0.0, 0.0, np.log(sp) / np.log(8.0)]),
                         model="chemoeh")
    assert case["speed_rel_err"] <= 0.02, case
    assert case["turn_rate_err"] <= 0.002 and case["gamma_r2"] >= 0.98, case


@needs_viscosity_table
def test_the_viscosity_table_has_the_papers_collapse_past_the_decoupling_region():
    # the paper's Fig. 5b on the bull-sperm set: v^h flat inside the region (Sp ≤ 2: within
    # 1 % of Sp 1), below 0.3 of its Sp = 1 value at Sp 8, and the beat slower there
    # (docs/model.md §5.3: period 3.97 → 5.23 τ at μa 2800); here through the phase model
    from flagella_gym.phase import PhaseSwimmers
    from flagella_gym.phase.fidelity_cases import physical
    tables = default_tables(viscosity_spec())
    sp = np.array([0.5, 1.0, 2.0, 8.0])
    ps = PhaseSwimmers(tables, len(sp))
    u = np.zeros((len(sp), 3))
    u[:, 2] = np.log(sp) / np.log(8.0)
    controls = physical(tables, u)
    ps.reset(np.ones(len(sp), bool), np.zeros(len(sp)), np.zeros((len(sp), 3)), controls)
    start = ps.pose[:, :2].copy()
    ps.step(controls, 40.0)
    speed = np.hypot(*(ps.pose[:, :2] - start).T) / 40.0
    assert np.all(np.abs(speed[:3] / speed[1] - 1) < 0.01), speed
    assert speed[3] < 0.3 * speed[1], speed
    period = tables.period[0, 0, :]
    assert period[-1] > 1.2 * period[32], period
