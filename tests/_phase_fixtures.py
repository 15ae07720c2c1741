"""A small phase table shared by the tests/test_phase_*.py modules (built once per session)."""

from __future__ import annotations

import pytest

from flagella_gym.phase.tables import PhaseTables, TableSpec, assemble, build_point

SMALL = dict(points=31, n_activity=3, n_asymmetry=3, phases=64, settle=60.0)


@pytest.fixture(scope="session")
def small_tables(tmp_path_factory) -> PhaseTables:
    """A 3 × 3 table at 31 nodes (built point by point, in the test session's cycle cache)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FLAGELLA_GYM_CACHE", str(tmp_path_factory.getbasetemp() / "lc-cache"))
        spec = TableSpec(**SMALL)
        points = {}
        for i, a in enumerate(spec.axes()[0]):
            for j, c in enumerate(spec.axes()[1]):
                points[i, j, 0] = build_point(spec, a, c, 0.0)
        return assemble(spec, points)


#: a one-cycle-per-slice viscosity table: the base (a, c) = (0, 0) at v = -1, 0, 1, the v ≠ 0
#: slices from chemoEH (31 nodes; 4 chemoEH cycles incl. the reference and base cycles)
VISCOSITY = dict(points=31, n_activity=1, n_asymmetry=1, n_viscosity=3, phases=64,
                 settle=60.0, viscosity_model="chemoeh")


@pytest.fixture(scope="session")
def viscosity_tables(tmp_path_factory) -> PhaseTables:
    """The :data:`VISCOSITY` table, built point by point in the session's cycle cache."""
    from flagella_gym.phase.tables import REFERENCE
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FLAGELLA_GYM_CACHE", str(tmp_path_factory.getbasetemp() / "lc-cache"))
        spec = TableSpec(**VISCOSITY)
        points = {(0, 0, k): build_point(spec, 0.0, 0.0, v)
                  for k, v in enumerate(spec.axes()[2])}
        points[0, 0, REFERENCE] = build_point(spec, 0.0, 0.0, 0.0, model="chemoeh",
                                              switches=False)
        return assemble(spec, points)
