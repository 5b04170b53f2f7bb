# A longer PPO run on the tethered fin (fufgym/FinCrawl-v0): the configuration behind the result
# table in docs/agents.md (trained agent against traveling-wave, random and grid-search across
# friction coefficients). Ten times the quickstart's budget: 67 minutes on 2 cores beside other
# jobs at the fast preset (docs/agents.md); run it in the background:
#
#   nohup fufgym train --config configs/agents/long.yaml --run-dir runs/long > runs/long.log 2>&1 &
#   fufgym evaluate --run runs/long --policy traveling-wave random grid-search --friction 0.1 0.3 0.5 0.7 1.0
#
# Overrides only (defaults: agents/config.py; ppo keys are stable-baselines3 PPO's keywords). Like the
# quickstart, the policy acts in the residual action mode around the nominal travelling wave and
# starts exactly at it (zero_init_action_mean), so every improvement is measured against the
# traveling-wave baseline from step 0. Differences from the quickstart: 10x the steps, longer
# rollouts (better advantage estimates), a linearly decaying learning rate, a wider network, a
# wider residual phase and frequency range (the best fixed waves of the grid lag less than 90 deg
# and run slower than 1 Hz) with less exploration noise, and five held-out friction coefficients
# for choosing the best policy.

env_id: fufgym/FinCrawl-v0
env_config: ../env/fin_crawl.yaml    # relative to this file
env:
  fidelity: fast
  action:
    mode: residual
    residual_phase_deg: 180.0     # per-ray phase deviation up to +-180 deg: waves down to 45 deg of lag are reachable
    residual_frequency_hz: 0.75   # 0.25-1.75 Hz
name: long
total_timesteps: 40000
n_envs: null
seed: 1
zero_init_action_mean: true

ppo:
  learning_rate: {start: 3.0e-4, end: 0.0}   # linear decay from 3e-4 to 0 over the run
  n_steps: 256                    # per env: 512 steps (about 10 episodes) per update on 2 workers
  batch_size: 128
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: {pi: [128, 128], vf: [128, 128]}
    log_std_init: -1.75           # std 0.17 of the residual scales: 2.6 deg amplitude, 31 deg phase, 0.13 Hz

eval:
  friction: [0.15, 0.4, 0.65, 0.85, 0.95]   # held out from the reported 0.1 0.3 0.5 0.7 1.0
  eval_freq: 4000
checkpoint:
  save_freq: 4000
  keep: 3
