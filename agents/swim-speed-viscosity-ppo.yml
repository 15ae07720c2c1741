# Sperm number as the control that pays: Swim-v0's speed task with a target drawn per episode
# from 0.005-0.025 L/τ (observed), the viscosity as the only action, Sp from 1/8 to 8 about
# Sp = 1.  Slower than about 0.026 L/τ is reachable only past the decoupling region (Sp 3-8),
# where the beat slows and its wave shortens; no constant Sp serves every target.  PPO on the
# phase rung (its chemoEH viscosity table, 64 swimmers in one array vector env), one decision
# per 8 τ (about two beats): a step's progress is then the beats' mean speed, and a policy
# cannot meet a target by alternating a slow and a fast Sp from step to step through the
# transient between them -- on 4 τ steps PPO learnt that on the phase rung, and it did not
# carry over to chemoEH.  The policy runs unchanged on chemoEH; its measured figures against
# the best constant action: docs/training.md.
#
#   flagella-gym train --config agents/swim-speed-viscosity-ppo.yml --out runs/speed-viscosity
#   .venv/bin/python agents/viscosity_speed.py --policy runs/speed-viscosity/model.zip
flagella_gym/Swim-v0:
  n_timesteps: 3000000
  n_envs: 64
  policy: MlpPolicy
  env_kwargs:
    model: phase
    task: speed
    target_speed: [0.005, 0.025]
    actions: [viscosity]
    viscosity_span: 8.0
    control_interval: 8.0
    max_time: 100.0
  n_steps: 64
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.9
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
