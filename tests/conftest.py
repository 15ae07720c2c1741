"""Shared fixtures: simulations and tables used by several test modules are made once per
session (and only when a test asks for them); saved solver states are read by one loader."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from flagella_gym.parameters import SwimmerParams, preset  # noqa: E402
from flagella_gym.phase import (  # noqa: E402
    REFERENCE,
    PhaseTables,
    TableSpec,
    assemble,
    build_point,
)
from flagella_gym.simulation import Snapshot, SolverOptions, simulate_rd  # noqa: E402

DATA = Path(__file__).parent / "data"


def session_cache(tmp_path_factory) -> Path:
    """One limit-cycle cache for the whole test session, never the user's own: shared by the
    session's xdist workers (their base folders sit side by side; the cache's files are
    written atomically, so a worker reads a cycle whole or computes it itself)."""
    base = tmp_path_factory.getbasetemp()
    return (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "lc-cache"


@pytest.fixture(autouse=True)
def _limit_cycle_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(session_cache(tmp_path_factory)))


@pytest.fixture(scope="session")
def fitted_runs():
    """The paper's three fitted sets, 100 τ each from the paper's initial perturbation."""
    return {name: simulate_rd(preset(name), 100.0) for name in ("bull-sperm", "wild-type", "mbo2")}


@pytest.fixture(scope="session")
def bull_swimmers():
    """Bull-sperm set at Sp = 1, 60 τ: chemoEH and decoupled, C = 0 and C = 0.2, and RD."""
    from flagella_gym.simulation import simulate
    runs = {"rd": simulate("rd", preset("bull-sperm"), 60.0)}
    for model in ("chemoeh", "decoupled"):
        for c in (0.0, 0.2):
            params = SwimmerParams(**preset("bull-sperm", curvature=c).as_dict(), sp=1.0)
            runs[model, c] = simulate(model, params, 60.0)
    return runs


@pytest.fixture
def beating():
    """beating(model, points=12): a simulation of ``model`` at the bull-sperm set (Sp = 1 for
    the swimmers), advanced 3 τ from the paper's start -- a beating state with every coupling
    active."""
    from flagella_gym.models import get_model
    from flagella_gym.simulation import Simulation

    def make(model: str, points: int = 12) -> Simulation:
        swims = issubclass(get_model(model).params_type, SwimmerParams)
        sim = Simulation(model, preset("bull-sperm", swimmer=swims), SolverOptions(points=points))
        sim.advance(3.0)
        return sim
    return make


@pytest.fixture(scope="session")
def saved_chemoeh_switch():
    """saved_chemoeh_switch(name): (the state before the switch as a 51-node chemoEH snapshot,
    the parameters after it) of ``tests/data/NAME.npz`` (keys t, y, yp, pose, before_*,
    after_*): switches of the maxima stress case, saved where the solver once failed."""
    def load(name: str) -> tuple[Snapshot, SwimmerParams]:
        data = np.load(DATA / f"{name}.npz")

        def params(prefix: str) -> SwimmerParams:
            return SwimmerParams(**{k[len(prefix):]: data[k].item() for k in data.files
                                    if k.startswith(prefix)})
        snap = Snapshot("chemoeh", params("before_"), SolverOptions(points=51),
                        float(data["t"]), data["y"], data["yp"], data["pose"])
        return snap, params("after_")
    return load


#: the small phase table of the phase tests: 3 × 3 at 31 nodes
SMALL_TABLE = dict(points=31, n_activity=3, n_asymmetry=3, phases=64, settle=60.0)
#: a one-cycle-per-slice viscosity table: the base (a, c) = (0, 0) at v = -1, 0, 1, the v ≠ 0
#: slices from chemoEH (31 nodes; 4 chemoEH cycles incl. the reference and base cycles)
VISCOSITY_TABLE = dict(points=31, n_activity=1, n_asymmetry=1, n_viscosity=3, phases=64,
                       settle=60.0, viscosity_model="chemoeh")


@pytest.fixture(scope="session")
def small_tables(tmp_path_factory) -> PhaseTables:
    """The :data:`SMALL_TABLE` table, built point by point in the session's cycle cache."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FLAGELLA_GYM_CACHE", str(session_cache(tmp_path_factory)))
        spec = TableSpec(**SMALL_TABLE)
        points = {}
        for i, a in enumerate(spec.axes()[0]):
            for j, c in enumerate(spec.axes()[1]):
                points[i, j, 0] = build_point(spec, a, c, 0.0)
        return assemble(spec, points)


@pytest.fixture(scope="session")
def viscosity_tables(tmp_path_factory) -> PhaseTables:
    """The :data:`VISCOSITY_TABLE` table, built point by point in the session's cycle cache."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FLAGELLA_GYM_CACHE", str(session_cache(tmp_path_factory)))
        spec = TableSpec(**VISCOSITY_TABLE)
        points = {(0, 0, k): build_point(spec, 0.0, 0.0, v)
                  for k, v in enumerate(spec.axes()[2])}
        points[0, 0, REFERENCE] = build_point(spec, 0.0, 0.0, 0.0, model="chemoeh",
                                              switches=False)
        return assemble(spec, points)
