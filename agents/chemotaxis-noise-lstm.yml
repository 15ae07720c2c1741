# The sensing-noise task with memory: sb3-contrib's RecurrentPPO (an LSTM of 64 units before
# the actor's and the critic's heads) on the same env, swimmers, budget and PPO settings as
# chemotaxis-noise-ppo.yml, so that the two differ only in the policy's memory.
#
#   flagella-gym train --config agents/chemotaxis-noise-lstm.yml --out runs/noise-lstm
#   python -m rl_zoo3.train --algo ppo_lstm --env flagella_gym/Chemotaxis-v0 \
#       --gym-packages flagella_gym -conf agents/chemotaxis-noise-lstm.yml
flagella_gym/Chemotaxis-v0:
  n_timesteps: 1000000
  n_envs: 64
  policy: MlpLstmPolicy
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
    lstm_hidden_size: 64
flagella-gym:
  algorithm: ppo_lstm
  seed: 0
  checkpoint_every: 100000
  warm_start_episodes: 0
  vector_env: true
