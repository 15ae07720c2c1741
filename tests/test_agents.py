"""Agents: scripted controllers, SB3 training (save, load, resume), evaluation."""

import inspect
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.spaces import Box

import flagella_gym  # noqa: F401
from flagella_gym.agents import (
    ConstantController,
    CurvatureChemotaxisController,
    CurvatureGains,
    RandomController,
)
from flagella_gym.agents.controllers import SpeedLookupController
from flagella_gym.agents.evaluation import compare_policies, summarize_outcomes
from flagella_gym.agents.training import SHIPPED_POLICY, TrainConfig, load_policy, train

CHEMOTAXIS = "flagella_gym/Chemotaxis-v0"
NAMES = ("activity", "asymmetry")


def _obs(log_c_change_per_step):
    obs = np.zeros(12, np.float32)
    obs[-1] = 10.0 * log_c_change_per_step
    return obs


def test_curvature_controller_straightens_when_the_concentration_rises():
    gains = CurvatureGains(c0=0.5, gain=-0.5, filter_time=1e-6, signal_scale=1e-3)
    ctrl = CurvatureChemotaxisController(NAMES, 2.0, gains)
    rising, _ = ctrl.predict(_obs(+0.02))    # d log c/dt = 0.01/τ ≫ signal_scale
    falling, _ = ctrl.predict(_obs(-0.02))
    assert rising[0] == 0.0 and falling[0] == 0.0          # activity held
    np.testing.assert_allclose(rising[1], 0.5 - 0.5 * np.tanh(10.0), atol=1e-6)
    np.testing.assert_allclose(falling[1], 1.0, atol=1e-6)  # clipped 0.5 + 0.5·tanh(10)


def test_curvature_controller_filter_is_first_order():
    gains = CurvatureGains(c0=0.0, gain=1.0, filter_time=4.0, signal_scale=1.0)
    ctrl = CurvatureChemotaxisController(NAMES, 2.0, gains)
    rate = 0.1  # per τ, a step input
    for k in range(1, 4):
        action, _ = ctrl.predict(_obs(rate * 2.0))
        expected = rate * (1.0 - np.exp(-2.0 * k / 4.0))
        np.testing.assert_allclose(action[1], np.tanh(expected), rtol=1e-6)
    ctrl.predict(_obs(0.0), episode_start=np.array([True]))  # reset clears the filter
    assert ctrl._signal == 0.0


def test_controllers_validate_their_inputs():
    with pytest.raises(ValueError, match="asymmetry"):
        CurvatureChemotaxisController(("activity",), 1.0)
    with pytest.raises(ValueError, match="control_interval"):
        CurvatureChemotaxisController(NAMES, 0.0)
    with pytest.raises(ValueError, match=r"values\['asymmetry'\]"):
        ConstantController(NAMES, {"asymmetry": 2.0})
    a, _ = RandomController(NAMES, seed=1).predict(_obs(0.0))
    b, _ = RandomController(NAMES, seed=1).predict(_obs(0.0))
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) <= 1.0)


def test_speed_lookup_inverts_a_falling_speed_curve():
    # the curve falls with the action (past the decoupling region); a bump is flattened so
    # the inverse is one-valued; targets beyond the curve get its ends
    ctrl = SpeedLookupController(("viscosity",), [0.5, 0.75, 0.875, 1.0],
                                 [0.026, 0.027, 0.02, 0.004], target_high=0.025)
    obs = np.zeros(10, np.float32)
    for target, action in [(0.012, 0.9375), (0.02, 0.875), (0.03, 0.5), (0.001, 1.0),
                           (0.023, 0.875 - 0.125 * 3 / 6)]:
        obs[-1] = target / 0.025
        got, _ = ctrl.predict(obs)
        np.testing.assert_allclose(got, [action], atol=1e-6)
    with pytest.raises(ValueError, match="action_names"):
        SpeedLookupController(("activity",), [0, 1], [0.02, 0.01], 0.025)
    with pytest.raises(ValueError, match="actions must be increasing"):
        SpeedLookupController(("viscosity",), [1, 0], [0.02, 0.01], 0.025)


