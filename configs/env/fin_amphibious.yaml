# fufgym/FinAmphibious-v0: a beach. The ground rises toward +X at scene.slope_deg (the rig's frame
# tilts with it, gravity tilts), the horizontal free surface meets the ground at
# amphibious.shoreline_x; the fin on the rail carriage starts wholly under water and is rewarded
# for its progress up the slope (carriage speed along +X) minus the actuators' positive work.
#
# Overrides only (defaults: fufgym/envs/config.py; docs/water.md describes every key). The values
# below are the env's own defaults (gymnasium.make("fufgym/FinAmphibious-v0") uses them).
# Use with:  gymnasium.make("fufgym/FinAmphibious-v0", config="configs/env/fin_amphibious.yaml",
#                           max_episode_steps=300)   # 30 s: time to reach the shore

control_frequency: 10.0
fidelity: fast

scene:
  slope_deg: 15.0              # the beach's slope [deg] (> 0)

amphibious:
  shoreline_x: 0.6             # X of the shoreline on the ground [m]; the fin's base runs 0-0.4 m at reset

water:
  density: 1000.0              # [kg/m^3]; water.level stays null: the shoreline places the surface
  normal_coefficient: 2.0
  tangential_coefficient: 0.05
  buoyancy: true

rail:
  carriage_mass: 0.2           # mass carried besides the fin [kg]: its weight along the slope has to be held

randomization:
  friction: [0.1, 1.0]         # ground mu_s per episode
