# The shipped chemotaxis recipe (agents/chemotaxis-ppo.yml) on the surrogate rung, the fast
# rung that keeps the motion after a switch (docs/surrogate.md): PPO from scratch, 64
# swimmers in one array vector env, 4 M steps, one decision per 2 τ.  Its policy is shipped in
# flagella_gym/agents/policies/chemotaxis-surrogate-ppo/ (its success on each rung:
# docs/training.md, docs/benchmarks.md).
#
#   flagella-gym train --config agents/chemotaxis-surrogate-ppo.yml --out runs/chemotaxis-surrogate-ppo
flagella_gym/Chemotaxis-v0:
  n_timesteps: 4000000
  n_envs: 64
  policy: MlpPolicy
  env_kwargs:
    model: surrogate
    control_interval: 2.0
  n_steps: 128
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -0.5
flagella-gym:
  algorithm: ppo
  seed: 0
  checkpoint_every: 100000
  warm_start_episodes: 0
  vector_env: true
