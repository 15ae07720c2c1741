"""The paper's fitted sets reach a limit cycle; curvature; grid convergence."""

import numpy as np
import pytest

from flagella_gym.analysis import fundamental_mode, r_squared, summarize
from flagella_gym.analysis.summary import mode_of
from flagella_gym.parameters import MotorParams, preset
from flagella_gym.simulation import SolverOptions, simulate_rd

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("fitted-runs")


@pytest.mark.parametrize("name", ["bull-sperm", "wild-type", "mbo2"])
def test_fitted_sets_reach_a_limit_cycle(fitted_runs, name):
    ds = fitted_runs[name]
    assert ds.attrs["status"] == "completed"
    assert float(ds["time"][-1]) == pytest.approx(100.0)
    for n in ("n_plus", "n_minus"):
        assert -1e-5 <= float(ds[n].min()) and float(ds[n].max()) <= 1.0
    g = ds["gamma"]
    first = g.sel(time=slice(50, 75))
    second = g.sel(time=slice(75, 100))
    m1 = fundamental_mode(first.values, first["time"].values)
    m2 = fundamental_mode(second.values, second["time"].values)
    assert m2.omega == pytest.approx(m1.omega, rel=0.01)
    assert r_squared(m1.mode, m2.mode) > 0.99
    assert summarize(ds)["wave_direction"] == "base_to_tip"


def test_bull_sperm_beat_matches_independent_implementation(fitted_runs):
    # docs/model.md: period 3.39 τ, tip amplitude 1.43 rad (chemoEH at Sp = 1, R² = 1 vs RD).
    summary = summarize(fitted_runs["bull-sperm"])
    assert summary["period"] == pytest.approx(3.39, rel=0.02)
    assert summary["tip_amplitude"] == pytest.approx(1.43, rel=0.03)


@pytest.mark.parametrize("params", [
    MotorParams(mu=10.0, mu_a=0.0, lam=1.0, curvature=0.7),
    MotorParams(mu=100.0, mu_a=2000.0, eta=0.34, zeta=0.6, curvature=-0.5, feedback=False),
], ids=["no-motors", "no-feedback"])
def test_static_curvature_relaxes_to_gamma_equal_cs(params):
    ds = simulate_rd(params, 20.0, save_every=0.5)
    s = ds["s"].values
    assert np.abs(ds["gamma"].values[-1] - params.curvature * s).max() < 1e-5


def test_curvature_superposes_on_the_beat():
    # γ → γ − Cs leaves γ_t and γ_ss unchanged: the oscillatory part is the same.
    base = simulate_rd(preset("notebook"), 40.0)
    curved = simulate_rd(preset("notebook", curvature=0.4), 40.0)
    a, b = mode_of(base), mode_of(curved)
    assert b.omega == pytest.approx(a.omega, rel=1e-3)
    assert r_squared(a.mode, b.mode) > 0.999
    assert np.abs((b.mean - a.mean) - 0.4 * base["s"].values).max() < 1e-2


def test_grid_convergence():
    modes = {m: mode_of(simulate_rd(preset("mbo2"), 60.0, options=SolverOptions(points=m)))
             for m in (51, 101, 201)}
    fine = modes[201].mode
    r2_101 = r_squared(fine[::2], modes[101].mode)
    r2_51 = r_squared(fine[::4], modes[51].mode)
    assert r2_101 >= 0.99
    assert 1 - r2_101 < 1 - r2_51  # error shrinks with refinement


@pytest.mark.slow
def test_grid_convergence_at_the_bull_sperm_set():
    # Far from onset the motors switch in fronts one node wide.  Measured: R²(51, 201) =
    # 0.9996 but R²(101, 201) = 0.978, with periods 3.35, 3.39, 3.35 τ at 51, 101, 201
    # points -- the 101-point cycle (also docs/model.md's 3.39 τ) is slightly apart, not converged.
    modes = {m: mode_of(simulate_rd(preset("bull-sperm"), 100.0, options=SolverOptions(points=m)))
             for m in (51, 101, 201)}
    assert r_squared(modes[201].mode[::2], modes[101].mode) >= 0.97
    assert r_squared(modes[201].mode[::4], modes[51].mode) >= 0.97
    for m in (51, 101):
        assert modes[m].omega == pytest.approx(modes[201].omega, rel=0.02)
