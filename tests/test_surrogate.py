"""The surrogate rung (``model="surrogate"``): a learned flow map on the decoupled model's RD
state, checked against the decoupled model itself (independent runs of the mechanics), its
kinematic rule on the mechanics' own shapes, its env and vector env, and its build."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from test_phase_vector_env import CHEMOTAXIS, assert_same

import flagella_gym  # noqa: F401
from flagella_gym.phase import fidelity_cases as F
from flagella_gym.simulation.driver import Simulation
from flagella_gym.simulation.limit_cycle import limit_cycle, place
from flagella_gym.surrogate import fidelity_cases as S
from flagella_gym.envs.surrogate_vector import SurrogateVectorEnv
from flagella_gym.surrogate import kernel
from flagella_gym.surrogate.spec import StaleSurrogateError, SurrogateSpec
from flagella_gym.surrogate.swimmers import SurrogateSwimmers
from flagella_gym.surrogate.weights import default_weights

ENV = "flagella_gym/Chemotaxis-v0"


@pytest.fixture(scope="module")
def weights():
    return default_weights()


def test_the_pose_rule_moves_the_decoupled_models_own_shapes_as_the_model_moves(weights):
    """Kinematics apart from learning: the decoupled model's γ every 0.1 τ over 20 τ of 2 τ
    switches, moved by the surrogate's rule, ends where the model's own trapezoid rule on
    0.01 τ sub-steps put it: within 1 % of the path and 0.02 rad."""
    spec = weights.spec
    cycle = limit_cycle("decoupled", spec.params, spec.options())
    sim = Simulation.restore(place(cycle.snapshots[3], 0.0, 0.0, 0.4))
    t0, gammas, poses = sim.t, [sim.fields()["gamma"]], [sim.pose]
    controls = F.random_controls(7, 10, (True, True, False))
    for k, (a, c, _) in enumerate(controls):
        sim.set_params(spec.point_params(a, c))
        for j in range(20):
            sim.advance(t0 + 2.0 * k + spec.step * (j + 1))
            gammas.append(sim.fields()["gamma"])
            poses.append(sim.pose)
    poses = np.array(poses)
    pose = poses[0].copy()
    net = SurrogateSwimmers(weights, 1)._net
    kernel.pose_along(np.array(gammas), pose, net)
    path = np.sum(np.hypot(*np.diff(poses[::20, :2], axis=0).T))
    assert np.hypot(*(pose[:2] - poses[-1, :2])) < 0.01 * path
    assert abs(pose[2] - poses[-1, 2]) < 0.02


def test_on_a_constant_control_the_surrogate_keeps_the_decoupled_cycle(weights):
    """Off every training hold: a cell centre held 8 periods from the decoupled cycle's own
    snapshot -- mean speed within 2 %, turning rate within 0.002 rad/τ and γ at the sensors
    R² ≥ 0.98 against the decoupled model run beside it."""
    r = S.constant_case(weights, np.array([0.125, 0.625, 0.0]))
    assert r["speed_rel_err"] < 0.02
    assert r["turn_rate_err"] < 0.002
    assert abs(r["turn_rate"]) > 0.02            # the asymmetry turns it: a real comparison
    assert r["gamma_r2"] >= 0.98


def test_under_random_switches_the_surrogate_follows_the_decoupled_path(weights):
    """Held-out bench sequences (seeds from 1000; training starts at 20000), 2 τ holds over
    40 τ: the median end error is within 10 % of the path and the median heading error within
    0.2 rad, where the phase rung's is larger on the same sequences (the transient it lacks)."""
    from flagella_gym.bench.fidelity import sequence_start
    from flagella_gym.phase.cache import default_tables
    tables = default_tables()
    seeds = [1000, 1001, 1002, 1003]
    controls = np.stack([F.random_controls(s, 20, (True, True, False)) for s in seeds])
    starts = [sequence_start(s) for s in seeds]
    paths = S.surrogate_paths(weights, controls, 2.0, np.array([k for k, _ in starts]),
                              np.array([h for _, h in starts]))
    gaps, phase_gaps = [], []
    for ctrl, (snap, heading), path in zip(controls, starts, paths):
        ref = F.mechanistic_path(tables, ctrl, hold=2.0, snapshot=snap, heading=heading)
        gaps.append(F.path_gap(path, ref))
        phase = F.phase_path(tables, ctrl, hold=2.0, snapshot=snap, heading=heading)
        phase_gaps.append(F.path_gap(phase, ref))
    gaps, phase_gaps = np.array(gaps), np.array(phase_gaps)
    assert np.median(gaps[:, 0]) < 0.10 and np.median(gaps[:, 1]) < 0.2
    assert np.median(gaps[:, 0]) < np.median(phase_gaps[:, 0])