def test_short_training_saves_a_model_that_loads_acts_and_resumes(tmp_path):
    config = TrainConfig(env_kwargs={"model": "decoupled", "control_interval": 2.0,
                                     "max_time": 20.0},
                         total_timesteps=128, n_envs=2, checkpoint_every=64,
                         hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1})
    path = train(config, str(tmp_path), progress=False)
    model = load_policy(path)
    env = gym.make(CHEMOTAXIS, **config.env_kwargs)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action.astype(np.float32))
    assert model.num_timesteps == 128
    assert json.loads((tmp_path / "config.json").read_text())["total_timesteps"] == 128
    # resume: a longer run in a folder without the final model continues from the checkpoint
    (tmp_path / "model.zip").unlink()
    longer = TrainConfig(**{**config.__dict__, "total_timesteps": 192})
    with pytest.raises(ValueError, match="different config"):
        train(longer, str(tmp_path), progress=False)
    (tmp_path / "config.json").unlink()
    path = train(longer, str(tmp_path), progress=False)
    assert load_policy(path).num_timesteps == 192


def test_scripted_controller_beats_random_on_fixed_seeds():
    """Decoupled swimmer, sources 1.5–2.5 L away, 150 τ: the curvature controller reaches the
    source more often than random actions on the same 6 seeds, and ends closer on average."""
    env_kwargs = {"model": "decoupled", "control_interval": 2.0, "source_distance": (1.5, 2.5),
                  "max_time": 150.0}
    results = compare_policies({"scripted": ("scripted", None), "random": ("random", 0)},
                               CHEMOTAXIS, env_kwargs, episodes=6, seed=500, workers=2)
    scripted, random = (summarize_outcomes(results[k]) for k in ("scripted", "random"))
    assert scripted["success_rate"] > random["success_rate"]
    assert scripted["mean_final_distance"] < random["mean_final_distance"]


def test_behaviour_cloning_fits_the_demonstrated_actions():
    """The warm start: the policy mean learns a turn-when-falling rule from demonstrations."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    from flagella_gym.agents.imitation import clone_into
    torch.manual_seed(0)
    policy = ActorCriticPolicy(Box(-5, 5, (12,), np.float32), Box(-1, 1, (2,), np.float32),
                               lambda _: 1e-3)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1.0, 1.0, (600, 12)).astype(np.float32)
    actions = np.c_[np.zeros(600), np.where(obs[:, -1] > 0, 0.0, -1.0)].astype(np.float32)
    with torch.no_grad():
        mean = policy.get_distribution(torch.as_tensor(obs)).distribution.mean.numpy()
    before = float(((mean - actions) ** 2).sum(1).mean())
    log_std = policy.log_std.detach().clone()
    after = clone_into(policy, obs, actions, epochs=300)
    assert after < 0.05 and after < before / 5
    assert torch.equal(policy.log_std, log_std)  # exploration noise untouched


def test_evaluation_results_do_not_depend_on_the_worker_count():
    """The same seeds in one process or spread over two workers: identical outcomes (each
    episode seeds its env, its random policy and a sampling policy's draws from its own
    seed)."""
    env_kwargs = {"model": "decoupled", "control_interval": 2.0, "max_time": 10.0}
    policies = {"scripted": ("scripted", None), "random": ("random", 0),
                "sampled": ("sampled", SHIPPED_POLICY)}
    serial = compare_policies(policies, CHEMOTAXIS, env_kwargs, episodes=3, seed=40, workers=1)
    parallel = compare_policies(policies, CHEMOTAXIS, env_kwargs, episodes=3, seed=40,
                                workers=2)
    assert serial == parallel
    assert [o.seed for o in serial["random"]] == [40, 41, 42]
    assert len({o.final_distance for o in serial["random"]}) == 3   # three different episodes


def test_sampled_actions_are_the_policys_gaussian_draws_seeded_per_episode():
    """("sampled", path) plays the trained policy's actions drawn from its distribution: the
    first action is mean + std·z with z torch's normal draw from the episode's own seed
    (clipped to the box), an episode repeats bit for bit, it differs from the mean-action
    episode, and torch's global generator is left as it was."""
    import torch

    from flagella_gym.agents.evaluation import SampledActions, build_policy
    env = gym.make(CHEMOTAXIS, model="phase", control_interval=2.0, max_time=20.0)
    obs, _ = env.reset(seed=7)
    model = build_policy(("shipped", SHIPPED_POLICY), env)
    sampler = build_policy(("sampled", (SHIPPED_POLICY, 7)), env)
    assert isinstance(sampler, SampledActions)
    before = torch.get_rng_state()
    drawn, _ = sampler.predict(obs)
    assert torch.equal(torch.get_rng_state(), before)
    mean, _ = model.predict(obs, deterministic=True)
    std = np.exp(model.policy.log_std.detach().numpy())
    torch.manual_seed(int(np.random.SeedSequence([7, 0]).generate_state(1)[0]))
    z = torch.randn(mean.shape).numpy()
    assert np.allclose(drawn, np.clip(mean + std * z, -1.0, 1.0), atol=1e-6)
    kwargs = {"model": "phase", "control_interval": 2.0, "max_time": 40.0}
    first = compare_policies({"s": ("sampled", SHIPPED_POLICY),
                              "m": ("shipped", SHIPPED_POLICY)}, CHEMOTAXIS, kwargs,
                             episodes=2, seed=7)
    again = compare_policies({"s": ("sampled", SHIPPED_POLICY)}, CHEMOTAXIS, kwargs,
                             episodes=2, seed=7)
    assert first["s"] == again["s"]
    assert all(a.episode_return != b.episode_return for a, b in zip(first["s"], first["m"]))


