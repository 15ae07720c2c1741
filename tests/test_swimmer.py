"""The free swimmer (chemoEH and decoupled) against the paper and docs/model.md's measurements."""

import math
import pickle

import numpy as np
import pytest

from flagella_gym.analysis import r_squared
from flagella_gym.analysis.summary import mode_of
from flagella_gym.analysis.swimming import force_balance, swimming_measures
from flagella_gym.parameters import SwimmerParams, preset
from flagella_gym.physics.rigid_body import (BALANCE_LANES, _cos_sin, balance_block, body_vector,
                                             rigid_body_velocity, rigid_body_velocity_one)
from flagella_gym.physics.stability import activity_for_epsilon
from flagella_gym.simulation import Simulation, simulate

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("bull-swimmers")


def test_chemoeh_beat_equals_rd_in_the_decoupling_region(bull_swimmers):
    ds = bull_swimmers["chemoeh", 0.0]
    assert ds.attrs["status"] == "completed"
    assert r_squared(mode_of(bull_swimmers["rd"]).mode, mode_of(ds).mode) >= 0.99
    # Paper: Ĥ = 3.4e-4 at the bull-sperm set, Sp = 1 (two digits; its run length and
    # window are not given); docs/model.md's independent implementation: 3.55e-4 (101 points, IDA).
    h = swimming_measures(ds)["decoupling_ratio"]
    assert h == pytest.approx(3.4e-4, rel=0.1)
    assert h == pytest.approx(3.55e-4, rel=0.05)


def test_bull_sperm_swims_head_first_at_the_measured_speed(bull_swimmers):
    m = swimming_measures(bull_swimmers["chemoeh", 0.0])
    # docs/model.md, independent implementation: v^h = 0.0266 L/τ head first, q = 6.16.
    assert m["head_first"]  # opposite to the base-to-tip wave
    assert m["head_velocity"] == pytest.approx(0.0266, rel=0.03)
    assert m["wavenumber"] == pytest.approx(6.16, rel=0.05)
    assert abs(m["path_curvature"]) < 0.05  # C = 0: straight on average


def _spheroid_coefficients(major, minor):
    """(c_T, c_N, c_Ω) of a prolate spheroid (docs/model.md)."""
    e = math.sqrt(1.0 - (minor / major) ** 2)
    ell = math.log((1 + e) / (1 - e))
    return (8 * e**3 / (3 * (-2 * e + (1 + e * e) * ell)),
            16 * e**3 / (3 * (2 * e + (3 * e * e - 1) * ell)),
            4 * e**3 * (2 - e * e) / (3 * (1 - e * e) * (-2 * e + (1 + e * e) * ell)))


def _rotation_rate(gamma, gamma_t, s, p):
    """Ω (rad/τ) of a free swimmer whose head-frame beat is γ (m,), γ_t (m,): zero force and
    torque under RFT (ξt = ξn/2) plus the head's drag, written here from docs/model.md alone."""
    h = s[1] - s[0]
    weights = np.full(len(s), h)
    weights[[0, -1]] = h / 2

    def cumulative(f):
        out = np.zeros_like(f)
        out[1:] = np.cumsum(0.5 * h * (f[1:] + f[:-1]), axis=0)
        return out
    tan = np.stack([np.cos(gamma), np.sin(gamma)], -1)
    nor = np.stack([-tan[:, 1], tan[:, 0]], -1)
    arm = cumulative(tan)                                    # r(s) - r(0)
    sp4 = p.sp ** 4
    c_t, c_n, c_r = _spheroid_coefficients(p.head_major, p.head_minor)
    log_factor = math.log(1 / p.flagellum_radius)
    eps = p.head_major
    drag_t, drag_n = 1.5 * eps * log_factor * c_t * sp4, 1.5 * eps * log_factor * c_n * sp4
    drag_r = 2 * eps * p.head_minor ** 2 * log_factor * c_r * sp4

    def load(u, u_head, omega):
        """Total force (2,) and torque about the base for point velocities u (m, 2)."""
        f = -sp4 * ((u * nor).sum(-1)[:, None] * nor + 0.5 * (u * tan).sum(-1)[:, None] * tan)
        f_head = -np.array([drag_t * u_head[0], drag_n * u_head[1]])   # head axis along x
        torque = (weights * (arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0])).sum()
        torque += -eps * f_head[1] - drag_r * omega                     # head centre at (−ε, 0)
        return np.r_[(weights[:, None] * f).sum(0) + f_head, torque]
    rigid = [load(np.broadcast_to([1.0, 0.0], arm.shape), np.array([1.0, 0.0]), 0.0),
             load(np.broadcast_to([0.0, 1.0], arm.shape), np.array([0.0, 1.0]), 0.0),
             load(np.stack([-arm[:, 1], arm[:, 0]], -1), np.array([0.0, -eps]), 1.0)]
    beat = load(cumulative(gamma_t[:, None] * nor), np.zeros(2), 0.0)
    return np.linalg.solve(np.column_stack(rigid), -beat)[2]


