# The gait-discovery benchmark of docs/agents.md: PPO over five training seeds, from the paper's
# wave and residual around the robust CMA-ES gait, against CMA-ES (one robust gait for every mu,
# and one oracle gait per mu) and the fixed baselines, evaluated on the accurate preset at five
# friction coefficients, five randomised starts each.
#
#   fufgym benchmark --config configs/benchmarks/gait-discovery.yaml            # local processes
#   fufgym benchmark --config configs/benchmarks/gait-discovery.yaml --ray      # a local Ray instance
#   fufgym benchmark --config configs/benchmarks/gait-discovery.yaml --ray-address HOST:6379
#
# Every stage is cached in results/benchmarks/gait-discovery/ (CMA-ES results, PPO runs,
# evaluation episodes, each keyed by what it depends on, the physics included): rerunning the
# command after a change of the rig recomputes what the change touches and rewrites every table.
# The cost of each stage and how many machines it needs: docs/agents.md, "The benchmark".
#
# Overrides only (defaults: agents/config.py, BenchmarkConfig).

name: gait-discovery
agent: ../agents/long.yaml          # the training env (fast preset) and PPO's hyperparameters; relative to this file
seeds: [0, 1, 2, 3, 4]

cma_es:
  seeds: [0, 1, 2]
  generations: 30                   # x 11 candidates (CMA-ES's default for 11 parameters)
  episodes: 1                       # per candidate and mu; every candidate meets the same start

evaluation:
  friction: [0.1, 0.3, 0.5, 0.7, 1.0]
  episodes: 5                       # randomised starts per run and mu
  env: {fidelity: accurate}
  grid: default                     # grid-search's 60 waves
  policies: [traveling-wave, random, grid-search, cma-es-robust, cma-es-oracle, ppo, ppo-cma-es]

ppo_cma_es:                         # PPO residual around the robust CMA-ES gait: a = 0 is that gait
  residual_amplitude_deg: 10.0
  residual_phase_deg: 45.0
  residual_frequency_hz: 0.25