def test_evaluate_sample_actions_draws_the_policys_actions_reproducibly(capsys):
    """`evaluate --sample-actions`: the shipped policy's row is the sampled policy's (the
    same outcomes twice, another mean return than its mean action's); the other rows are
    unchanged."""
    from flagella_gym.cli import main
    argv = ["evaluate", "--model", "phase", "--episodes", "2", "--json"]
    tables = []
    for extra in (["--sample-actions"], ["--sample-actions"], []):
        assert main([*argv, *extra]) == 0
        tables.append(json.loads(capsys.readouterr().out.strip().splitlines()[-1]))
    assert tables[0] == tables[1]
    assert tables[0]["shipped"]["actions"] == "sampled"
    assert tables[2]["shipped"]["actions"] == "mean"
    assert tables[0]["shipped"]["mean_return"] != tables[2]["shipped"]["mean_return"]
    assert tables[0]["scripted"] == tables[2]["scripted"]
    assert tables[0]["random"] == tables[2]["random"]


def test_vector_env_training_is_reproducible_and_writes_the_rungs(tmp_path):
    """The shipped recipe's path: swimmers of one phase vector env through SB3VecEnv; the same
    config trains the same weights twice; config.json names the rung and no warm start."""
    import dataclasses

    from flagella_gym.agents.training import SHIPPED_CONFIG
    config = dataclasses.replace(SHIPPED_CONFIG, total_timesteps=512, n_envs=8,
                                 checkpoint_every=256,
                                 hyperparams={**SHIPPED_CONFIG.hyperparams, "n_steps": 32,
                                              "batch_size": 64})
    weights = []
    for run in ("a", "b"):
        path = train(config, str(tmp_path / run), progress=False)
        model = load_policy(path)
        assert model.num_timesteps == 512
        weights.append(np.concatenate([p.detach().numpy().ravel()
                                       for p in model.policy.parameters()]))
    assert np.array_equal(weights[0], weights[1])
    written = json.loads((tmp_path / "a" / "config.json").read_text())
    assert written["rungs"] == ["phase"] and written["warm_start_episodes"] == 0
    assert written["vector_env"] is True


