"""rerun recordings: read back with rerun's own API, solver failures, vector-env workers."""

import json
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import flagella_gym  # noqa: F401
from flagella_gym.cli import main
from flagella_gym.numerics.solver import SolverFailure
from flagella_gym.parameters import preset
from flagella_gym.recording import RecordEpisode, record_result
from flagella_gym.recording.reading import read_columns, read_scalars, read_tensor
from flagella_gym.simulation import SolverOptions, simulate

CHEMOTAXIS = "flagella_gym/Chemotaxis-v0"
RERUN = os.path.join(os.path.dirname(sys.executable), "rerun")


def _verify(path):
    out = subprocess.run([RERUN, "rrd", "verify", path], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def _episode(tmp_path, steps, seed=0, **kwargs):
    env = RecordEpisode(gym.make(CHEMOTAXIS, model="decoupled", **kwargs), str(tmp_path),
                        name_prefix="run")
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    rewards, infos, actions = [], [info], []
    for _ in range(steps):
        a = env.action_space.sample()
        obs, r, terminated, truncated, info = env.step(a)
        rewards.append(r), infos.append(info), actions.append(a)
        if terminated or truncated:
            break
    final = env.unwrapped.swimmer_fields()
    env.close()
    return env.paths[0], rewards, infos, np.array(actions), final


def test_recorded_episode_reads_back_with_the_env_values(tmp_path):
    path, rewards, infos, actions, final = _episode(tmp_path, steps=6)
    _verify(path)
    cols = read_columns(path)
    expected = {"/lab/field", "/lab/source", "/lab/swimmer", "/lab/head", "/lab/path",
                "/head_frame/shape", "/flagellum/gamma", "/flagellum/n_plus",
                "/flagellum/n_minus", "/kymograph/gamma", "/scalars/reward", "/scalars/return",
                "/scalars/action/activity", "/scalars/action/asymmetry", "/scalars/params/mu_a",
                "/scalars/concentration", "/scalars/speed"}
    assert expected <= set(cols)
    # one shape per step (plus the reset state), on the step timeline 0..6
    assert cols["/lab/swimmer"]["step"] == list(range(7))
    assert cols["/head_frame/shape"]["step"] == list(range(7))
    scalars = read_scalars(path)
    steps, values = scalars["scalars/reward"]
    assert list(steps) == list(range(1, 7))
    np.testing.assert_array_equal(values, rewards)
    np.testing.assert_allclose(scalars["scalars/return"][1], np.cumsum(rewards), rtol=1e-12)
    np.testing.assert_array_equal(scalars["scalars/params/mu_a"][1], [i["mu_a"] for i in infos])
    np.testing.assert_array_equal(scalars["scalars/concentration"][1],
                                  [i["concentration"] for i in infos])
    np.testing.assert_allclose(scalars["scalars/action/asymmetry"][1], actions[:, 1], rtol=1e-6)
    assert read_tensor(path, "kymograph/gamma").shape == (7, 51)  # (steps + 1) × points
    # the last logged centreline is the env's final lab-frame centreline (y flipped for the
    # viewer's downward y axis), to float32 precision
    strip = np.asarray(cols["/lab/swimmer"]["LineStrips2D:strips"][-1][0])
    np.testing.assert_allclose(strip, np.stack([final["x"], -final["y"]], -1), rtol=1e-6,
                               atol=1e-6)
    np.testing.assert_allclose(read_tensor(path, "kymograph/gamma")[-1], final["gamma"],
                               rtol=1e-6, atol=1e-7)


def test_solver_failure_still_leaves_a_readable_recording(tmp_path):
    env = RecordEpisode(gym.make(CHEMOTAXIS, model="decoupled"), str(tmp_path), name_prefix="f")
    env.reset(seed=1)
    env.step(np.zeros(2, np.float32))
    sim = env.unwrapped.simulation

    def fail(t):
        raise SolverFailure("injected: too much work", sim.t)
    sim.advance = fail
    obs, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
    assert truncated and info["solver_failed"] and np.all(np.isfinite(obs))
    # the episode ended, so the file is complete before close()
    _verify(env.paths[0])
    assert read_columns(env.paths[0])["/lab/swimmer"]["step"] == [0, 1, 2]
    env.close()


def _recorded(index, folder):
    return lambda: RecordEpisode(gym.make(CHEMOTAXIS, model="decoupled"), folder,
                                 name_prefix=f"worker{index}")


def test_recording_in_two_async_workers_writes_two_valid_files(tmp_path):
    vec = gym.vector.AsyncVectorEnv([_recorded(i, str(tmp_path)) for i in range(2)])
    vec.reset(seed=[3, 4])
    for _ in range(3):
        vec.step(np.zeros((2, 2), np.float32))
    vec.close()
    files = sorted(os.listdir(tmp_path))
    assert files == ["worker0-0000.rrd", "worker1-0000.rrd"]
    heads = []
    for name in files:
        _verify(str(tmp_path / name))
        cols = read_columns(str(tmp_path / name))
        assert cols["/lab/head"]["step"] == [0, 1, 2, 3]
        heads.append(cols["/lab/head"]["Points2D:positions"][-1])
    assert heads[0] != heads[1]  # two different episodes, not one stream twice


def test_simulation_result_recording(tmp_path):
    params = preset("bull-sperm", sp=1.0)
    ds = simulate("decoupled", params, 2.0, options=SolverOptions(points=31), save_every=0.1)
    path = record_result(ds, str(tmp_path / "sim.rrd"), max_frames=10)
    _verify(path)
    cols = read_columns(path)
    # 21 output times, at most 10 frames: every 3rd time, 7 frames
    assert cols["/head_frame/shape"]["step"] == list(range(7))
    np.testing.assert_array_equal(read_tensor(path, "kymograph/gamma"), ds["gamma"].values)
    with pytest.raises(ValueError, match="max_frames"):
        record_result(ds, str(tmp_path / "x.rrd"), max_frames=0)


def test_demo_writes_a_verified_recording_and_a_picture(tmp_path, capsys):
    """The README's main job: the shipped policy (not the fallback controller) steers the
    demo's seed to the source; the recording and the picture are written, and recording did
    not change the episode: `evaluate --json` on the same seed, unrecorded, in a worker
    process, ends identically."""

    assert main(["demo", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["policy"] == "shipped PPO policy"
    assert summary["success"] and not summary["solver_failed"]
    rrd = [f for f in os.listdir(tmp_path) if f.endswith(".rrd")]
    png = [f for f in os.listdir(tmp_path) if f.endswith(".png")]
    assert rrd and png and summary["rerun"].endswith(rrd[0])
    _verify(str(tmp_path / rrd[0]))
    steps, distance = read_scalars(str(tmp_path / rrd[0]))["scalars/distance_to_source"]
    assert distance[-1] == pytest.approx(summary["final_distance"], rel=1e-12)
    assert distance[-1] < 0.5                      # inside the default source_radius
    assert len(steps) == summary["steps"] + 1

    assert main(["evaluate", "--episodes", "1", "--seed", str(summary["seed"]),
                 "--model", "decoupled", "--workers", "2", "--json"]) == 0
    table = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(table) == {"shipped", "scripted", "random"}
    shipped = table["shipped"]
    assert shipped["episodes"] == 1 and shipped["success_rate"] == 1.0
    assert shipped["mean_time"] == summary["time"]
    assert shipped["mean_final_distance"] == summary["final_distance"]
    assert shipped["mean_return"] == summary["return"]
    for row in table.values():
        assert 0.0 <= row["success_rate"] <= 1.0 and row["solver_failures"] == 0
