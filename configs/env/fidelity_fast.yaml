# The `fast` fidelity preset written out in full. The values live in fufgym/envs/config.py
# (FIDELITY_PRESETS; tests/env/test_config.py checks this file equals the preset). Errors and
# costs: docs/accuracy.md. Copy and edit for a custom fidelity (it is then named 'custom'):
#   fufgym simulate --config configs/env/fidelity_fast.yaml
fidelity:
  preset: fast
  name:              fast          # preset name (a changed knob makes it 'custom')
  n_radial:          5             # plate elements across the fin width
  n_per_bay:         4             # plate elements along the base between two rays (even)
  radial_grading:    1.0           # width ratio of successive radial cells outside the chucks (1: even)
  chuck_cells:       2             # radial cells within the ray chucks (null: the chuck's share of the width)
  quadrature:        gauss3        # force quadrature rule: gauss3 | gauss6 | radon7 | duffy16 | duffy25
  h_max:             0.005         # largest time step [s]
  h_min:             1e-06         # smallest time step before a ConvergenceError [s]
  rtol:              0.01          # Newton tolerance relative to the force terms
  atol:              1e-08         # Newton absolute tolerance [N]
  newton:            per-step      # per-step (factorise once per step) | modified (reuse across steps) | full
  rho_inf:           0.8           # generalised-alpha spectral radius at infinity
  max_iterations:    15            # Newton iterations per step attempt
  contact_stiffness: 3000000.0     # ground penalty per unit area [N/m^3] (the rig's ground: 1e7)
  coupling_interval: 0.01          # rail env: staggered carriage coupling interval [s]
