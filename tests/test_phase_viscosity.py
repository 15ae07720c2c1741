"""The phase tables' viscosity axis (TableSpec.viscosity_model): the decoupled slice at v = 0,
chemoEH's change with Sp off it, and tables or envs that do not match it are refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flagella_gym.phase import (
    DEFAULT_TABLE,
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
