"""Shared fixtures: simulations used by several tests are run once per session."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402

from flagella_gym.parameters import preset  # noqa: E402
from flagella_gym.simulation import simulate_rd  # noqa: E402


@pytest.fixture(autouse=True)
def _limit_cycle_cache(tmp_path_factory, monkeypatch):
    # One limit-cycle cache for the whole test session (computed once per model), never the
    # user's own cache.
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path_factory.getbasetemp() / "lc-cache"))


@pytest.fixture(scope="session")
def fitted_runs():
    """The paper's three fitted sets, 100 τ each from the paper's initial perturbation."""
    return {name: simulate_rd(preset(name), 100.0) for name in ("bull-sperm", "wild-type", "mbo2")}


@pytest.fixture(scope="session")
def bull_swimmers():
    """Bull-sperm set at Sp = 1, 60 τ: chemoEH and decoupled, C = 0 and C = 0.2, and RD."""
    from flagella_gym.parameters import SwimmerParams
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
    from flagella_gym.parameters import SwimmerParams
    from flagella_gym.simulation import Simulation, SolverOptions

    def make(model: str, points: int = 12) -> Simulation:
        swims = issubclass(get_model(model).params_type, SwimmerParams)
        sim = Simulation(model, preset("bull-sperm", swimmer=swims), SolverOptions(points=points))
        sim.advance(3.0)
        return sim
    return make
