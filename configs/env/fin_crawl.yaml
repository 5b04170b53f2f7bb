# fufgym/FinCrawl-v0: the tethered fin of the paper's rig (base fixed at scene.base_height above
# the ground), reward from the thrust the ground's friction gives it.
#
# Overrides only: every key not given here keeps its default from fufgym/envs/config.py
# (EnvConfig and its sections); an unknown key is an error naming the allowed keys.
# Use with:  fufgym simulate --config configs/env/fin_crawl.yaml
#            gymnasium.make("fufgym/FinCrawl-v0", config="configs/env/fin_crawl.yaml")

control_frequency: 10.0        # env steps per simulated second [Hz]
fidelity: fast                 # fast | balanced | accurate (docs/accuracy.md), or a mapping of knobs
on_physics_error: truncate     # truncate | terminate | raise

gait:                          # the commands at reset; the amplitude ramps in over ramp_periods
  amplitude_deg: 30.0
  frequency_hz: 1.0            # 1 Hz (the paper's crawl: 0.125 Hz): five gait periods in a 5 s episode
  phase_lag_deg: 90.0
  ramp_periods: 0.5

action:
  mode: absolute               # absolute | residual (a = 0 is the nominal wave)
  amplitude_range_deg: [0.0, 45.0]
  phase_range_deg: [-180.0, 180.0]
  frequency_range_hz: [0.1, 2.0]

reward:
  thrust_weight: 1.0           # per N of mean X friction force over the step
  energy_weight: 1.0           # per J of positive actuator work in the step
  smoothness_weight: 0.0       # per unit of mean squared action change

randomization:
  friction: [0.1, 1.0]         # mu drawn per episode (reset(options={"friction": mu}) fixes it)
  base_height: null            # null: scene.base_height (paper-rig: 0.032 m); or a range [m]
  shear_modulus: null          # null: scene.shear_modulus (paper-rig: 1.13747 MPa); or a range [Pa]