def test_reset_starts_on_the_decoupled_rungs_snapshot_and_pose(weights):
    """One seed, one start: the pose of the decoupled rung's reset, and the sensed γ its
    snapshot's state projected on the surrogate's basis (computed here by hand)."""
    surrogate = gym.make(ENV, model="surrogate").unwrapped
    decoupled = gym.make(ENV, model="decoupled").unwrapped
    obs, info = surrogate.reset(seed=11)
    _, info_d = decoupled.reset(seed=11)
    np.testing.assert_array_equal(info["head_position"], info_d["head_position"])
    assert info["heading"] == info_d["heading"]
    y = decoupled.simulation.state[0]
    projected = weights.mean + weights.scale * ((((y - weights.mean) / weights.scale)
                                                 @ weights.basis.T) @ weights.basis)
    sensors = surrogate._sensor_index
    np.testing.assert_allclose(obs[:sensors.size], projected[0::3][sensors] / 2.0, atol=1e-6)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_the_vector_env_is_sync_vector_env_over_single_envs_bit_for_bit(mode):
    """gym.make_vec(model="surrogate") against SyncVectorEnv over single surrogate envs: the
    same observations, rewards, ends and infos through several episode ends."""
    kw = dict(CHEMOTAXIS, model="surrogate")
    n = 4
    vec = gym.make_vec(ENV, num_envs=n, autoreset_mode=mode, **kw)
    sync = SyncVectorEnv([lambda: gym.make(ENV, **kw) for _ in range(n)], autoreset_mode=mode)
    assert isinstance(vec, SurrogateVectorEnv)
    for got, want in zip(vec.reset(seed=11), sync.reset(seed=11)):
        assert_same(got, want)
    rng = np.random.default_rng(2)
    ended = np.zeros(n, int)
    for _ in range(40):
        actions = rng.uniform(-1.2, 1.2, vec.action_space.shape).astype(np.float32)
        got, want = vec.step(actions), sync.step(actions)
        for g, w, name in zip(got, want, ("obs", "reward", "terminated", "truncated", "info")):
            assert_same(g, w, name)
        ended += got[2] | got[3]
    assert ended.min() >= 2


def test_the_parallel_kernel_and_the_batch_do_not_change_a_swimmer():
    """One swimmer alone and the same swimmer among 300 on all numba threads (blocks of 16
    with others at other controls, and rows that drop out of the blocks while their episodes
    restart, ends at step 6 with max_time 3 τ): the same numbers."""
    one = SurrogateVectorEnv(ENV, 1, parallel=False, model="surrogate", max_time=3.0)
    many = SurrogateVectorEnv(ENV, 300, parallel=True, model="surrogate", max_time=3.0)
    many.reset(seed=[7] + list(range(100, 399)))
    one.reset(seed=7)
    rng = np.random.default_rng(5)
    for _ in range(10):
        actions = rng.uniform(-1, 1, many.action_space.shape).astype(np.float32)
        a, b = one.step(actions[:1]), many.step(actions)
        assert np.array_equal(a[0][0], b[0][0]) and a[1][0] == b[1][0]
        assert np.array_equal(a[4]["head_position"][0], b[4]["head_position"][0])


def test_the_kernels_layers_are_float32_layers_summed_in_input_order():
    """The network's compiled layer against numpy's float32 arithmetic one input at a time
    (bit for bit: the unrolled sums keep the order), and its SiLU against float64 (within
    1.5 float32 ulps of max(|SiLU|, 1), over every float32 scale that matters)."""
    rng = np.random.default_rng(11)
    for n_in, n_out in ((26, 160), (160, 24), (5, 7)):
        x = rng.standard_normal((6, n_in)).astype(np.float32)
        w = rng.standard_normal((n_in, n_out)).astype(np.float32)
        b = rng.standard_normal(n_out).astype(np.float32)
        expected = np.broadcast_to(b, (6, n_out)).copy()
        for i in range(n_in):
            expected = expected + w[i] * x[:, i:i + 1]
        out = np.empty((6, n_out), np.float32)
        kernel._dense(x, w, b, out)
        assert np.array_equal(out, expected)
    v = np.concatenate([np.linspace(-200, 200, 200001), [0.0, 1e-30, -1e-30]]).astype(np.float32)
    out = v.copy()[None]
    kernel._silu(out)
    exact = v.astype(float) / (1.0 + np.exp(-v.astype(float)))
    unit = np.spacing(np.maximum(np.abs(exact), 1.0).astype(np.float32))
    assert np.all(np.isfinite(out)) and np.max(np.abs(out[0] - exact) / unit) < 1.5


