"""The vectorised phase model: it reproduces the decoupled cycles it was built from, its
interpolation is continuous, it is deterministic and vectorisation-invariant, and bad input is
refused with the parameter's name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flagella_gym.phase.fidelity_cases import head_of, physical
from flagella_gym.phase.swimmer import PhaseSwimmers
from flagella_gym.simulation import Simulation
from flagella_gym.simulation.limit_cycle import limit_cycle

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("phase-tables")


def _sensors(points: int, k: int = 8) -> np.ndarray:
    return np.rint(np.linspace(0, points - 1, k + 1)[1:]).astype(int)


@pytest.mark.parametrize("index", [(1, 1, 0), (2, 0, 0), (0, 2, 0)])
def test_on_grid_reproduces_the_decoupled_cycle(small_tables, index):
    # Same cycle, same start (snapshot 0 at its tabulated phase): speed, turning rate and γ at
    # the sensors of the decoupled model simulated here over three periods.
    tables = small_tables
    spec = tables.spec
    u = np.array([ax[i] for ax, i in zip(spec.axes(), index)])
    cycle = limit_cycle("decoupled", spec.point_params(*u), spec.options(), settle=spec.settle)
    sim = Simulation.restore(cycle.snapshots[0])
    idx = _sensors(spec.points)
    T, periods, samples = cycle.period, 3, 24
    ps = PhaseSwimmers(tables, 1)
    ctrl = physical(tables, u[None, :])
    ps.reset(np.ones(1, bool), tables.snapshot_phases(index)[:1], np.zeros((1, 3)), ctrl)
    ref_g, got_g = [], []
    t0 = sim.t
    for j in range(periods * samples):
        ref_g.append(sim.fields()["gamma"][idx])
        got_g.append(ps.fields(idx)["gamma"][0])
        sim.advance(t0 + (j + 1) * T / samples)
        ps.step(ctrl, T / samples)
    ref_g, got_g = np.array(ref_g), np.array(got_g)
    r2 = 1 - np.sum((ref_g - got_g) ** 2) / np.sum((ref_g - ref_g.mean(0)) ** 2)
    assert r2 > 0.999
    eps = spec.params.head_major
    d_ref = head_of(sim.pose, eps) - head_of(np.zeros(3), eps)
    d_got = head_of(ps.pose[0], eps) - head_of(np.zeros(3), eps)
    duration = periods * T
    speed_ref = np.hypot(*d_ref) / duration
    assert abs(np.hypot(*d_got) / duration - speed_ref) < 0.01 * speed_ref
    turn_ref, turn_got = sim.pose[2] / duration, ps.pose[0, 2] / duration
    assert abs(turn_got - turn_ref) < max(0.01 * abs(turn_ref), 2e-4)
    assert np.hypot(*(d_got - d_ref)) < 0.02 * np.hypot(*d_ref) + 1e-3


def test_velocity_has_no_jumps_across_grid_cells(small_tables):
    # Along lines crossing the grid's cell boundaries the steepest change between samples δ
    # apart is no steeper than between samples 10 δ apart (a jump J would give J/δ, ten times
    # its coarse value); the line's ends are grid nodes, its middle crosses cell boundaries.
    tables = small_tables
    n = 4001
    s = np.linspace(-1.0, 1.0, n)
    for phase in (0.0, 0.3, 0.77):
        for direction in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]),
                          np.array([0.8, 0.6, 0.0])):
            u = np.clip(s[:, None] * direction[None, :], -1, 1)
            ps = PhaseSwimmers(tables, n)
            ps.phase[:] = phase
            ps.effective[:] = u
            ps.effective_phase[:] = u
            v = ps.velocity(physical(tables, u))
            fine = np.abs(np.diff(v, axis=0)).max(axis=0) / (s[1] - s[0])
            coarse = np.abs(np.diff(v[::10], axis=0)).max(axis=0) / (s[10] - s[0])
            assert np.all(fine <= 1.5 * coarse + 1e-12), (phase, direction, fine, coarse)
            assert np.all(np.isfinite(v))


def test_phase_interpolation_is_periodic_and_matches_the_fourier_interpolant(small_tables):
    tables = small_tables
    M = tables.spec.phases
    base = tables.base_index()
    samples = tables.velocity[base]                      # (M, 3)
    fine = 8 * M
    phi = np.arange(fine) / fine
    coef = np.fft.rfft(samples, axis=0)                  # band-limited reference
    ref = np.fft.irfft(coef * fine / M, n=fine, axis=0)
    ps = PhaseSwimmers(tables, fine, shape_velocity=0.0)
    ps.phase[:] = phi
    got = ps.velocity(physical(tables, np.zeros((fine, 3))))
    amplitude = np.ptp(samples, axis=0)
    assert np.all(np.max(np.abs(got - ref), axis=0) < 0.02 * amplitude)
    ps1 = PhaseSwimmers(tables, 2, shape_velocity=0.0)
    ps1.phase[:] = (0.0, 1.0 - 1e-12)
    v = ps1.velocity(physical(tables, np.zeros((2, 3))))
    assert np.allclose(v[0], v[1], atol=1e-9 * np.abs(v).max())


def test_relaxation_reaches_the_new_cycle(small_tables):
    # Long after a switch the model is on the new cycle: its turning rate is that cycle's.
    tables = small_tables
    u1, u2 = np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, -1.0, 0.0]])
    ps = PhaseSwimmers(tables, 1)
    ps.reset(np.ones(1, bool), np.zeros(1), np.zeros((1, 3)), physical(tables, u1))
    ps.step(physical(tables, u2), 30.0 * max(tables.spec.relaxation))
    assert np.allclose(ps.effective, u2, atol=1e-9)
    T = tables.period[2, 0, 0]
    th = ps.pose[0, 2]
    ps.step(physical(tables, u2), 3 * T)
    ref = PhaseSwimmers(tables, 1)
    ref.reset(np.ones(1, bool), ps.phase.copy(), np.zeros((1, 3)), physical(tables, u2))
    ref.step(physical(tables, u2), 3 * T)
    assert math.isclose(ps.pose[0, 2] - th, ref.pose[0, 2], rel_tol=1e-6)


def test_a_falling_control_relaxes_with_the_falling_time(small_tables):
    # ũ relaxes exactly exponentially: up with τ (relaxation), down with the falling time;
    # falling_relaxation equal to relaxation is the symmetric model bit for bit
    tables, hold = small_tables, 0.7
    tau, fall = np.array([0.3, 0.5, 1.0]), np.array([1.2, 2.0, 4.0])
    lo, hi = np.array([[-1.0, -1.0, 0.0]]), np.array([[1.0, 1.0, 0.0]])
    for start, target, times in ((lo, hi, tau), (hi, lo, fall)):
        ps = PhaseSwimmers(tables, 1, relaxation=tau, phase_relaxation=tau,
                           falling_relaxation=fall)
        ps.reset(np.ones(1, bool), np.zeros(1), np.zeros((1, 3)), physical(tables, start))
        ps.step(physical(tables, target), hold)
        want = target + (start - target) * np.exp(-hold / times)
        np.testing.assert_allclose(ps.effective[:, :2], want[:, :2], rtol=1e-12)
        np.testing.assert_allclose(ps.effective_phase[:, :2], want[:, :2], rtol=1e-12)
    runs = []
    for falling in (None, tau):
        ps = PhaseSwimmers(tables, 2, relaxation=tau, phase_relaxation=tau,
                           falling_relaxation=falling)
        ps.reset(np.ones(2, bool), np.array([0.1, 0.6]), np.zeros((2, 3)),
                 physical(tables, np.vstack([lo, hi])))
        for u in (hi, lo, np.zeros((1, 3))):
            ps.step(physical(tables, np.repeat(u, 2, axis=0)), 1.3)
        runs.append(ps.get_state())
    for name in runs[0]:
        assert np.array_equal(runs[0][name], runs[1][name]), name


def test_same_inputs_same_outputs_bit_for_bit_and_vectorisation_invariant(small_tables):
    tables = small_tables
    rng = np.random.default_rng(3)
    n, steps = 5, 20
    controls = physical(tables, rng.uniform(-1, 1, (steps, n, 3)))
    phase0, pose0 = rng.uniform(0, 1, n), rng.normal(size=(n, 3))

    def run(order, parallel=False):
        ps = PhaseSwimmers(tables, n, parallel=parallel)
        ps.reset(np.ones(n, bool), phase0[order], pose0[order])
        for c in controls:
            ps.step(c[order], 0.5)
        return ps.get_state(), ps.fields(_sensors(tables.spec.points))["gamma"]

    (a, ga), (b, gb) = run(np.arange(n)), run(np.arange(n))
    for k in a:
        assert np.array_equal(a[k], b[k])
    assert np.array_equal(ga, gb)
    par, gpar = run(np.arange(n), parallel=True)     # threads change nothing
    for k in a:
        assert np.array_equal(a[k], par[k])
    assert np.array_equal(ga, gpar)
    # swimmers are independent: reversing their order reverses the results exactly
    rev, grev = run(np.arange(n)[::-1])
    assert np.array_equal(rev["pose"][::-1], a["pose"])
    assert np.array_equal(grev[::-1], ga)
    # a masked reset leaves the other swimmers untouched
    ps = PhaseSwimmers(tables, n)
    ps.set_state(a)
    mask = np.array([True, False, False, True, False])
    ps.reset(mask, np.zeros(n), np.zeros((n, 3)))
    assert np.array_equal(ps.pose[~mask], a["pose"][~mask])
    assert np.all(ps.pose[mask] == 0.0) and np.all(ps.t[mask] == 0.0)
    # the sensors' own contiguous table (a few nodes) gives the numbers of the full table
    all_nodes = ps.fields(np.arange(tables.spec.points))
    for sensors in (_sensors(tables.spec.points), np.array([3, 0, 7])):
        few = ps.fields(sensors)
        for k in few:
            assert np.array_equal(few[k], all_nodes[k][:, sensors]), k


def test_bad_input_names_the_parameter(small_tables):
    tables = small_tables
    ps = PhaseSwimmers(tables, 2)
    base = physical(tables, np.zeros((2, 3)))
    too_active = base.copy()
    too_active[0, 0] *= 2.0
    with pytest.raises(ValueError, match="mu_a must be in"):
        ps.step(too_active, 0.5)
    bent = base.copy()
    bent[1, 2] = 1.5
    with pytest.raises(ValueError, match="curvature must be in"):
        ps.step(bent, 0.5)
    with pytest.raises(ValueError, match="finite"):
        ps.step(np.full((2, 3), np.nan), 0.5)
    with pytest.raises(ValueError, match="shape"):
        ps.step(base[:1], 0.5)
    with pytest.raises(ValueError, match="dt"):
        ps.step(base, 0.0)
    with pytest.raises(ValueError, match="sensor_index"):
        ps.fields(np.array([tables.spec.points]))
    with pytest.raises(ValueError, match="n must be"):
        PhaseSwimmers(tables, 0)
    with pytest.raises(ValueError, match="relaxation"):
        PhaseSwimmers(tables, 1, relaxation=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="substep"):
        PhaseSwimmers(tables, 1, substep=0.0)
    with pytest.raises(ValueError, match="phase"):
        ps.reset(np.ones(2, bool), np.array([0.0, np.inf]), np.zeros((2, 3)))
    # a one-point viscosity axis: the table does not depend on Sp, any Sp is accepted
    other_sp = base.copy()
    other_sp[:, 1] = 7.0
    ps.step(other_sp, 0.5)


def test_action_map_is_the_envs():
    # physical_controls (one row per swimmer) is the documented map, and an env's
    # physical_params is its row; an action the env does not have keeps its base value.
    from flagella_gym.envs.swim import SwimEnv
    from flagella_gym.parameters import physical_controls
    env = SwimEnv(model="decoupled", actions=("activity", "asymmetry"), max_curvature=1.0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (6, 2))
    got = physical_controls(actions, env.action_names, env.base_params, env.activity_span,
                            env.viscosity_span, env.max_curvature)
    base = env.base_params
    expected = np.stack([base.mu_a * 1.5 ** actions[:, 0], np.full(6, base.sp),
                         1.0 * actions[:, 1]], axis=1)
    np.testing.assert_allclose(got, expected, rtol=1e-14)
    for a, g in zip(actions, got):
        p = env.physical_params(a)
        assert np.array_equal(g, [p.mu_a, p.sp, p.curvature])


def test_pickled_swimmers_continue_bit_for_bit_and_share_lookup_arrays(small_tables):
    import pickle
    tables = small_tables
    rng = np.random.default_rng(11)
    ps = PhaseSwimmers(tables, 3)
    ps.reset(np.ones(3, bool), rng.uniform(0, 1, 3), np.zeros((3, 3)))
    controls = physical(tables, rng.uniform(-1, 1, (10, 3, 3)))
    for c in controls[:5]:
        ps.step(c, 0.5)
    copy = pickle.loads(pickle.dumps(ps))
    for c in controls[5:]:
        ps.step(c, 0.5)
        copy.step(c, 0.5)
    for k, v in ps.get_state().items():
        assert np.array_equal(v, copy.get_state()[k])
    # models on the same tables object share the (large) derived lookup arrays
    other = PhaseSwimmers(tables, 7)
    assert other._vel is ps._vel and other._fields is ps._fields


def test_reference_predictability_gap(small_tables, monkeypatch, tmp_path):
    # The decoupled model against itself: no delay gives the same run bit for bit; a start
    # 0.01 of a period later on the cycle stays close over a few switches but is not the same.
    from flagella_gym.phase.fidelity_cases import mechanistic_path, random_controls, self_gap
    monkeypatch.setenv("FLAGELLA_GYM_CACHE", str(tmp_path))
    ctrl = random_controls(0, 4, (True, True, False))
    ref = mechanistic_path(small_tables, ctrl, snapshot=3, heading=0.5)
    assert self_gap(small_tables, ctrl, ref, delay=0.0, snapshot=3, heading=0.5) == (0.0, 0.0)
    path, heading = self_gap(small_tables, ctrl, ref, delay=0.01, snapshot=3, heading=0.5)
    assert 0.0 < path < 0.1 and 0.0 < heading < 0.2
