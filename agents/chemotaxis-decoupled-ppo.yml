# A small PPO run on the decoupled swimmer with SB3's default PPO settings, 2 SubprocVecEnv
# workers (one torch thread each), 50 000 steps: a starting point for a recipe of your own on a
# mechanistic rung (`flagella-gym train --config default` is this recipe).
#
#   flagella-gym train --config agents/chemotaxis-decoupled-ppo.yml --out runs/decoupled-ppo
flagella_gym/Chemotaxis-v0:
  n_timesteps: 50000
  n_envs: 2
  policy: MlpPolicy
  env_kwargs:
    model: decoupled
flagella-gym:
  algorithm: ppo
  seed: 0
  checkpoint_every: 5000
  warm_start_episodes: 0
  vector_env: false
