"""The phase rung's vector env: SyncVectorEnv over single phase envs, bit for bit, stepped as
arrays; its checkers and the SB3 adapter."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import flagella_gym  # noqa: F401  (registers the ids)
from flagella_gym.envs.phase_vector import PhaseVectorEnv


def assert_same(a, b, path="") -> None:
    """Equal values, dtypes and keys, recursively (dicts, object arrays of arrays)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            assert_same(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert b.dtype == object and len(a) == len(b), path
        for x, y in zip(a, b):
            assert (x is None) == (y is None), path
            if x is not None:
                assert_same(x, y, path)
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype, (path, a.dtype, b.dtype)
        assert np.array_equal(a, b), (path, a, b)


# sources close enough that episodes end at different steps (success, time limit)
CHEMOTAXIS = dict(model="phase", max_time=8.0, control_interval=0.5, source_distance=(0.5, 0.62),
                  source_radius=0.57,
                  sensing_noise=0.1, observe_motors=True)


def _pair(env_id: str, n: int, mode: AutoresetMode, **kw):
    vec = gym.make_vec(env_id, num_envs=n, autoreset_mode=mode, **kw)
    sync = SyncVectorEnv([lambda: gym.make(env_id, **kw) for _ in range(n)],
                         autoreset_mode=mode)
    return vec, sync


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id, kw", [
    ("flagella_gym/Chemotaxis-v0", CHEMOTAXIS),
    ("flagella_gym/Swim-v0", dict(model="phase", max_time=4.0, task="speed", energy_cost=0.1,
                                  actions=("activity", "asymmetry"), control_interval=0.3)),
    ("flagella_gym/Swim-v0", dict(model="phase", max_time=4.0, task="speed",
                                  target_speed=(0.005, 0.025), actions=("viscosity",),
                                  viscosity_span=8.0, control_interval=0.5)),
])
def test_vector_env_equals_sync_vector_env_across_autoresets(env_id, kw, mode):
    n = 5
    vec, sync = _pair(env_id, n, mode, **kw)
    assert isinstance(vec, PhaseVectorEnv)
    assert vec.single_observation_space == sync.single_observation_space
    assert vec.action_space == sync.action_space
    for got, want in zip(vec.reset(seed=11), sync.reset(seed=11)):
        assert_same(got, want)
    rng = np.random.default_rng(2)
    ended = np.zeros(n, int)
    for k in range(40):
        actions = rng.uniform(-1.2, 1.2, vec.action_space.shape).astype(np.float32)
        if k % 4 == 1:
            actions[0] = 0.0   # an unchanged action keeps the swimmer's controls
        got, want = vec.step(actions), sync.step(actions)
        for g, w, name in zip(got, want, ("obs", "reward", "terminated", "truncated", "info")):
            assert_same(g, w, name)
        ended += got[2] | got[3]
    # every env ended several times; chemotaxis episodes at different steps (successes)
    assert ended.min() >= 2
    assert len(set(ended)) > 1 or "Swim" in env_id
    assert np.all(np.isfinite(got[0]))


def test_disabled_autoreset_with_a_reset_mask_equals_sync():
    n = 3
    vec, sync = _pair("flagella_gym/Chemotaxis-v0", n, AutoresetMode.DISABLED, **CHEMOTAXIS)
    for got, want in zip(vec.reset(seed=3), sync.reset(seed=3)):
        assert_same(got, want)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(30):
        actions = rng.uniform(-1, 1, vec.action_space.shape).astype(np.float32)
        got, want = vec.step(actions), sync.step(actions)
        for g, w in zip(got, want):
            assert_same(g, w)
        done = got[2] | got[3]
        if done.any():
            resets += 1
            for g, w in zip(vec.reset(options={"reset_mask": done.copy()}),
                            sync.reset(options={"reset_mask": done.copy()})):
                assert_same(g, w)
    assert resets >= 2
    # stepping a finished env that was not reset is refused
    zeros = np.zeros(vec.action_space.shape, np.float32)
    for _ in range(20):
        out = vec.step(zeros)
        if (out[2] | out[3]).any():
            break
    with pytest.raises(ValueError, match="reset"):
        vec.step(zeros)