def test_fine_tuning_starts_from_the_pretrained_weights_with_the_recipes_arguments(tmp_path):
    """fine_tune_from: the ladder's second step.  With learning rate 0 the fine-tuned
    weights are the pretrained ones bit for bit (so the run started from them), the recipe's
    own PPO arguments apply, the run counts its own steps, and config.json lists the
    pretraining rung first; a missing or mismatched source is refused by name."""
    import dataclasses

    from flagella_gym.agents.training import SHIPPED_CONFIG
    small = {**SHIPPED_CONFIG.hyperparams, "n_steps": 32, "batch_size": 64}
    pre = dataclasses.replace(SHIPPED_CONFIG, total_timesteps=256, n_envs=8,
                              checkpoint_every=256, hyperparams=small)
    source = train(pre, str(tmp_path / "pre"), progress=False)
    stale = load_policy(source)          # episode buffers as a longer pretraining leaves them
    stale.ep_success_buffer.extend([True] * 5)
    stale.ep_info_buffer.extend([{"r": 12.0, "l": 50, "t": 1.0}] * 5)
    stale.save(source)
    tune = dataclasses.replace(pre, env_kwargs={"model": "decoupled"}, n_envs=2,
                               total_timesteps=32, vector_env=True, fine_tune_from=source,
                               hyperparams={**small, "n_steps": 16, "batch_size": 32,
                                            "learning_rate": 0.0})
    tuned = load_policy(train(tune, str(tmp_path / "tune"), progress=False))
    weights = [np.concatenate([p.detach().numpy().ravel() for p in m.policy.parameters()])
               for m in (load_policy(source), tuned)]
    assert np.array_equal(weights[0], weights[1])
    assert tuned.n_steps == 16 and tuned.num_timesteps == 32
    # no decoupled episode ends in 16 steps: the log holds none, not the pretraining's
    assert len(tuned.ep_success_buffer) == 0 and len(tuned.ep_info_buffer) == 0
    written = json.loads((tmp_path / "tune" / "config.json").read_text())
    assert written["rungs"] == ["phase", "decoupled"]
    with pytest.raises(ValueError, match="fine_tune_from: no trained model.zip"):
        train(dataclasses.replace(tune, fine_tune_from=str(tmp_path / "none.zip")),
              str(tmp_path / "x"), progress=False)
    with pytest.raises(ValueError, match="fine_tune_from: .* was trained with ppo on "
                                         "flagella_gym/Chemotaxis-v0"):
        train(dataclasses.replace(tune, env_id="flagella_gym/Swim-v0"),
              str(tmp_path / "y"), progress=False)


def test_single_training_envs_report_success_when_an_episode_ends():
    """SubprocVecEnv and Dask workers train on single envs: they report ``is_success``
    (terminated) when an episode ends, as the array env does, so SB3's
    ``rollout/success_rate`` is this run's and not empty: False on a truncated chemotaxis
    episode, True on an env that terminates."""
    import dataclasses

    from flagella_gym.agents.success_info import SuccessInfo
    from flagella_gym.agents.training import SHIPPED_CONFIG, _env_factory
    config = dataclasses.replace(SHIPPED_CONFIG, env_kwargs={
        **SHIPPED_CONFIG.env_kwargs, "model": "phase", "max_time": 6.0}, vector_env=False)
    env = _env_factory(config, 0)()
    env.reset(seed=3)
    infos = []
    for _ in range(3):               # 2 τ decisions: the 6 τ episode ends on the third
        *_, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        infos.append((terminated, truncated, info))
    assert [("is_success" in i) for *_, i in infos] == [False, False, True]
    terminated, truncated, info = infos[-1]
    assert truncated and not terminated and info["is_success"] is False

    class Reaches(gym.Env):              # terminates (the task done) on its second step
        observation_space = action_space = Box(-1.0, 1.0, (1,))

        def reset(self, *, seed=None, options=None):
            self.steps = 0
            return np.zeros(1, np.float32), {}

        def step(self, action):
            self.steps += 1
            return np.zeros(1, np.float32), 0.0, self.steps == 2, False, {"k": 1}
    env = SuccessInfo(Reaches())
    env.reset()
    assert env.step(np.zeros(1))[-1] == {"k": 1}
    *_, terminated, truncated, info = env.step(np.zeros(1))
    assert terminated and info == {"k": 1, "is_success": True}


def test_shipped_policy_was_trained_from_scratch_and_reaches_the_source_on_phase():
    from flagella_gym.agents.training import SHIPPED_POLICY, policy_config
    shipped = json.loads(open(SHIPPED_POLICY.replace("model.zip", "config.json")).read())
    assert shipped["warm_start_episodes"] == 0 and shipped["rungs"] == ["phase"]
    assert policy_config(SHIPPED_POLICY).env_kwargs["model"] == "phase"
    env_kwargs = dict(shipped["env_kwargs"])
    results = compare_policies({"shipped": ("shipped", SHIPPED_POLICY),
                                "scripted": ("scripted", None)},
                               CHEMOTAXIS, env_kwargs, episodes=40, seed=30_000, workers=1)
    policy, scripted = (summarize_outcomes(results[k]) for k in ("shipped", "scripted"))
    assert policy["success_rate"] >= 0.95 > scripted["success_rate"]
    assert policy["mean_time"] < 175.0   # the behaviour-cloned predecessor's time to source


