# Quickstart: a short PPO run on the tethered fin (fufgym/FinCrawl-v0) that the README's first
# command trains and evaluates in minutes on 2 cores.
#
# Overrides only: every key not given keeps its default from agents/config.py (AgentConfig and its
# sections; the ppo section has stable-baselines3 PPO's keyword names and defaults). An unknown key
# is an error naming the allowed keys. Command-line overrides: --total_timesteps 8192,
# --ppo.learning_rate 1e-4, --env.reward.energy_weight 0.5, ...
#
# The policy acts in the residual action mode (env action.mode: residual): an action is a deviation
# from the nominal travelling wave (the paper's gait, 30 deg, 90 deg lag, 1 Hz), and with
# zero_init_action_mean the initial policy's mean action is exactly 0, so training starts at the
# traveling-wave baseline and the evaluation before training measures it. The best policy on the
# held-out friction coefficients (eval.friction) is kept in RUN/best/; `fufgym evaluate --run`
# uses it.

env_id: fufgym/FinCrawl-v0
env_config: ../env/fin_crawl.yaml    # relative to this file
env:
  fidelity: fast
  action:
    mode: residual               # a = 0 is the nominal travelling wave
name: quickstart
total_timesteps: 4096            # measured: README, "Measured times"
n_envs: null                     # null: one SubprocVecEnv worker per CPU
seed: 0
zero_init_action_mean: true      # the initial policy is the traveling-wave baseline

ppo:
  learning_rate: 0.0003
  n_steps: 128                   # per env: 256 steps (about 5 episodes) per update on 2 workers
  batch_size: 64
  n_epochs: 10
  gamma: 0.95                    # an action's effect lasts a few control steps (rate-limited commands)
  gae_lambda: 0.9
  clip_range: 0.2
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.5           # std 0.22 of the residual scale: about 3 deg of amplitude, 20 deg of phase

eval:
  friction: [0.15, 0.45, 0.85]   # held out: not among the coefficients `fufgym evaluate` reports
  eval_freq: 2048
checkpoint:
  save_freq: 2048
