# The paper-rig scene: the rig of the envs and the ground experiments by default (an env config or
# an experiment config that names no scene gets it). Use it by name:
#   gymnasium.make("fufgym/FinCrawl-v0", scene="paper-rig")      # or  scene: paper-rig  in YAML
# The values live in fufgym/envs/config.py (SceneConfig's defaults, SCENE_PRESETS);
# tests/env/test_config.py checks that this file equals them. Units: SI, degrees.
scene:
  preset: paper-rig
  name: paper-rig
  n_rays: 5                  # fin-rays on the base line
  base_length: 0.4           # L0 [m], ray spacing 0.1 m (the paper's)
  width: 0.1                 # r_out - r_in [m]
  chuck_length: 0.06         # rigid ray chuck from the inner edge [m]; the outer 0.04 m is free
  design_amplitude_deg: 30.0 # the one-wave pose the sector is cut to fit (sector 34.9 deg)
  base_height: 0.045         # ray axes above the ground [m]
  shear_modulus: 500000.0    # incompressible neo-Hookean rubber [Pa]
  thickness: 0.002           # [m]
  density: 1200.0            # [kg/m^3]
  gravity: 9.81              # [m/s^2]
  damping_time: 0.01         # Kelvin-Voigt retardation time of the rubber [s]
  friction: 0.6              # mu_s of the ground in the experiments (the envs draw mu per episode)
  kinetic_friction_ratio: 1.0
  rest_buckles: [1, -1, 1, -1]   # each bay's buckle at rest: up, down, up, down
