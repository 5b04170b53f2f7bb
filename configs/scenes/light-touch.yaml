# The light-touch scene: the fin of the assumed paper-like values, before the rig was identified
# from the paper's reported crawl. Its fin only grazes the ground (mean normal force 0.39 N against
# a weight of 1.01 N; thrust 0.19 N at mu 0.6, ten times below the paper's 1.8856 N), so its
# results hang on whether a contact happens at all (docs/calibration.md). Use it by name:
#   gymnasium.make("fufgym/FinCrawl-v0", scene="light-touch")     # or  scene: light-touch  in YAML
# The values live in fufgym/envs/config.py (SCENE_PRESETS); tests/env/test_config.py checks that
# this file equals them. Units: SI, degrees.
scene:
  preset: light-touch
  name: light-touch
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
  slope_deg: 0.0             # flat ground (> 0: uphill toward +X)
  damping_time: 0.01         # Kelvin-Voigt retardation time of the rubber [s]
  friction: 0.6              # mu_s of the ground in the experiments (the envs draw mu per episode)
  kinetic_friction_ratio: 1.0
  rest_buckles: [1, -1, 1, -1]   # each bay's buckle at rest: up, down, up, down
