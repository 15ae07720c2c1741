"""Both integrators' drivers (the compiled BDF and SUNDIALS IDA, :class:`DAESolver`): chunked
advancing, restarts from a saved state, new parameters, failures."""

import numpy as np
import pytest

from flagella_gym.numerics.bdf import BDFSolver
from flagella_gym.numerics.ida import DAESolver
from flagella_gym.numerics.solver import SolverFailure
from flagella_gym.parameters import preset
from flagella_gym.physics import rd_dae
from flagella_gym.simulation import SolverOptions, simulate_rd
from flagella_gym.simulation import rd_solver as _rd_solver


@pytest.fixture(params=["bdf", "ida"])
def integrator(request):
    return request.param


@pytest.fixture
def rd_solver(integrator):
    """rd_solver(params[, options]) on this test's integrator."""
    def make(params, options=SolverOptions()):
        solver = _rd_solver(params, options.replace(integrator=integrator))
        assert isinstance(solver, {"bdf": BDFSolver, "ida": DAESolver}[integrator])
        return solver
    return make


def test_chunks_equal_one_run(rd_solver):
    params = preset("notebook")
    one = rd_solver(params)
    one.advance(6.0)
    chunked = rd_solver(params)
    for t in (1.0, 2.5, 4.0, 6.0):
        chunked.advance(t)
    np.testing.assert_array_equal(one.y, chunked.y)  # both step past outputs: identical


def test_restart_from_saved_state_continues_the_same_trajectory(rd_solver):
    params = preset("notebook")
    reference = rd_solver(params)
    reference.advance(3.0)
    saved = (reference.t, reference.y, reference.yp)
    reference.advance(5.0)
    restored = rd_solver(params)
    restored.restart(*saved)
    restored.advance(5.0)
    gamma = slice(0, None, rd_dae.NV)
    np.testing.assert_allclose(restored.y[gamma], reference.y[gamma], atol=1e-4)


def test_restart_with_new_parameters_uses_them(rd_solver):
    params = preset("notebook")
    solver = rd_solver(params)
    solver.advance(2.0)
    f = rd_dae.unpack(solver.y)
    y, yp = rd_dae.pack_state(f["gamma"], f["n_plus"], f["n_minus"], params.replace(mu_a=0.0, lam=1.0))
    solver.restart(solver.t, y, yp, rd_dae.pack_params(params.replace(mu_a=0.0, lam=1.0), 101))
    solver.advance(12.0)
    assert np.abs(rd_dae.unpack(solver.y)["gamma"]).max() < 1e-6  # relaxed: nothing drives it


def test_failure_is_reported_not_raised_by_simulate(rd_solver, integrator):
    # Three internal steps between outputs cannot cover a beat: the integrator gives up.
    ds = simulate_rd(preset("bull-sperm"), 10.0,
                     options=SolverOptions(max_steps=3, integrator=integrator), save_every=1.0)
    assert ds.attrs["status"] == "failed"
    assert ds.attrs["failure_reason"]
    assert np.isfinite(ds["gamma"].values).all()
    with pytest.raises(SolverFailure):
        rd_solver(preset("bull-sperm"), SolverOptions(max_steps=3)).advance(10.0)


def test_restart_accepts_bound_fractions_a_tolerance_below_zero(rd_solver):
    # IDA can leave n± at -1e-9 after a step; a restart or restore from there must work.
    params = preset("notebook")
    solver = rd_solver(params)
    solver.advance(1.0)
    y, yp = solver.y, solver.yp
    y[1] = -1e-9  # n+ at the base node
    solver.restart(solver.t, y, yp)
    solver.advance(2.0)
    assert solver.y[1] >= 0.0
