"""Training and evaluation past one process: `train --workers/--scheduler` on DaskVecEnv,
`evaluate --scheduler`, `bench rollouts`, and rl-zoo3 on the recipes."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import flagella_gym
from flagella_gym.cli import main

pytestmark = pytest.mark.xdist_group("distributed_training")

ROOT = Path(flagella_gym.__file__).resolve().parent.parent
CHEMOTAXIS = "flagella_gym/Chemotaxis-v0"

# PPO on two single phase-rung envs, 4 τ episodes (ends inside the run), two updates
TINY_RECIPE = """\
flagella_gym/Chemotaxis-v0:
  n_timesteps: 64
  n_envs: 2
  policy: MlpPolicy
  env_kwargs:
    model: phase
    control_interval: 0.5
    max_time: 4.0
  n_steps: 16
  batch_size: 32
  n_epochs: 1
flagella-gym:
  algorithm: ppo
  seed: 0
  checkpoint_every: 64
  vector_env: false
"""


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def scheduler():
    """The address of a running 2-worker Dask cluster (as a SLURM deployment would give)."""
    from distributed import LocalCluster
    os.environ["OMP_NUM_THREADS"] = "1"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=40) as cluster:
        yield cluster.scheduler_address


def test_training_on_dask_workers_gives_the_policy_subprocvecenv_gives(tmp_path, scheduler):
    """The same recipe trained with SubprocVecEnv, on an embedded 2-worker cluster
    (--workers 2) and on a running scheduler (--scheduler): identical weights, because the
    envs step identically wherever they live (same seeds, same auto-resets)."""
    import torch

    from flagella_gym.agents.training import load_policy
    recipe = tmp_path / "tiny.yml"
    recipe.write_text(TINY_RECIPE)
    runs = {"subproc": [], "workers": ["--workers", "2"], "scheduler": ["--scheduler", scheduler]}
    weights = {}
    for name, extra in runs.items():
        out = tmp_path / name
        assert main(["train", "--config", str(recipe), "--out", str(out), "--no-progress",
                     *extra]) == 0
        model = load_policy(str(out / "model.zip"))
        assert model.num_timesteps == 64
        weights[name] = model.policy.state_dict()
    for name in ("workers", "scheduler"):
        for key, tensor in weights["subproc"].items():
            assert torch.equal(tensor, weights[name][key]), (name, key)


def test_train_refuses_workers_and_scheduler_together(tmp_path, capsys):
    recipe = tmp_path / "tiny.yml"
    recipe.write_text(TINY_RECIPE)
    with pytest.raises(SystemExit):
        main(["train", "--config", str(recipe), "--workers", "2", "--scheduler", "tcp://x:1"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_evaluate_on_a_scheduler_gives_the_outcomes_of_one_process(scheduler, capsys):
    """`evaluate --scheduler ADDRESS` and `--workers 1`: the same table, number for number."""
    argv = ["evaluate", "--model", "phase", "--episodes", "2", "--json"]
    assert main([*argv, "--workers", "1"]) == 0
    serial = _last_json(capsys.readouterr().out)
    assert main([*argv, "--scheduler", scheduler]) == 0
    spread = _last_json(capsys.readouterr().out)
    assert spread == serial
    assert serial["shipped"]["episodes"] == 2


@pytest.mark.slow   # about a minute: two clusters, three vector envs, their processes start
def test_bench_rollouts_reports_the_contract_keys(capsys):
    """`bench rollouts --json`: speedup_2_workers, overhead_vs_subproc (a fraction) and
    steps_per_s_1_worker; the lock-step bound lies in [1, 2] (sum over max of two sums)."""
    assert main(["bench", "rollouts", "--json", "--envs", "2", "--steps", "3",
                 "--repeats", "1"]) == 0
    report = _last_json(capsys.readouterr().out)
    assert report["speedup_2_workers"] > 0 and report["steps_per_s_1_worker"] > 0
    assert report["overhead_vs_subproc"] > -1
    assert 1.0 <= report["lockstep_bound_2_workers"] <= 2.0


def _python(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def test_rl_zoo3_trains_a_recipe_and_enjoys_the_result(tmp_path):
    """`python -m rl_zoo3.train --algo ppo --env flagella_gym/Chemotaxis-v0 --gym-packages
    flagella_gym -conf FILE` trains (the recipe's env_kwargs reach the env), and rl-zoo3's
    enjoy plays the saved model."""
    (tmp_path / "tiny.yml").write_text(TINY_RECIPE)
    done = _python("-m", "rl_zoo3.train", "--algo", "ppo", "--env", CHEMOTAXIS,
                   "--gym-packages", "flagella_gym", "-conf", "tiny.yml", "-f", "logs",
                   "--seed", "1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    run = tmp_path / "logs" / "ppo" / "flagella_gym-Chemotaxis-v0_1"
    assert (run / "flagella_gym-Chemotaxis-v0.zip").exists()
    config = (run / "flagella_gym-Chemotaxis-v0" / "config.yml").read_text()
    assert "max_time: 4.0" in config and "model: phase" in config
    monitor = (run / "0.monitor.csv").read_text().splitlines()
    # episodes of 4 τ at 0.5 τ a step: 8 steps each (the recipe's env_kwargs were applied)
    lengths = {int(line.split(",")[1]) for line in monitor[2:]}
    assert lengths == {8}
    played = _python("-m", "rl_zoo3.enjoy", "--algo", "ppo", "--env", CHEMOTAXIS,
                     "--gym-packages", "flagella_gym", "-f", "logs", "--exp-id", "1",
                     "-n", "20", "--no-render", cwd=tmp_path)
    assert played.returncode == 0, played.stderr[-2000:]


@pytest.mark.slow
def test_rl_zoo3_records_a_video_through_the_zoo_module(tmp_path):
    """rl-zoo3's record_video has no --gym-packages: `python -m flagella_gym.agents.zoo
    record_video …` registers the ids first and writes the mp4."""
    (tmp_path / "tiny.yml").write_text(TINY_RECIPE)
    assert _python("-m", "flagella_gym.agents.zoo", "train", "--algo", "ppo", "--env",
                   CHEMOTAXIS, "-conf", "tiny.yml", "-f", "logs", "--seed", "1",
                   cwd=tmp_path).returncode == 0
    done = _python("-m", "flagella_gym.agents.zoo", "record_video", "--algo", "ppo", "--env",
                   CHEMOTAXIS, "-f", "logs", "--exp-id", "1", "-n", "16", "-o", "videos",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert list((tmp_path / "videos").glob("*.mp4"))
