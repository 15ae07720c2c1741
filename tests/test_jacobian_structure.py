"""Jacobian structure: the declared bands and column groups against finite-differenced
Jacobians, and grouped difference quotients equal to column-by-column ones."""

import numpy as np
import pytest

import flagella_gym  # noqa: F401  (registers the envs)
from flagella_gym.models import get_model
from flagella_gym.numerics import bdf_kernel as kernel
from flagella_gym.parameters import MotorParams, SwimmerParams, preset
from flagella_gym.physics.residuals import model_residual
from flagella_gym.simulation import Simulation, SolverOptions


@pytest.mark.parametrize("model", ["rd", "chemoeh"])
def test_declared_bands_and_column_groups_cover_the_measured_jacobian(model, beating):
    """Every nonzero of dF/dy and dF/dy' (by finite differences) lies inside the declared band
    and inside the rows the Jacobian plan gives its column."""
    sim = beating(model)
    y, yp = sim.state
    a = get_model(model)
    p = a.pack_params(sim.params, 12)
    plan = sim.solver.plan
    n = y.size
    r0 = np.empty_like(y)
    a.residual(0.0, y, yp, r0, p)
    for half, which in enumerate(("y", "yp")):
        first, last = plan[half, 2 * n + 2:3 * n + 2], plan[half, 3 * n + 2:4 * n + 2]
        for j in range(n):
            yy, pp = y.copy(), yp.copy()
            (yy if which == "y" else pp)[j] += 1e-6
            r = np.empty_like(y)
            a.residual(0.0, yy, pp, r, p)
            rows = np.flatnonzero(np.abs(r - r0) > 1e-12)
            assert np.all(rows - j <= a.lband) and np.all(j - rows <= a.uband), (which, j, rows)
            assert np.all((rows >= first[j]) & (rows <= last[j])), (which, j, rows)


def _driven_start() -> Simulation:
    """The RD model's start without motor feedback into the shape (μa = 0) and with a static
    curvature: the shear rate V ~ 100 drives detachment rates e^{f*(1 + ζV)} ~ 1e74, under
    which a motor rate's dependence on a neighbour's shape is far below rounding."""
    params = MotorParams(mu=10.0, mu_a=0.0, lam=1.0, curvature=0.7)
    return Simulation("rd", params, SolverOptions(points=31))


@pytest.mark.parametrize("model,state", [("rd", "beating"), ("chemoeh", "beating"),
                                         ("rd", "driven"), ("chemoeh", "start")])
def test_grouped_jacobian_equals_the_column_by_column_one(model, state, beating):
    """Perturbing the plan's column groups together gives, bit for bit, the Jacobian of one
    residual call per column -- and takes far fewer calls -- also at a state whose motor rates
    are ~1e74, and at the paper's start on 101 points (where γ_1 next to γ(0) ≡ 0 drives the
    first node hard: a probe at one state size missed an entry there)."""
    if state == "beating":
        sim = beating(model, points=31)
    elif state == "driven":
        sim = _driven_start()
    else:
        sim = Simulation(model, SwimmerParams(**preset("bull-sperm").as_dict()))
    s = sim.solver
    y, yp = s.y.copy(), s.yp.copy()
    n = y.size
    cols = np.arange(n)
    lone = np.concatenate([[n], cols, [n], cols, np.maximum(cols - s.uband, 0),
                           np.minimum(cols + s.lband, n - 1)]).astype(np.int64)
    plans = {"grouped": s.plan, "lone": np.stack([lone, lone])}
    r0 = np.empty(n)
    model_residual(s.config.model, 0.0, y, yp, r0, s.params)
    scale = s.atol + s.rtol * np.abs(y)
    out = {}
    for name, plan in plans.items():
        fy, fyp = np.zeros_like(s.state.fy), np.zeros_like(s.state.fyp)
        cnt = np.zeros_like(s.state.cnt)
        kernel._jacobian(s.config.model, s.params, 0.0, y, yp, r0, 1e-6, scale, s.uband, plan,
                         fy, fyp, cnt, np.empty((4, n)))
        out[name] = (fy, fyp, cnt[kernel.C_RES])
    np.testing.assert_array_equal(out["grouped"][0], out["lone"][0])
    np.testing.assert_array_equal(out["grouped"][1], out["lone"][1])
    assert out["grouped"][2] <= (s.lband + s.uband + 1) < out["lone"][2] == 2 * n