def test_a_snapshot_continues_identically(weights):
    """Pickled mid-episode (the Swimmer's snapshot), the env steps on as the original does."""
    env = gym.make(ENV, model="surrogate").unwrapped
    env.reset(seed=2)
    for a in ((0.5, -0.2), (-1.0, 1.0)):
        env.step(np.array(a))
    copy = pickle.loads(pickle.dumps(env))
    for a in ((0.3, 0.3), (1.0, -1.0)):
        o1, r1, *_ = env.step(np.array(a))
        o2, r2, *_ = copy.step(np.array(a))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


def test_envs_the_surrogate_was_not_trained_for_are_refused_with_the_command():
    """A wider activity span, another swimmer or a control interval off the map's step: a
    ValueError naming the parameter (and, for the weights, the command that builds them)."""
    with pytest.raises(ValueError, match=r"activity_span=2.0 \(trained up to 1.5\).*"
                                         r"surrogate-build"):
        gym.make(ENV, model="surrogate", activity_span=2.0)
    params = flagella_gym.parameters.default_swimmer_params().replace(mu_a=2500.0)
    with pytest.raises(StaleSurrogateError, match="params="):
        gym.make(ENV, model="surrogate", params=params)
    with pytest.raises(ValueError, match=r"control_interval must be a whole multiple of 0.1"):
        gym.make(ENV, model="surrogate", control_interval=0.25)
    # a narrower span is a part of the trained range: served
    gym.make(ENV, model="surrogate", activity_span=1.2, max_curvature=0.5).reset(seed=0)


def test_a_spec_refuses_holds_off_its_step_and_a_key_names_the_data():
    with pytest.raises(ValueError, match="holds must be positive multiples of step=0.1"):
        SurrogateSpec(holds=(0.25,))
    with pytest.raises(ValueError, match="validation must be"):
        SurrogateSpec(sequences=5, validation=5)
    base = SurrogateSpec()
    assert SurrogateSpec(width=64).data_key() == base.data_key()     # same data, other map
    assert SurrogateSpec(width=64).key() != base.key()
    assert SurrogateSpec(duration=50.0).data_key() != base.data_key()
    assert SurrogateSpec.from_dict(base.as_dict()) == base


def test_switch_data_resumes_and_training_is_reproducible(tmp_path):
    """The build's parts on a tiny spec: the data's first state is the cycle's snapshot and its
    poses the decoupled model's own; a second generation computes nothing; two trainings give
    the same weights bit for bit, and the swimmers they make start on the snapshots."""
    from flagella_gym.surrogate.switch_data import generate_switch_data, load_sequences
    from flagella_gym.surrogate.training import train_surrogate
    spec = SurrogateSpec(sequences=3, validation=1, duration=2.0, holds=(1.0,),
                         iterations=6, rollout=((2, 0.5), (3, 1.0)), latent=6, width=8)
    store = str(tmp_path / "store")
    first = generate_switch_data(spec, store, log=lambda *_: None)
    again = generate_switch_data(spec, store, log=lambda *_: None)
    assert (first["computed"], again["computed"], first["failed"]) == (3, 0, 0)
    data = load_sequences(spec, store, spec.training_seeds())
    assert len(data) == 2 and data[0]["y"].shape == (21, 3 * spec.points)
    cycle = limit_cycle("decoupled", spec.params, spec.options())
    from flagella_gym.surrogate.switch_data import sequence_controls
    hold, snap, heading, ctrl = sequence_controls(spec, spec.first_seed)
    np.testing.assert_array_equal(data[0]["y"][0], cycle.snapshots[snap].y.astype(np.float32))
    sim = Simulation.restore(place(cycle.snapshots[snap], 0.0, 0.0, heading))
    sim.set_params(spec.point_params(*ctrl[0]))
    sim.advance(sim.t + 1.0)
    np.testing.assert_allclose(data[0]["pose"][10], sim.pose, atol=1e-9)
    starts = np.array([s.y for s in cycle.snapshots])
    w1 = train_surrogate(spec, data, starts, log=lambda *_: None)
    w2 = train_surrogate(spec, data, starts, log=lambda *_: None)
    for a, b in zip(w1.weights + w1.biases, w2.weights + w2.biases):
        np.testing.assert_array_equal(a, b)
    path = tmp_path / "w.npz"
    w1.save(path)
    from flagella_gym.surrogate.weights import load_weights
    back = load_weights(path, spec)
    np.testing.assert_array_equal(back.start, w1.start)
    with pytest.raises(StaleSurrogateError, match="another spec"):
        load_weights(path, SurrogateSpec())