ROOT = Path(__file__).parents[1]


def test_the_recipes_are_rl_zoo3_files_of_the_configs_they_describe():
    """agents/*.yml: the env id's block is rl-zoo3's (n_timesteps, n_envs, policy,
    env_kwargs and PPO's own arguments), the flagella-gym block the rest; the shipped recipe
    is the shipped policy's config.json, the default one TrainConfig()."""
    import yaml

    from flagella_gym.agents.recipes import OWN_KEYS, RECIPE_BLOCK, load_recipe
    from flagella_gym.agents.training import SHIPPED_CONFIG, SHIPPED_POLICY, policy_config
    shipped = load_recipe(str(ROOT / "agents" / "chemotaxis-ppo.yml"))
    assert shipped == SHIPPED_CONFIG == policy_config(SHIPPED_POLICY)
    assert load_recipe(str(ROOT / "agents" / "chemotaxis-decoupled-ppo.yml")) == TrainConfig()
    from flagella_gym.agents.training import algorithm_class
    for path in sorted((ROOT / "agents").glob("*.yml")):
        data = yaml.safe_load(path.read_text())
        assert set(data[RECIPE_BLOCK]) <= set(OWN_KEYS), path.name
        (env_id, block), = ((k, v) for k, v in data.items() if k != RECIPE_BLOCK)
        assert env_id in gym.registry
        arguments = set(inspect.signature(algorithm_class(data[RECIPE_BLOCK]["algorithm"]))
                        .parameters)
        rest = set(block) - {"n_timesteps", "n_envs", "policy", "env_kwargs"}
        assert rest <= arguments, (path.name, rest - arguments)
        assert load_recipe(str(path)).algorithm == data[RECIPE_BLOCK]["algorithm"]


def test_train_reads_a_recipe_file(tmp_path, capsys):
    """`flagella-gym train --config FILE --out DIR` trains that recipe; options override it;
    a recipe with a key nobody reads is refused, naming it."""
    import dataclasses

    from flagella_gym.agents.recipes import recipe_yaml
    from flagella_gym.agents.training import SHIPPED_CONFIG
    from flagella_gym.cli import main
    small = dataclasses.replace(SHIPPED_CONFIG, total_timesteps=256, n_envs=8,
                                checkpoint_every=128,
                                hyperparams={**SHIPPED_CONFIG.hyperparams, "n_steps": 32,
                                             "batch_size": 64, "n_epochs": 1})
    recipe = tmp_path / "small.yml"
    recipe.write_text(recipe_yaml(small, comment="a test recipe"))
    out = tmp_path / "run"
    assert main(["train", "--config", str(recipe), "--out", str(out), "--seed", "3",
                 "--no-progress"]) == 0
    written = json.loads((out / "config.json").read_text())
    assert written["total_timesteps"] == 256 and written["seed"] == 3
    assert written["rungs"] == ["phase"] and written["hyperparams"]["n_steps"] == 32
    assert load_policy(str(out / "model.zip")).num_timesteps == 256
    capsys.readouterr()
    recipe.write_text(recipe.read_text().replace("seed: 0", "seed: 0\n  schedule: cosine"))
    assert main(["train", "--config", str(recipe), "--out", str(tmp_path / "b")]) == 2
    assert "schedule" in capsys.readouterr().err


POLICIES = Path(flagella_gym.__file__).parent / "agents" / "policies"


