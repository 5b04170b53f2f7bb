# The gait-discovery benchmark at a smoke budget: every stage and every table of
# configs/benchmarks/gait-discovery.yaml in a few minutes on 2 cores (fast preset throughout,
# short episodes, two PPO seeds of a few hundred steps, CMA-ES of three generations). It shows the
# pipeline works; its numbers say nothing about which gait is better.
#
#   fufgym benchmark --config configs/benchmarks/smoke.yaml [--ray]

name: smoke
agent: ../agents/quickstart.yaml
agent_overrides:
  total_timesteps: 256
  max_episode_steps: 16
  progress_bar: true
  ppo: {n_steps: 64}
  eval: {eval_freq: 128}
  checkpoint: {save_freq: 128}
seeds: [0, 1]

cma_es:
  seeds: [0, 1]
  generations: 3
  popsize: 6

evaluation:
  friction: [0.3, 0.6, 1.0]
  episodes: 3
  env: {fidelity: fast}
  grid: coarse