def test_parallel_kernel_and_swimmer_count_do_not_change_a_swimmer():
    # a swimmer's episode does not depend on the others, the thread count or N
    kw = dict(model="phase", max_time=5.0)
    one = PhaseVectorEnv("flagella_gym/Chemotaxis-v0", 1, parallel=False, **kw)
    many = PhaseVectorEnv("flagella_gym/Chemotaxis-v0", 300, parallel=True, **kw)
    many.reset(seed=[7] + list(range(100, 399)))
    one.reset(seed=7)
    rng = np.random.default_rng(5)
    for _ in range(12):
        actions = rng.uniform(-1, 1, many.action_space.shape).astype(np.float32)
        a = one.step(actions[:1])
        b = many.step(actions)
        assert np.array_equal(a[0][0], b[0][0]) and a[1][0] == b[1][0]
        assert np.array_equal(a[4]["head_position"][0], b[4]["head_position"][0])


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="model='phase'"):
        PhaseVectorEnv("flagella_gym/Swim-v0", 2, model="decoupled")
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec("flagella_gym/Swim-v0", num_envs=0, model="phase")
    with pytest.raises(ValueError, match="render_mode"):
        gym.make_vec("flagella_gym/Swim-v0", num_envs=2, model="phase", render_mode="rgb_array")
    vec = gym.make_vec("flagella_gym/Swim-v0", num_envs=2, model="phase")
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="actions must be finite"):
        vec.step(np.full(vec.action_space.shape, np.nan, np.float32))


def test_phase_env_passes_the_gymnasium_and_sb3_checkers():
    from gymnasium.utils.env_checker import check_env as gymnasium_check
    from stable_baselines3.common.env_checker import check_env as sb3_check
    for env_id in ("flagella_gym/Chemotaxis-v0", "flagella_gym/Swim-v0"):
        env = gym.make(env_id, model="phase").unwrapped
        gymnasium_check(env)
        sb3_check(env)