def test_the_recurrent_policy_beats_the_feed_forward_one_under_sensing_noise():
    """The shipped sensing-noise pair (σ = 0.02, phase rung, the agents/chemotaxis-noise-*.yml
    recipes, same budget): on 20 held-out seeds the LSTM policy, whose memory run_episode
    carries from step to step, reaches the source in ≥ 18 of 20 and in ≥ 4 more than the
    feed-forward one (docs/training.md: 1.00 against 0.52 on 200 seeds; the paired
    difference's standard deviation over 20 seeds is ≈ 0.11, i.e. 2.2 episodes)."""
    from flagella_gym.agents.recipes import load_recipe
    from flagella_gym.agents.training import policy_config
    paths = {name: str(POLICIES / f"chemotaxis-noise-{name}" / "model.zip")
             for name in ("ppo", "lstm")}
    for name, path in paths.items():
        assert policy_config(path) == load_recipe(str(ROOT / "agents" /
                                                      f"chemotaxis-noise-{name}.yml"))
    config = policy_config(paths["lstm"])
    assert config.algorithm == "ppo_lstm" and config.env_kwargs["sensing_noise"] > 0
    results = compare_policies({name: ("trained", path) for name, path in paths.items()},
                               CHEMOTAXIS, config.env_kwargs, episodes=20, seed=10_000)
    success = {name: sum(o.success for o in out) for name, out in results.items()}
    assert success["lstm"] >= 18 and success["lstm"] - success["ppo"] >= 4, success


def test_the_speed_policy_beats_the_best_constant_viscosity_on_the_phase_rung():
    """Swim-v0's sperm-number speed task (agents/swim-speed-viscosity-ppo.yml, the shipped
    policy its run): on 20 held-out phase-rung seeds the policy misses its target speeds by
    at least 15 % less than the best constant viscosity action, found here on 10 training
    seeds over 21 actions (the constant cannot meet more than one target; docs/training.md,
    agents/viscosity_speed.py: 47 % less on 200 seeds, the paired difference's interval well
    clear of 0)."""
    from flagella_gym.agents.recipes import load_recipe
    from flagella_gym.agents.training import policy_config
    path = str(POLICIES / "swim-speed-viscosity-ppo" / "model.zip")
    config = policy_config(path)
    assert config == load_recipe(str(ROOT / "agents" / "swim-speed-viscosity-ppo.yml"))
    assert config.env_kwargs["model"] == "phase" and config.env_kwargs["actions"] == [
        "viscosity"]
    scan = compare_policies({f"{a:.2f}": ("constant", {"viscosity": float(a)})
                             for a in np.linspace(0.0, 1.0, 21)},
                            config.env_id, config.env_kwargs, episodes=10, seed=0)
    means = {float(k): np.mean([o.episode_return for o in out]) for k, out in scan.items()}
    best = max(means, key=means.get)
    played = compare_policies({"policy": ("trained", path),
                               "constant": ("constant", {"viscosity": best})},
                              config.env_id, config.env_kwargs, episodes=20, seed=10_000)
    ret = {k: np.mean([o.episode_return for o in out]) for k, out in played.items()}
    assert ret["policy"] > 0.85 * ret["constant"], (ret, best)     # returns are −miss


@pytest.mark.slow
def test_the_short_interval_policy_succeeds_on_the_phase_rung_only():
    """The ladder's task variant (agents/chemotaxis-short-interval-ppo.yml: one decision per
    0.5 τ), its shipped policy trained on the phase rung: ≥ 19 of 20 held-out phase-rung
    episodes reach the source, ≤ 1 of 5 decoupled ones (docs/training.md: 1.00 of 200 and
    0.03 of 30; a policy that switches every 0.5 τ lives in the transient the phase rung
    gets wrong)."""
    from flagella_gym.agents.recipes import load_recipe
    from flagella_gym.agents.training import policy_config
    path = str(POLICIES / "chemotaxis-short-interval-ppo" / "model.zip")
    config = policy_config(path)
    assert config == load_recipe(str(ROOT / "agents" / "chemotaxis-short-interval-ppo.yml"))
    assert config.env_kwargs["control_interval"] == 0.5
    phase = compare_policies({"p": ("trained", path)}, CHEMOTAXIS, config.env_kwargs,
                             episodes=20, seed=10_000)["p"]
    decoupled = compare_policies({"p": ("trained", path)}, CHEMOTAXIS,
                                 dict(config.env_kwargs, model="decoupled"), episodes=5,
                                 seed=10_000, workers=2)["p"]
    assert sum(o.success for o in phase) >= 19
    assert sum(o.success for o in decoupled) <= 1
