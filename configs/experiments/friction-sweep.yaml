# The crawl of crawl.yaml for several friction coefficients (`fufgym experiment friction-sweep`).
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
  step: 1.0e-2              # largest step [s]; adaptive below it (stick-slip events cut it)
  min_step: 1.0e-6
  rtol: 1.0e-3              # Newton tolerance relative to the force terms
  # step and rtol (chosen over 5 ms and 1e-6): against full Newton at rtol 1e-8 and 2.5 ms on
  # the same mesh, the last-cycle thrust moves by <= 0.13 % (coarse) and <= 0.30 % (medium) and
  # marker M by <= 0.23 mm, for 1.5-1.8x less time (docs/performance.md, "The crawl over a whole
  # gait period").
  atol: 1.0e-8
  newton: modified
periods: 3.0                # one ramp period and two steady ones; means use the last
frictions: [0.2, 0.4, 0.6, 0.8, 1.0]   # mu_s = mu_k for each run
