# A longer PPO run on the tethered fin (fufgym/FinCrawl-v0): the configuration behind the result
# table in docs/agents.md (trained agent against traveling-wave, random and grid-search across
# friction coefficients). About 12 times the quickstart's budget: roughly an hour on 2 idle
# cores at the fast preset; run it in the background:
#
#   nohup fufgym train --config configs/agents/long.yaml --run-dir runs/long > runs/long.log 2>&1 &
#   fufgym evaluate --run runs/long --policy traveling-wave random grid-search --friction 0.1 0.3 0.5 0.7 1.0
#
# Overrides only (defaults: agents/config.py; ppo keys are stable-baselines3 PPO's keywords). Like the
# quickstart, the policy acts in the residual action mode around the nominal travelling wave and
# starts exactly at it (zero_init_action_mean), so every improvement is measured against the
# traveling-wave baseline from step 0. Differences from the quickstart: 12x the steps, longer
# rollouts (better advantage estimates), a linearly decaying learning rate, a wider network, and
# five held-out friction coefficients for choosing the best policy.

env_id: fufgym/FinCrawl-v0
env_config: configs/env/fin_crawl.yaml
env:
  fidelity: fast
  action:
    mode: residual
name: long
total_timesteps: 50000
n_envs: null
seed: 1
zero_init_action_mean: true

ppo:
  learning_rate: lin_0.0003       # RL Zoo style: linear decay from 3e-4 to 0
  n_steps: 512                    # per env: 1024 steps (about 20 episodes) per update on 2 workers
  batch_size: 128
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: {pi: [128, 128], vf: [128, 128]}
    log_std_init: -1.5

eval:
  friction: [0.15, 0.4, 0.65, 0.85, 0.95]   # held out from the reported 0.1 0.3 0.5 0.7 1.0
  eval_freq: 5000
checkpoint:
  save_freq: 5000
  keep: 3
