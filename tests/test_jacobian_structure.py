"""Jacobian structure: the declared bands and column groups against finite-differenced
Jacobians, grouped difference quotients equal to column-by-column ones, and the RD and chemoEH
residuals' written-out Jacobians against central differences."""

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
        kernel._difference_jacobian(s.config.model, s.params, 0.0, y, yp, r0, 1e-6, scale,
                                    s.uband, plan, fy, fyp, cnt, np.empty((4, n)))
        out[name] = (fy, fyp, cnt[kernel.C_RES])
    np.testing.assert_array_equal(out["grouped"][0], out["lone"][0])
    np.testing.assert_array_equal(out["grouped"][1], out["lone"][1])
    assert out["grouped"][2] <= (s.lband + s.uband + 1) < out["lone"][2] == 2 * n


def _dense(band: np.ndarray, uband: int) -> np.ndarray:
    """The matrix (n, n) held in the kernel's column band storage (``band[j, uband + i − j]``)."""
    n, width = band.shape
    out = np.zeros((n, n))
    for j in range(n):
        for b in range(width):
            if 0 <= j + b - uband < n:
                out[j + b - uband, j] = band[j, b]
    return out


def _central_differences(model: int, y: np.ndarray, yp: np.ndarray, p: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """dF/dy and dF/dy' (n, n) by central differences, column by column (a step in y'_j
    also scaled by |F_j|: F_j is linear in y'_j, and a motor row with a detachment rate of
    1e16/τ would cancel a step scaled by y'_j alone away).

    Steps of 1e-5 and 5e-6 of the unknown's size, combined by Richardson extrapolation
    (truncation error O(step⁴)): a step near √ε, as a one-sided quotient would take, leaves
    a central difference's rounding error ε|F|/step at ~1e-6 of a row whose largest entry is
    1e4 (the maxima state's γ rows, at an unknown that is 0)."""
    n = y.size
    jy, jyp = np.zeros((n, n)), np.zeros((n, n))
    up, down, r0 = np.empty(n), np.empty(n), np.empty(n)
    model_residual(model, 0.0, y, yp, r0, p)

    def quotient(x: np.ndarray, j: int, step: float) -> np.ndarray:
        saved = x[j]
        x[j] = saved + step
        model_residual(model, 0.0, y, yp, up, p)
        x[j] = saved - step
        model_residual(model, 0.0, y, yp, down, p)
        x[j] = saved
        return (up - down) / (2.0 * step)

    for j in range(n):
        for x, out in ((y, jy), (yp, jyp)):
            size = abs(x[j]) if x is y else max(abs(x[j]), abs(r0[j]))
            step = 1e-5 * max(size, 1e-3)
            out[:, j] = (4.0 * quotient(x, j, step / 2.0) - quotient(x, j, step)) / 3.0
    return jy, jyp


@pytest.mark.parametrize("state", ["beating", "floored", "no feedback", "paper corner"])
def test_rd_exact_jacobian_equals_central_differences(state, beating):
    """The RD residual's written-out Jacobian (used by the BDF kernel instead of difference
    quotients) equals central differences of the residual, row by row to 1e-6 of the row's
    largest entry: at a beat, where both teams are below the drag floor's knee (its quadratic
    branch), without sliding feedback, and at the paper grid's costliest corner (μa = 15000,
    η = 0.02), with y' off the trajectory so that every term of the γ rows counts."""
    from flagella_gym.physics import rd_dae
    if state == "paper corner":
        sim = Simulation("rd", MotorParams(mu=100.0, mu_a=15000.0, eta=0.02, zeta=1.0),
                         SolverOptions(points=21))
        sim.advance(2.0)
    elif state == "no feedback":
        sim = Simulation("rd", preset("bull-sperm", feedback=False), SolverOptions(points=12))
        sim.advance(1.0)
    else:
        sim = beating("rd")
    s = sim.solver
    y, yp = s.y.copy(), s.yp.copy()
    rng = np.random.default_rng(3)
    yp += rng.normal(scale=0.1 * (np.abs(yp).max() + 1.0), size=yp.size)
    if state == "floored":      # both teams at a few interior nodes far below their rest value
        for node in (3, 4, 8):
            y[3 * node + 1:3 * node + 3] = [2e-4, 5e-4]
        knee = s.params[rd_dae.P_DRAG_KNEE]
        drag = s.params[rd_dae.P_MU_A] * s.params[rd_dae.P_ZETA] * 7e-4 + s.params[rd_dae.P_LAM]
        assert 0.0 < drag < knee
    fy, fyp = np.zeros_like(s.state.fy), np.zeros_like(s.state.fyp)
    rd_dae.jacobian(0.0, y, yp, s.params, s.uband, fy, fyp)
    _assert_central_differences(s, y, yp, fy, fyp)


def _assert_central_differences(s, y: np.ndarray, yp: np.ndarray, fy: np.ndarray,
                                fyp: np.ndarray) -> None:
    """The band Jacobians fy, fyp of solver ``s``'s model at (y, y') equal central
    differences of its residual, row by row to 1e-6 of the row's largest entry."""
    jy, jyp = _central_differences(s.config.model, y, yp, s.params)
    for exact, numeric in ((_dense(fy, s.uband), jy), (_dense(fyp, s.uband), jyp)):
        row_scale = np.maximum(np.abs(numeric).max(axis=1, keepdims=True), 1e-300)
        np.testing.assert_array_less(np.abs(exact - numeric) / row_scale, 1e-6)


def _chemoeh_index(points: int, node: int, slot: int) -> int:
    """Tip-first index in a chemoEH state of head-first node ``node``'s unknown ``slot``."""
    from flagella_gym.physics import chemoeh_dae as ch
    return ch.HEAD + ch.NV * points - 1 - (ch.HEAD + ch.NV * node + slot)


def _written_chemoeh_jacobian(s, y: np.ndarray, yp: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """chemoeh_dae.jacobian at (y, y') into NaN-filled band arrays: (fy, fyp) with the
    entries left unwritten set to 0, and the masks of the written entries."""
    from flagella_gym.physics import chemoeh_dae
    fy, fyp = np.full_like(s.state.fy, np.nan), np.full_like(s.state.fyp, np.nan)
    chemoeh_dae.jacobian(0.0, y, yp, s.params, s.uband, fy, fyp)
    written = ~np.isnan(fy), ~np.isnan(fyp)
    return np.nan_to_num(fy, nan=0.0), np.nan_to_num(fyp, nan=0.0), *written


@pytest.mark.parametrize("state", ["beating", "floored", "no feedback", "maxima"])
def test_chemoeh_exact_jacobian_equals_central_differences(state, beating):
    """The chemoEH residual's written-out Jacobian equals central differences of the residual,
    row by row to 1e-6 of the row's largest entry: at a beat, where both teams at a few nodes
    are below the drag floor's knee, without sliding feedback, and at large μa and Sp (μa =
    15000, η = 0.02, ζ = 1, Sp = 10, C = 0.5) -- with y' off the trajectory so every y' term
    counts, and the head turned and moving so the rotation terms do.  Every entry it leaves
    unwritten is a zero of the residual's Jacobian, and it writes the same entries at every
    state (the kernel's band arrays are not cleared between Jacobians)."""
    from flagella_gym.physics import chemoeh_dae as ch
    points = 12
    if state == "maxima":
        points = 21
        params = SwimmerParams(mu=100.0, mu_a=15000.0, eta=0.02, zeta=1.0, sp=10.0,
                               curvature=0.5)
        sim = Simulation("chemoeh", params, SolverOptions(points=points))
        sim.advance(1.0)
    elif state == "no feedback":
        sim = Simulation("chemoeh", preset("bull-sperm", feedback=False, sp=1.0),
                         SolverOptions(points=points))
        sim.advance(1.0)
    else:
        sim = beating("chemoeh")
    s = sim.solver
    y, yp = s.y.copy(), s.yp.copy()
    rng = np.random.default_rng(5)
    yp += rng.normal(scale=0.1 * (np.abs(yp).max() + 1.0), size=yp.size)
    y[ch.THETA0] += 0.7
    yp[[ch.X0, ch.Y0]] = [0.3, -0.2]
    if state == "floored":      # both teams at a few interior nodes far below their rest value
        for node in (3, 4, 8):
            y[_chemoeh_index(points, node, ch.NP)] = 2e-4
            y[_chemoeh_index(points, node, ch.NM)] = 5e-4
        knee = s.params[ch.P_DRAG_KNEE]
        drag = s.params[ch.P_MU_A] * s.params[ch.P_ZETA] * 7e-4 + s.params[ch.P_LAM]
        assert 0.0 < drag < knee
    fy, fyp, written_y, written_yp = _written_chemoeh_jacobian(s, y, yp)
    _assert_central_differences(s, y, yp, fy, fyp)
    other = _written_chemoeh_jacobian(s, y * rng.uniform(0.5, 1.5, y.size),
                                      yp * rng.uniform(0.5, 1.5, y.size))
    np.testing.assert_array_equal(other[2], written_y)
    np.testing.assert_array_equal(other[3], written_yp)
