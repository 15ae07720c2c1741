"""The IDA driver: chunked advancing, restarts from a saved state, failures."""

import numpy as np
import pytest

from flagella_gym.numerics.solver import SolverFailure
from flagella_gym.parameters import preset
from flagella_gym.physics import rd
from flagella_gym.simulation import SolverOptions, rd_solver, simulate_rd


def test_chunks_equal_one_run():
    params = preset("notebook")
    one = rd_solver(params)
    one.advance(6.0)
    chunked = rd_solver(params)
    for t in (1.0, 2.5, 4.0, 6.0):
        chunked.advance(t)
    np.testing.assert_array_equal(one.y, chunked.y)  # IDA steps past outputs: identical


def test_restart_from_saved_state_continues_the_same_trajectory():
    params = preset("notebook")
    reference = rd_solver(params)
    reference.advance(3.0)
    saved = (reference.t, reference.y, reference.yp)
    reference.advance(5.0)
    restored = rd_solver(params)
    restored.restart(*saved)
    restored.advance(5.0)
    gamma = slice(0, None, rd.NV)
    np.testing.assert_allclose(restored.y[gamma], reference.y[gamma], atol=1e-4)


def test_restart_with_new_parameters_uses_them():
    params = preset("notebook")
    solver = rd_solver(params)
    solver.advance(2.0)
    f = rd.unpack(solver.y)
    y, yp = rd.pack_state(f["gamma"], f["n_plus"], f["n_minus"], params.replace(mu_a=0.0, lam=1.0))
    solver.restart(solver.t, y, yp, rd.pack_params(params.replace(mu_a=0.0, lam=1.0), 101))
    solver.advance(12.0)
    assert np.abs(rd.unpack(solver.y)["gamma"]).max() < 1e-6  # relaxed: nothing drives it


def test_failure_is_reported_not_raised_by_simulate():
    # Three internal steps between outputs cannot cover a beat: IDA gives up.
    ds = simulate_rd(preset("bull-sperm"), 10.0, options=SolverOptions(max_steps=3),
                     save_every=1.0)
    assert ds.attrs["status"] == "failed"
    assert ds.attrs["failure_reason"]
    assert np.isfinite(ds["gamma"].values).all()
    with pytest.raises(SolverFailure):
        rd_solver(preset("bull-sperm"), SolverOptions(max_steps=3)).advance(10.0)


def test_restart_accepts_bound_fractions_a_tolerance_below_zero():
    # IDA can leave n± at -1e-9 after a step; a restart or restore from there must work.
    params = preset("notebook")
    solver = rd_solver(params)
    solver.advance(1.0)
    y, yp = solver.y, solver.yp
    y[1] = -1e-9  # n+ at the base node
    solver.restart(solver.t, y, yp)
    solver.advance(2.0)
    assert solver.y[1] >= 0.0
