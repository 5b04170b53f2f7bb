# PPO on fufgym/FinTerrain-v0 (the carriage over a course of friction strips, rough ground and
# ramps drawn per episode; the observation includes the friction and slope under the fin), the
# agent of configs/benchmarks/terrain.yaml. Residual actions from the nominal travelling wave.
#
#   fufgym train --config configs/agents/terrain.yaml
#
# Overrides only (defaults: agents/config.py).

env_id: fufgym/FinTerrain-v0
env_config: ../env/fin_terrain.yaml  # relative to this file
env:
  fidelity: fast
  action:
    mode: residual               # a = 0 is the nominal travelling wave
    residual_phase_deg: 180.0    # per-ray phase deviation up to +-180 deg: any wave (phases are modulo 360 deg)
    residual_frequency_hz: 0.75  # 0.25-1.75 Hz
name: terrain
total_timesteps: 12288
n_envs: null                     # one SubprocVecEnv worker per CPU
seed: 0
zero_init_action_mean: true      # the initial policy is the traveling-wave baseline

ppo:
  learning_rate: 0.0003
  n_steps: 128                   # per env: 256 steps (about 5 episodes) per update on 2 workers
  batch_size: 64
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.5

eval:
  friction: [0.45]               # the ground beyond the course; the course itself is drawn per episode
  n_eval_episodes: 2
  eval_freq: 4096
checkpoint:
  save_freq: 4096
