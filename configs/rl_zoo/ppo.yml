# PPO hyperparameters of fufgym/FinCrawl-v0 for the RL Zoo (rl_zoo3), from configs/agents/long.yaml
# (agents.zoo.zoo_hyperparams; tests/agents/test_zoo.py checks they agree). From the repository root:
#
#   python -m rl_zoo3.train --algo ppo --env fufgym/FinCrawl-v0 --gym-packages fufgym -conf configs/rl_zoo/ppo.yml
#
# env_kwargs are the env config's differences from the EnvConfig defaults (residual actions around
# the nominal travelling wave, fast preset); normalize is VecNormalize of observations and rewards
# (its gamma is PPO's); agents.zoo.ZeroActionMean starts the policy at the nominal wave. The Zoo
# evaluates on randomly drawn mu, not fufgym's held-out coefficients: compare runs with
# fufgym evaluate or fufgym benchmark.
fufgym/FinCrawl-v0:
  n_timesteps: 40000.0
  policy: MlpPolicy
  n_envs: 2
  normalize: true
  env_kwargs:
    action:
      mode: residual
      residual_phase_deg: 180.0
      residual_frequency_hz: 0.75
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  learning_rate: lin_0.0003
  clip_range: 0.2
  policy_kwargs: dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.75)
  callback:
  - agents.zoo.ZeroActionMean
