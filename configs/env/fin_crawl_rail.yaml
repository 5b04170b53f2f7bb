# fufgym/FinCrawlRail-v0: the fin on a carriage that slides freely along X (a frictionless rail
# carrying the robot's mass): it crawls; reward from its forward speed.
#
# Overrides only (defaults: fufgym/envs/config.py). The `rail` section selects the rail env in
# `fufgym simulate`; gymnasium.make("fufgym/FinCrawlRail-v0") adds it by itself.

control_frequency: 10.0
fidelity: fast

rail:
  carriage_mass: 1.0           # mass carried besides the fin [kg]
  rail_damping: 0.0            # viscous drag on the carriage [N s/m]

reward:
  speed_weight: 1.0            # per m/s of mean carriage speed over the step
  energy_weight: 1.0

randomization:
  friction: [0.1, 1.0]
