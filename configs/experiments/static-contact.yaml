# The formed fin pressed on a frictionless ground at several base heights (`fufgym experiment static-contact`).
# `scene` names the rig (configs/scenes/; paper-rig, the rig identified from the paper's reported
# crawl, or light-touch) or gives a mapping of scene values over it ({preset: NAME, key: value}).
# `fin` holds the gait and the mesh (FinSpec fields that are not the rig's). Units: SI, degrees.
scene: paper-rig
fin:
  n_radial: 5               # mesh: 5 divisions across the width ...
  n_per_bay: 4              # ... 4 per ray bay along the arc
  quadrature: gauss6
  amplitude: 30.0           # theta_i = 30 sin(2 pi f t - (i - 1) 90) deg
  frequency: 0.125          # the paper's Fig. 9: five shapes 2 s apart over one cycle (docs/calibration.md)
  phase_lag: 90.0
  offset: 0.0
  ramp_periods: 1.0         # amplitude ramped in over the first period
contact:
  normal_stiffness: 1.0e+7       # penalty per unit area [N/m^3]
  tangential_stiffness: 1.0e+7
  normal_damping: 0.0
  tangential_damping: 0.0
dynamics:
  rho_inf: 0.8
  step: 5.0e-3
  min_step: 1.0e-6
  rtol: 1.0e-6
  atol: 1.0e-8
  newton: modified
base_heights: [0.035, 0.040, 0.045, 0.050, 0.055]   # [m]; the fin's outer edge reaches 0.05 m below the base at 30 deg