def test_a_built_surrogate_is_served_and_bad_holds_are_refused(weights, tmp_path):
    """use_weights(FILE) serves a surrogate built for other spans (here the shipped arrays
    under a spec with activity_span 2, so the refused env is made); a NaN or off-step hold of
    an active swimmer is refused, an inactive swimmer's hold is not read."""
    import dataclasses

    from flagella_gym.rungs.surrogate import use_weights
    wide = dataclasses.replace(weights, spec=dataclasses.replace(weights.spec,
                                                                 activity_span=2.0))
    path = tmp_path / "wide.npz"
    wide.save(path)
    try:
        use_weights(str(path))
        env = gym.make(ENV, model="surrogate", activity_span=2.0)
        env.reset(seed=0)
        env.step(np.array([1.0, 0.0]))
    finally:
        use_weights(None)
    with pytest.raises(ValueError, match="activity_span"):
        gym.make(ENV, model="surrogate", activity_span=2.0)
    sw = SurrogateSwimmers(weights, 2)
    controls = S.physical(weights, np.zeros((2, 2)))
    for dt in (np.array([np.nan, 0.5]), np.array([0.25, 0.5])):
        with pytest.raises(ValueError, match="dt must be a whole multiple"):
            sw.step(controls, dt)
    sw.step(controls, np.array([np.nan, 0.5]), active=np.array([False, True]))
    np.testing.assert_array_equal(sw.t, [0.0, 0.5])


def test_a_failed_sequence_is_computed_again(tmp_path):
    """A record that says a sequence failed does not count as done: the next generation
    computes it (and only it)."""
    from flagella_gym.surrogate.switch_data import _sequence_id, generate_switch_data
    from flagella_gym.sweeps.store import SweepStore
    spec = SurrogateSpec(sequences=2, validation=1, duration=1.0, holds=(0.5,),
                         rollout=((2, 1.0),))
    store = str(tmp_path / "store")
    SweepStore(store).write_record({"run_id": _sequence_id(spec, spec.first_seed),
                                    "status": "failed", "failure_reason": "killed"})
    out = generate_switch_data(spec, store, log=lambda *_: None)
    assert (out["computed"], out["failed"]) == (2, 0)
    assert generate_switch_data(spec, store, log=lambda *_: None)["computed"] == 0


def test_evaluate_on_the_surrogate_plays_the_same_episodes_as_the_env(capsys):
    """`evaluate --model surrogate --episodes 2 --seed 10000 --json`: the shipped policy's row
    is what its two episodes on gym.make(model="surrogate") give, played here by hand; info
    and head_state() name the head as on every rung."""
    import json

    from flagella_gym.agents.training import SHIPPED_POLICY, policy_config
    from flagella_gym.cli import main
    from stable_baselines3 import PPO
    assert main(["evaluate", "--model", "surrogate", "--episodes", "2", "--seed", "10000",
                 "--json"]) == 0
    table = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    config = policy_config(SHIPPED_POLICY)
    policy = PPO.load(SHIPPED_POLICY, device="cpu")
    env = gym.make(config.env_id, **dict(config.env_kwargs, model="surrogate"))
    returns = []
    for seed in (10000, 10001):
        obs, info = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, reward, term, trunc, info = env.step(policy.predict(obs, deterministic=True)[0])
            total, done = total + reward, term or trunc
        state = env.unwrapped.head_state()
        np.testing.assert_array_equal(info["head_position"], state["head"])
        assert info["heading"] == state["heading"]
        returns.append(total)
    assert table["shipped"]["episodes"] == 2
    assert table["shipped"]["mean_return"] == pytest.approx(np.mean(returns), rel=1e-12)
