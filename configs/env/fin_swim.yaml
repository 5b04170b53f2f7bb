# fufgym/FinSwim-v0: the fin in deep water, off any ground (the scene has no ground contact), on a
# carriage sliding freely along X; reward from the swimming speed along swim.direction_x minus the
# actuators' positive work. swim.tethered: true fixes the base and rewards the water's thrust.
#
# Overrides only (defaults: fufgym/envs/config.py; docs/water.md describes every key).
# Use with:  gymnasium.make("fufgym/FinSwim-v0", config="configs/env/fin_swim.yaml")
# (gymnasium.make("fufgym/FinSwim-v0") adds the water, swim and rail sections by itself.)

control_frequency: 10.0
fidelity: fast

water:
  density: 1000.0              # [kg/m^3]
  level: null                  # free surface height along the world's up [m]; null: deep water
  normal_coefficient: 2.0      # C_n [-], a flat plate broadside
  tangential_coefficient: 0.05 # C_t [-], skin friction
  current: [0.0, 0.0, 0.0]     # water velocity in the rig's frame [m/s]
  buoyancy: true

swim:
  tethered: false              # true: base fixed, reward from thrust (then rail must be null)
  direction_x: -1              # the nominal wave (toward +X) swims toward -X

rail:
  carriage_mass: 1.0           # mass carried besides the fin [kg]
  rail_damping: 0.0            # viscous drag on the carriage [N s/m]; the carriage itself feels no water

reward:
  speed_weight: 1.0            # per m/s of mean speed along direction_x over the step
  energy_weight: 1.0           # per J of positive actuator work
