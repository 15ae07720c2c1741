# The shipped chemotaxis policy's recipe (flagella_gym/agents/policies/chemotaxis-ppo/: its
# config.json is this file's content): PPO from scratch, no behaviour cloning, on the phase rung,
# 64 swimmers stepped as one array vector env in this process (vector_env), 4 M steps.
# One decision per 2 τ (about 0.6 of a beat): the concentration change over a control interval
# is then dominated by swimming, not by the head's wobble within the beat.  The policy runs
# unchanged on the decoupled and chemoEH rungs (its success on each: README, docs/benchmarks.md).
#
#   flagella-gym train --config agents/chemotaxis-ppo.yml --out runs/chemotaxis-ppo
#   python -m rl_zoo3.train --algo ppo --env flagella_gym/Chemotaxis-v0 \
#       --gym-packages flagella_gym -conf agents/chemotaxis-ppo.yml
# (rl-zoo3 reads the env id's block; the flagella-gym block is this package's own.)
flagella_gym/Chemotaxis-v0:
  n_timesteps: 4000000
  n_envs: 64
  policy: MlpPolicy
  env_kwargs:
    model: phase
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
