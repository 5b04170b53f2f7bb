# fufgym/FinTerrain-v0: the fin on the rail carriage over a course of ground sections drawn per
# episode: friction strips, rough ground (round bumps) and ramps up and down
# (fufgym/envs/courses.py; docs/terrain.md). The fin is formed on each episode's ground.
#
# Overrides only (defaults: fufgym/envs/config.py; the env puts reward.speed_weight 100 beneath
# any config). The `terrain` section selects the terrain env in `fufgym simulate`.

control_frequency: 10.0
fidelity: fast

rail:
  carriage_mass: 1.0           # mass carried besides the fin [kg]
  rail_damping: 0.0            # viscous drag on the carriage [N s/m]

reward:
  speed_weight: 100.0          # per m/s of mean carriage speed over the step: 1 cm/s is worth 1 per step,
                               # 30 times the nominal wave's positive work per step (about 0.03 J)
  energy_weight: 1.0

terrain:
  course_start: -0.1           # [m]; the fin's base runs from 0 to 0.4 m at reset
  course_length: 1.5           # [m]
  section_length: [0.05, 0.2]  # [m]
  friction: [0.2, 1.0]         # mu_s of each section
  kinds: [friction, rough, ramp]   # the terrain benchmark's course (docs/agents.md, "Terrain"); the env's
                                   # default adds soft (soft soil over a pit: terrain.soil, docs/terrain.md)
  relief_start: -0.1           # relief from the course's start: under the fin from the first step
  bump_height: [0.002, 0.006]  # [m]
  bump_radius: [0.01, 0.03]    # [m]
  bump_density: 150.0          # bumps per m^2 of rough ground
  lateral_extent: [-0.02, 0.14]  # [m] across the fin (0..0.12 m)
  ramp_slope_deg: [-10.0, 10.0]  # steepest slope of a ramp [deg]
  observe_ground: true         # observation adds ground_friction and ground_slope