def test_static_curvature_turns_the_swimmer_at_the_rft_rate(bull_swimmers):
    """C = 0.2: the decoupled swimmer's heading drifts at the mean over whole beats of the
    rotation rate that zero force and torque give for its beat (computed independently here);
    chemoEH, in the decoupling region, within 5 % of it; the same sense, clockwise."""
    ds = bull_swimmers["decoupled", 0.2]
    m = swimming_measures(ds)
    t = ds["time"].values
    window = ds.isel(time=np.flatnonzero(t >= t[-1] - m["beats_analysed"] * m["period"] - 1e-9))
    params = SwimmerParams(**preset("bull-sperm", curvature=0.2).as_dict(), sp=1.0)
    omega = [_rotation_rate(g, g_t, ds["s"].values, params)
             for g, g_t in zip(window["gamma"].values, window["shear_rate"].values)]
    tw = window["time"].values
    expected = np.trapezoid(omega, tw) / (tw[-1] - tw[0])
    assert expected < -0.005                                  # it turns, clockwise
    assert m["heading_drift"] == pytest.approx(expected, rel=1e-6)
    full = swimming_measures(bull_swimmers["chemoeh", 0.2])["heading_drift"]
    assert full == pytest.approx(expected, rel=0.05)
    straight = swimming_measures(bull_swimmers["chemoeh", 0.0])["heading_drift"]
    # The symmetric swimmer's drift is numerical: 1.1e-4 /τ at rtol 1e-8, 1.7e-4 (IDA windows)
    # and 2.05e-4 (stiff decay) at the default rtol, against 0.010 /τ at C = 0.2.
    assert abs(straight) < 0.03 * abs(expected)


def test_turning_direction_flips_with_curvature():
    drift = {}
    for c in (0.3, -0.3):
        params = SwimmerParams(**preset("bull-sperm", curvature=c).as_dict())
        drift[c] = swimming_measures(simulate("decoupled", params, 40.0))["heading_drift"]
    assert drift[0.3] == pytest.approx(-drift[-0.3], rel=0.05)
    assert drift[0.3] < 0  # convention: C > 0 turns clockwise (θ0 decreases)


def test_decoupled_matches_chemoeh_at_sp_1(bull_swimmers):
    for c in (0.0, 0.2):
        full = swimming_measures(bull_swimmers["chemoeh", c])
        cheap = swimming_measures(bull_swimmers["decoupled", c])
        assert cheap["distance_per_beat"] == pytest.approx(full["distance_per_beat"], rel=0.1)
    assert (np.sign(swimming_measures(bull_swimmers["decoupled", 0.2])["heading_drift"])
            == np.sign(swimming_measures(bull_swimmers["chemoeh", 0.2])["heading_drift"]))


def _balance_percentiles(ds):
    force, torque = force_balance(ds)
    return np.percentile(force[1:-1], 90), np.percentile(torque[1:-1], 90)


def test_free_swimmer_has_zero_total_force_and_torque(bull_swimmers):
    # Velocities are finite differences of saved shapes; while a motor front passes a node
    # γ_t changes within ~1e-4 τ, which they cannot follow: judge the bulk of times.
    force, torque = _balance_percentiles(bull_swimmers["chemoeh", 0.2].sel(time=slice(30, None)))
    assert force < 1e-2 and torque < 1e-2


