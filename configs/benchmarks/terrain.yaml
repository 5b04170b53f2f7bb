# Does adapting pay on rough, changing ground? PPO (which observes the friction and slope under
# the fin), from the nominal wave and residual around the robust CMA-ES gait, against that gait
# (CMA-ES over the course distribution) and the fixed baselines, on fufgym/FinTerrain-v0
# (docs/agents.md, "Terrain").
#
#   fufgym benchmark --config configs/benchmarks/terrain.yaml
#
# The friction "mu" of the tables is the ground beyond the course; each episode's course (section
# kinds, lengths, friction 0.2-1.0, bumps, ramps) is drawn from its seed, so the evaluation's
# episodes are ten different courses, the same for every policy.
#
# Overrides only (defaults: agents/config.py, BenchmarkConfig).

name: terrain
agent: ../agents/terrain.yaml       # the training env (fast preset) and PPO's hyperparameters; relative to this file
seeds: [0, 1, 2]                    # PPO training seeds (each PPO policy: one run per seed)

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
