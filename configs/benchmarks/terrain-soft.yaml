# The terrain benchmark (configs/benchmarks/terrain.yaml) on the env's default course, which adds
# soft sections (soft soil over a pit, ruts kept in the ground; docs/terrain.md) to the friction
# strips, bumps and ramps: PPO from the nominal wave and residual around the robust CMA-ES gait,
# against that gait and the fixed baselines (docs/agents.md, "Terrain").
#
#   fufgym benchmark --config configs/benchmarks/terrain-soft.yaml
#
# The same budgets as terrain.yaml; its episodes cost about 1.2 times as much (docs/performance.md,
# "FinTerrain-v0 per course kind"): about 4 hours on one 2-core machine (CMA-ES 31 min measured,
# then 6 PPO runs of about 30 min each, then the evaluation).
#
# Overrides only (defaults: agents/config.py, BenchmarkConfig).

name: terrain-soft
agent: ../agents/terrain.yaml       # the training env (fast preset) and PPO's hyperparameters; relative to this file
seeds: [0, 1, 2]                    # PPO training seeds (each PPO policy: one run per seed)
agent_overrides:                    # the env's default course kinds, soft sections included
  env: {terrain: {kinds: [friction, rough, ramp, soft]}}

cma_es:
  targets: [robust]
  robust_friction: [0.6]            # one objective: the mean reward over the same `episodes` courses
  seeds: [0]
  generations: 8                    # x 11 candidates (CMA-ES's default for 11 parameters)
  episodes: 3                       # courses per candidate

evaluation:
  friction: [0.6]
  episodes: 10                      # courses (randomised starts) per policy
  env: {fidelity: fast}
  grid: coarse
  policies: [traveling-wave, grid-search, cma-es-robust, ppo, ppo-cma-es]

ppo_cma_es:                         # PPO residual around the robust CMA-ES gait: a = 0 is that gait
  residual_amplitude_deg: 10.0
  residual_phase_deg: 45.0
  residual_frequency_hz: 0.25