def test_sb3_adapter_follows_the_vector_env_and_trains_ppo():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from flagella_gym.agents.vec_env import SB3VecEnv
    kw = dict(CHEMOTAXIS, autoreset_mode=AutoresetMode.SAME_STEP)
    with pytest.raises(ValueError, match="autoreset_mode"):
        SB3VecEnv(gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=2, model="phase"))
    # the adapter's dones, rewards and terminal observations are the vector env's
    twin = gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=4, **kw)
    venv = SB3VecEnv(gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=4, **kw),
                     info_keys=("distance_to_source",))
    venv.seed(9)
    assert np.array_equal(venv.reset(), twin.reset(seed=9)[0])
    rng = np.random.default_rng(1)
    finished = 0
    for _ in range(20):
        actions = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
        obs, rewards, dones, infos = venv.step(actions)
        o, r, te, tr, info = twin.step(actions)
        assert np.array_equal(obs, o) and np.array_equal(rewards, r.astype(np.float32))
        assert np.array_equal(dones, te | tr)
        for i in np.flatnonzero(dones):
            finished += 1
            assert np.array_equal(infos[i]["terminal_observation"], info["final_obs"][i])
            assert infos[i]["is_success"] == te[i]
            assert infos[i]["TimeLimit.truncated"] == (tr[i] and not te[i])
            assert infos[i]["distance_to_source"] == info["final_info"]["distance_to_source"][i]
            assert infos[i]["is_success"] == (infos[i]["distance_to_source"] < 0.57)
    assert finished >= 4
    # PPO learns on it directly (a few hundred steps) and records whole episodes
    model = PPO("MlpPolicy", VecMonitor(venv), n_steps=32, batch_size=64, seed=0,
                device="cpu")
    model.learn(256)
    assert model.num_timesteps >= 256 and len(model.ep_info_buffer) > 0


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_recorder_logs_chosen_swimmers_and_changes_nothing(tmp_path, mode):
    from flagella_gym.recording import VectorRecorder
    from flagella_gym.recording.reading import read_columns, read_scalars
    n, kw = 8, dict(CHEMOTAXIS, autoreset_mode=mode)
    plain = gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=n, **kw)
    path = str(tmp_path / "run.rrd")
    recorded = VectorRecorder(gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=n, **kw),
                              path, every=3, flush_every=7)
    assert list(recorded.swimmers) == [0, 3, 6]
    for got, want in zip(recorded.reset(seed=4), plain.reset(seed=4)):
        assert_same(got, want)
    rng = np.random.default_rng(3)
    heads, returns = {i: [] for i in (0, 3, 6)}, np.zeros(n)
    ends, restart = np.zeros(n, int), np.zeros(n, bool)
    for step in range(1, 31):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        got, want = recorded.step(actions), plain.step(actions)
        for g, w in zip(got, want):
            assert_same(g, w)      # recording never changes the run
        final = got[4].get("final_info")
        for i in (0, 3, 6):
            source = final if final is not None and got[4]["_final_info"][i] else got[4]
            heads[i].append(source["head_position"][i])
        returns = np.where(restart, 0.0, returns) + got[1]
        restart = got[2] | got[3]
        ends += restart
    recorded.close()
    assert ends[[0, 3, 6]].sum() >= 3
    cols = read_columns(path)
    assert {e.split("/")[2] for e in cols if e.startswith("/swimmers/")} == {"0000", "0003",
                                                                           "0006"}
    scalars = read_scalars(path)
    for i in (0, 3, 6):
        root = f"/swimmers/{i:04d}"
        # the head at every step (y flipped for rerun), after the reset row
        logged = np.array([p[0] for p in cols[f"{root}/lab/head"]["Points2D:positions"]])
        expected = (np.array(heads[i]) * [1.0, -1.0]).astype(np.float32)  # rerun's float32
        assert len(logged) == 31 and np.array_equal(logged[1:], expected)
        assert len(cols[f"{root}/lab/swimmer"]["LineStrips2D:strips"]) >= 31 - ends[i]
        # the episode counter counts the episodes that ended before the last step
        steps, episode = scalars[f"swimmers/{i:04d}/scalars/episode"]
        assert episode[-1] == ends[i] - (got[2] | got[3])[i]
        assert np.all(np.diff(episode) >= 0) and np.array_equal(steps, np.arange(31))
        # the return of the episode in progress (float64 scalars)
        assert scalars[f"swimmers/{i:04d}/scalars/return"][1][-1] == pytest.approx(
            returns[i], abs=1e-12)


_FRESH_COMPILE = """
import hashlib, sys
import gymnasium as gym, numpy as np
import flagella_gym
vec = gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=1024, model="phase")
obs, _ = vec.reset(seed=3)
obs, *_ = vec.step(np.full(vec.action_space.shape, 0.5, np.float32))
sys.stdout.write(hashlib.sha256(np.ascontiguousarray(obs).tobytes()).hexdigest())
"""


def test_the_parallel_phase_kernels_compile_first_on_a_fresh_cache(tmp_path):
    """A new user's first call is often make_vec with many swimmers: the parallel kernels then
    compile before the serial ones (numba's parfor analysis once failed there on inlined
    weight tuples).  In a fresh process with an empty numba cache it must work, and give the
    numbers of this (cached) process bit for bit."""
    import hashlib
    import os
    import subprocess
    import sys
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    done = subprocess.run([sys.executable, "-c", _FRESH_COMPILE], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    vec = gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=1024, model="phase")
    vec.reset(seed=3)
    obs, *_ = vec.step(np.full(vec.action_space.shape, 0.5, np.float32))
    assert done.stdout == hashlib.sha256(np.ascontiguousarray(obs).tobytes()).hexdigest()