def test_decoupled_balance_converges_with_the_check_resolution():
    params = SwimmerParams(**preset("bull-sperm", curvature=0.2).as_dict())
    coarse, fine = (_balance_percentiles(simulate("decoupled", params, 12.0, save_every=dt)
                                         .sel(time=slice(6, None))) for dt in (0.01, 0.002))
    assert fine[0] < 5e-3 and fine[1] < 5e-3
    assert fine[0] < 0.25 * coarse[0] and fine[1] < 0.25 * coarse[1]


def test_internal_forces_move_the_flagellum_inextensibly(bull_swimmers):
    """The velocity that the internal forces give through RFT, u_n = (N_s + T θ_s)/Sp⁴ and
    u_t = 2 (T_s − N θ_s)/Sp⁴, satisfies ∂s u_t − θ_s u_n = 0 (docs/model.md): the tension
    equation holds on the saved N, T, θ, to the finite differences' error (a sign flip in
    the tension's coupling leaves a residual ~5× the terms)."""
    ds = bull_swimmers["chemoeh", 0.0].sel(time=slice(30, None))
    s = ds["s"].values
    theta, normal, tension = ds["theta"].values, ds["N"].values, ds["T"].values

    def d_ds(f):
        return np.gradient(f, s, axis=1, edge_order=2)
    sp4 = float(ds.attrs["sp"]) ** 4
    u_n = (d_ds(normal) + tension * d_ds(theta)) / sp4
    u_t = 2.0 * (d_ds(tension) - normal * d_ds(theta)) / sp4
    stretch = d_ds(u_t) - d_ds(theta) * u_n
    scale = np.abs(d_ds(u_t)) + np.abs(d_ds(theta) * u_n)
    inner = slice(2, -2)
    assert np.percentile(np.abs(stretch[:, inner]), 90) < 0.03 * np.percentile(scale[:, inner], 90)


def test_standing_wave_near_onset_does_not_swim():
    eps_params = dict(mu=100.0, eta=0.14, zeta=0.3)
    near = SwimmerParams(**eps_params, mu_a=activity_for_epsilon(0.1, **eps_params))
    far = SwimmerParams(**eps_params, mu_a=2500.0)  # ε ≈ 0.96, travelling wave
    def efficiency(params):  # v^h / (ω A²): swimming per beat amplitude squared
        ds = simulate("decoupled", params, 60.0)
        m = swimming_measures(ds)
        amp = np.abs(mode_of(ds).mode).max()
        return m["head_velocity"] / (2 * np.pi * m["beat_frequency"] * amp**2)
    assert efficiency(near) < 0.1 * efficiency(far)


def test_chunks_parameter_changes_and_snapshots():
    params = SwimmerParams(**preset("bull-sperm").as_dict())
    one = Simulation("chemoeh", params)
    one.advance(3.0)
    chunked = Simulation("chemoeh", params)
    for t in (0.7, 1.5, 2.2, 3.0):
        chunked.advance(t)
    np.testing.assert_array_equal(one.state[0], chunked.state[0])

    snap = pickle.loads(pickle.dumps(one.snapshot()))
    restored = Simulation.restore(snap)
    one.advance(5.0)
    restored.advance(5.0)
    np.testing.assert_array_equal(restored.state[0], one.state[0])

    # change Sp between chunks: the state stays, forces follow the new viscosity
    one.set_params(params.replace(sp=3.0))
    one.advance(6.0)
    assert one.params.sp == 3.0 and np.isfinite(one.state[0]).all()


