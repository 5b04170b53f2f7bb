# The paper-rig scene: the rig of the envs and the ground experiments by default (an env config or
# an experiment config that names no scene gets it), identified by `fufgym calibrate` from the
# paper's reported crawl (docs/calibration.md). Use it by name:
#   gymnasium.make("fufgym/FinCrawl-v0", scene="paper-rig")      # or  scene: paper-rig  in YAML
# The values live in fufgym/envs/config.py (SceneConfig's defaults, SCENE_PRESETS);
# tests/env/test_config.py checks that this file equals them. Units: SI, degrees.
# Each value is marked: given (by the paper), fitted (by the calibration, to the paper's
# 1.8856 N mean thrust on the 20 x 16 reference mesh), assumed (kept at its assumed value inside
# its plausible range; fufgym/calibration/parameters.py gives every range and source), or chosen.
scene:
  preset: paper-rig
  name: paper-rig
  n_rays: 5                  # given: five fin-rays on the base line
  base_length: 0.4           # given: L0 [m], ray spacing 0.1 m
  width: 0.12                # fitted (at the top of its range, 80-120 mm): r_out - r_in [m]
  chuck_length: 0.06         # assumed (40-80 mm): rigid ray chuck from the inner edge [m]; the outer 0.06 m is free
  design_amplitude_deg: 30.0 # assumed (20-40 deg): the one-wave pose the sector is cut to fit, the paper's 30 deg gait
  base_height: 0.032         # start value kept (20-50 mm): the lowest base at which the chuck's face touches the
                             # ground at 30 deg without pressing into it (0.06 sin 30 deg + 0.004 / 2) [m]
  shear_modulus: 1137470.0   # fitted (Shore 30A-70A by Gent's relation, 0.38-1.85 MPa): about Shore 58A [Pa]
  thickness: 0.004           # fitted (at the top of its range, 1-4 mm): rubber sheet [m]
  density: 1200.0            # assumed (1000-1300 kg/m^3): rubber compounds [kg/m^3]
  gravity: 9.81              # given: [m/s^2]
  slope_deg: 0.0             # given: the paper crawls on flat ground (> 0: uphill toward +X)
  damping_time: 0.01         # assumed: Kelvin-Voigt retardation time of the rubber [s] (docs/physics.md)
  friction: 0.6              # assumed (0.5-1.0, dry rubber on a hard floor): mu_s of the ground in the experiments
                             # (the envs draw mu per episode; the paper sweeps it)
  kinetic_friction_ratio: 1.0  # assumed: one coefficient, mu_k = mu_s
  rest_buckles: [1, -1, 1, -1]   # chosen: each bay's buckle at rest (up, down, up, down), the lowest-energy pattern
                                 # every preset's mesh holds (docs/calibration.md, section 1)
