"""The phase tables' viscosity axis (TableSpec.viscosity_model): the decoupled slice at v = 0,
chemoEH's change with Sp off it, and tables or envs that do not match it are refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flagella_gym.phase.fidelity import constant_case
from flagella_gym.phase.tables import (
    StaleTableError,
    TableSpec,
    cache_path,
    covers,
    default_spec,
    load_tables,
    tables_for,
)

pytest_plugins = ("_phase_fixtures",)  # small_tables, viscosity_tables


def test_v0_slice_is_the_decoupled_table_bit_for_bit(small_tables, viscosity_tables):
    # same nodes and settle time: the viscosity table's v = 0 is the decoupled base cycle
    base, ix = viscosity_tables.base_index(), small_tables.base_index()
    for name in ("velocity", "gamma", "n_plus", "n_minus", "period", "snapshot_phase"):
        assert np.array_equal(getattr(viscosity_tables, name)[base],
                              getattr(small_tables, name)[ix]), name
    assert viscosity_tables.isochron_offset[base] == 0.0


def test_viscosity_changes_the_speed_as_chemoeh_does(viscosity_tables, tmp_path_factory,
                                                     monkeypatch):
    # chemoEH at the base (a, c) swims 0.3-0.4 % slower at Sp = 2 than at Sp = 1 (51 nodes:
    # -0.33 %; at Sp = 0.5 it changes by 0.02 %) while it is 3.5 % slower than the decoupled
    # model at Sp = 1 (docs/phase-model.md).  The table holds decoupled + (chemoEH(Sp) -
    # chemoEH(1)): the phase model's relative speed change from v = 0 must be chemoEH's, to
    # 15 % of the change at the grid point v = 1 (constant_case's mean speed over 4 periods
    # resolves ~1e-5 relative) and to 0.2 % of the speed at v = 0.5 (linear in v in between,
    # chemoEH is not: measured -0.17 % vs -0.07 %), a tenth of the rung's 2 % target.
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path_factory.getbasetemp() / "lc-cache"))
    cases = {v: constant_case(viscosity_tables, np.array([0.0, 0.0, v]), model="chemoeh")
             for v in (0.0, 0.5, 1.0)}
    base = cases[0.0]
    changes = {v: (c["speed_phase"] / base["speed_phase"] - 1, c["speed"] / base["speed"] - 1)
               for v, c in cases.items()}
    phase_1, chemo_1 = changes[1.0]
    assert chemo_1 < -1e-3                              # chemoEH slows down at Sp = 2
    assert phase_1 < 0 and abs(phase_1 - chemo_1) < 0.15 * abs(chemo_1), changes
    assert abs(changes[0.5][0] - changes[0.5][1]) < 2e-3, changes
    # the decoupled model does not depend on Sp: a table without the axis cannot follow it
    assert base["speed_phase"] > base["speed"] * 1.02   # decoupled vs chemoEH at Sp = 1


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
    # tables without a viscosity model keep their keys (the previous shipped table's)
    assert TableSpec().key() == "04572d2ecba059b0b5311bfe"
    assert default_spec().key() != TableSpec(n_viscosity=3).key()
    assert TableSpec.from_dict(default_spec().as_dict()) == default_spec()


@pytest.mark.parametrize("change", [dict(viscosity_model="chemoeh", n_viscosity=1),
                                    dict(viscosity_model="decoupled"),
                                    dict(viscosity_model="rd", n_viscosity=3)])
def test_bad_viscosity_model_is_refused(change):
    with pytest.raises(ValueError, match="viscosity_model"):
        TableSpec(**change)