def test_swimmer_viscosity_trend():
    """The paper's Fig. 5 at μ = 100, μa = 2800: inside the decoupling region and past it.

    Sp 1, 3, 5 against the independent implementation (docs/model.md §9: Ĥ 2.6e-4, 0.021, 0.15;
    v^h 0.0265, 0.0262, 0.0248); Sp 8, beyond the 5 % line, against the paper's text: the
    wavelength halves (q ≈ 4π against ≈ 2π inside) and the speed collapses."""
    measures = [swimming_measures(simulate(
        "chemoeh", SwimmerParams(mu=100.0, mu_a=2800.0, eta=0.34, zeta=0.6, sp=sp), 60.0))
        for sp in (1.0, 3.0, 5.0, 8.0)]
    h = [m["decoupling_ratio"] for m in measures]
    v = [m["head_velocity"] for m in measures]
    q = [m["wavenumber"] for m in measures]
    assert h[0] < h[1] < h[2] < h[3]
    assert v[0] > v[1] > v[2] > v[3]
    assert h[0] == pytest.approx(2.6e-4, rel=0.2) and h[1] == pytest.approx(0.021, rel=0.2)
    assert h[1] < 0.05 < h[2]  # the 5 % line lies between Sp 3 and 5
    assert v[:3] == pytest.approx([0.0265, 0.0262, 0.0248], rel=0.03)
    # past the line: a wave of about L/2 (q ≈ 4π) where inside it was about L (q ≈ 2π) ...
    assert q[3] == pytest.approx(4 * math.pi, rel=0.15) and q[0] < 1.4 * 2 * math.pi
    # ... and "a catastrophic reduction of swimming speed"
    assert v[3] < 0.3 * v[0]


def test_chemoeh_pose_is_base_point_and_head_angle():
    params = SwimmerParams(**preset("bull-sperm").as_dict())
    sim = Simulation("chemoeh", params, pose=(1.0, -2.0, 0.5))
    np.testing.assert_allclose(sim.pose, [1.0, -2.0, 0.5])
    sim.advance(1.0)
    f = sim.fields()
    np.testing.assert_allclose(sim.pose, [f["x0"], f["y0"], f["theta0"]])
    assert f["theta"][0] == pytest.approx(sim.pose[2])


@pytest.mark.parametrize("sp, theta0", [(1.0, 0.0), (3.0, 0.7)])
def test_compiled_rigid_body_velocity_matches_the_vectorised_balance(sp, theta0):
    """The driver's compiled per-shape solve against the numpy one used for saved runs."""
    params = SwimmerParams(**preset("bull-sperm").as_dict(), sp=sp)
    s = np.linspace(0.0, 1.0, 41)
    gamma = 1.2 * np.sin(6.0 * s + 0.3) + 0.4 * s
    gamma_t = 5.0 * np.cos(6.0 * s - 1.0)
    u, omega = rigid_body_velocity(gamma[None], gamma_t[None], np.array([theta0]), params)
    np.testing.assert_allclose(rigid_body_velocity_one(gamma, gamma_t, theta0, params),
                               [u[0, 0], u[0, 1], omega[0]], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("sp", [1.0, 3.0])
def test_the_block_balance_is_the_vectorised_balance_per_swimmer(sp):
    """The surrogate's balance across 16 swimmers (rearranged sums, tangents by arithmetic)
    against the numpy reference on each: head frame, shapes of several radians and a sharp kink
    (a whole turn between two nodes); and a swimmer's numbers do not depend on its column."""
    params = SwimmerParams(**preset("bull-sperm").as_dict(), sp=sp)
    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 1.0, 51)
    gamma = np.stack([a * np.sin(q * s + ph) + b * s for a, q, ph, b in
                      rng.uniform([0.2, 2, 0, -2], [3, 12, 6.3, 2], (BALANCE_LANES, 4))], 1)
    gamma[30:, 5] += 2 * np.pi                  # a whole turn between two nodes
    gamma_t = rng.normal(0, 5, gamma.shape)
    out = np.empty((3, BALANCE_LANES))
    balance_block(gamma, gamma_t, body_vector(params), out)
    u, omega = rigid_body_velocity(gamma.T, gamma_t.T, np.zeros(BALANCE_LANES), params)
    np.testing.assert_allclose(out, np.vstack([u.T, omega]), rtol=1e-11, atol=1e-13)
    order = rng.permutation(BALANCE_LANES)
    shuffled = np.empty_like(out)
    balance_block(gamma[:, order].copy(), gamma_t[:, order].copy(), body_vector(params),
                  shuffled)
    assert np.array_equal(shuffled, out[:, order])


def test_the_block_balances_tangents_are_libms_to_rounding():
    """cos and sin by arithmetic (so that the block's loops vectorise) against libm, over
    ±40 rad."""
    theta = np.linspace(-40.0, 40.0, 20001)
    c, s = np.array([_cos_sin(t) for t in theta]).T
    assert np.max(np.abs(c - np.cos(theta))) < 2e-15
    assert np.max(np.abs(s - np.sin(theta))) < 2e-15
