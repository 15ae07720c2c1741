# The ladder's second step for the short-interval task: the phase-rung policy of
# agents/chemotaxis-short-interval-ppo.yml (shipped in
# flagella_gym/agents/policies/chemotaxis-short-interval-ppo/) fine-tuned with PPO on the
# decoupled rung, 8 SubprocVecEnv workers, at the pretraining's learning rate (1e-4 over
# 60 000 steps recovered nothing).  After 600 000 steps, drawing its actions as in training,
# it reaches the source in 1.00 of 30 held-out decoupled episodes and 0.93 of 30 on chemoEH,
# against 0.00 and 0.03 before (0.80 and 0.60 playing its mean action; docs/training.md,
# "Along the ladder"; agents/ladder_transfer.py).
#
#   flagella-gym train --config agents/chemotaxis-short-interval-decoupled-ft.yml \
#       --out runs/short-decoupled-ft
#   flagella-gym train ... --workers 4        # the envs on Dask workers instead
flagella_gym/Chemotaxis-v0:
  n_timesteps: 600000
  n_envs: 8
  policy: MlpPolicy
  env_kwargs:
    model: decoupled
    control_interval: 0.5
  n_steps: 256
  batch_size: 512
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.9975
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -0.5
flagella-gym:
  algorithm: ppo
  seed: 0
  checkpoint_every: 50000
  warm_start_episodes: 0
  vector_env: false
  fine_tune_from: flagella_gym/agents/policies/chemotaxis-short-interval-ppo/model.zip
