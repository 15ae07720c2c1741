# The shipped chemotaxis recipe with one decision per 0.5 τ instead of 2 τ (gamma 0.9975, the
# same horizon in τ; n_steps 256): the task variant on which the fast rung's policy does not
# carry over to the mechanics.  Trained on the phase rung (4 M steps, 3.6 min on one core) it
# reaches the source in 1.00 of 200 held-out phase-rung episodes and in 0.03 of 30 on the
# decoupled rung and on chemoEH playing its mean action (0.99, 0.00 and 0.03 drawing its
# actions; docs/training.md, "Along the ladder"); fine-tuning it on the decoupled rung is
# agents/chemotaxis-short-interval-decoupled-ft.yml.  Its policy ships in
# flagella_gym/agents/policies/chemotaxis-short-interval-ppo/.
#
#   flagella-gym train --config agents/chemotaxis-short-interval-ppo.yml --out runs/short
flagella_gym/Chemotaxis-v0:
  n_timesteps: 4000000
  n_envs: 64
  policy: MlpPolicy
  env_kwargs:
    model: phase
    control_interval: 0.5
  n_steps: 256
  batch_size: 1024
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
  checkpoint_every: 100000
  warm_start_episodes: 0
  vector_env: true
