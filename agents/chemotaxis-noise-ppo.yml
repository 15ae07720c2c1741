# The sensing-noise task's feed-forward baseline: the shipped recipe (phase rung, 64 swimmers in
# one array vector env, one decision per 2 τ) with receptor noise on the sensed concentration
# (sensing_noise σ: relative sd σ/√c).  Its recurrent twin is chemotaxis-noise-lstm.yml; the
# two are compared on paired held-out seeds by agents/noise_memory.py (docs/training.md).
#
#   flagella-gym train --config agents/chemotaxis-noise-ppo.yml --out runs/noise-ppo
flagella_gym/Chemotaxis-v0:
  n_timesteps: 1000000
  n_envs: 64
  policy: MlpPolicy
  env_kwargs:
    model: phase
    control_interval: 2.0
    sensing_noise: 0.02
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
