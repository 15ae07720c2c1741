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
