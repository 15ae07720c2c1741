"""The free swimmer (chemoEH and decoupled) against the paper and MODEL.md's measurements."""

import pickle

import numpy as np
import pytest

from flagella_gym.analysis import r_squared
from flagella_gym.analysis.summary import mode_of
from flagella_gym.analysis.swimming import force_balance, swimming_measures
from flagella_gym.parameters import SwimmerParams, preset
from flagella_gym.physics.stability import activity_for_epsilon
from flagella_gym.simulation import Simulation, simulate


def test_chemoeh_beat_equals_rd_in_the_decoupling_region(bull_swimmers):
    ds = bull_swimmers["chemoeh", 0.0]
    assert ds.attrs["status"] == "completed"
    assert r_squared(mode_of(bull_swimmers["rd"]).mode, mode_of(ds).mode) >= 0.99
    # Paper: Ĥ = 3.4e-4 at the bull-sperm set, Sp = 1.
    assert swimming_measures(ds)["decoupling_ratio"] == pytest.approx(3.4e-4, rel=1.0)


def test_bull_sperm_swims_head_first_at_the_measured_speed(bull_swimmers):
    m = swimming_measures(bull_swimmers["chemoeh", 0.0])
    # MODEL.md, independent implementation: v^h = 0.0266 L/τ head first, q = 6.16.
    assert m["head_first"]  # opposite to the base-to-tip wave
    assert m["head_velocity"] == pytest.approx(0.0266, rel=0.03)
    assert m["wavenumber"] == pytest.approx(6.16, rel=0.05)
    assert abs(m["path_curvature"]) < 0.05  # C = 0: straight on average


def test_static_curvature_turns_the_swimmer(bull_swimmers):
    for model in ("chemoeh", "decoupled"):
        straight = swimming_measures(bull_swimmers[model, 0.0])
        curved = swimming_measures(bull_swimmers[model, 0.2])
        assert abs(curved["path_curvature"]) > 20 * abs(straight["path_curvature"])
    signs = {np.sign(swimming_measures(bull_swimmers[m, 0.2])["heading_drift"])
             for m in ("chemoeh", "decoupled")}
    assert len(signs) == 1  # both models turn the same way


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


def test_flagellum_keeps_its_length(bull_swimmers):
    # The shape is built from tangent angles (length 1 by construction); the test is that the
    # computed base motion moves it inextensibly: ∂s u_t − θ_s u_n = 0 for the velocity field.
    ds = bull_swimmers["chemoeh", 0.0].sel(time=slice(30, None))
    t = ds["time"].values
    ux = np.gradient(ds["x"].values, t, axis=0)
    uy = np.gradient(ds["y"].values, t, axis=0)
    theta = ds["theta"].values
    ut = ux * np.cos(theta) + uy * np.sin(theta)
    un = -ux * np.sin(theta) + uy * np.cos(theta)
    s = ds["s"].values
    stretch = np.gradient(ut, s, axis=1) - np.gradient(theta, s, axis=1) * un
    assert np.abs(stretch[10:-10]).max() < 2e-2 * np.abs(un[10:-10]).max() / (s[1] - s[0])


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
    """μ = 100, μa = 2800 (MODEL.md: Ĥ 2.6e-4, 0.021, 0.15; v^h 0.0265, 0.0262, 0.0248)."""
    measures = [swimming_measures(simulate(
        "chemoeh", SwimmerParams(mu=100.0, mu_a=2800.0, eta=0.34, zeta=0.6, sp=sp), 60.0))
        for sp in (1.0, 3.0, 5.0)]
    h = [m["decoupling_ratio"] for m in measures]
    v = [m["head_velocity"] for m in measures]
    assert h[0] < h[1] < h[2]
    assert v[0] > v[1] > v[2]
    assert h[0] == pytest.approx(2.6e-4, rel=0.2) and h[1] == pytest.approx(0.021, rel=0.2)
    assert h[1] < 0.05 < h[2]  # the 5 % line lies between Sp 3 and 5
    assert v == pytest.approx([0.0265, 0.0262, 0.0248], rel=0.03)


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
    from flagella_gym.physics.decoupled import rigid_body_velocity, rigid_body_velocity_one
    params = SwimmerParams(**preset("bull-sperm").as_dict(), sp=sp)
    s = np.linspace(0.0, 1.0, 41)
    gamma = 1.2 * np.sin(6.0 * s + 0.3) + 0.4 * s
    gamma_t = 5.0 * np.cos(6.0 * s - 1.0)
    u, omega = rigid_body_velocity(gamma[None], gamma_t[None], np.array([theta0]), params)
    np.testing.assert_allclose(rigid_body_velocity_one(gamma, gamma_t, theta0, params),
                               [u[0, 0], u[0, 1], omega[0]], rtol=1e-12, atol=1e-14)
