"""The Gymnasium environments of the crawling fin.

FinCrawlEnv (fufgym/FinCrawl-v0): the tethered fin of the paper's rig, its base fixed at a base
height above the ground; reward from the thrust the ground's friction gives it.
FinCrawlRailEnv (fufgym/FinCrawlRail-v0): the same fin on a carriage sliding freely along X;
reward from forward speed.
FinTerrainEnv (fufgym/FinTerrain-v0): the rail over a course of friction strips, rough ground,
ramps and soft soil drawn per episode; optionally the ground under the fin is observed.

One env step is one control interval (1 / control_frequency, default 0.1 s): the action becomes
ray commands (fufgym.envs.task.ActionMapping), the kinematics' rate limiter moves the rays
smoothly towards them, the physics integrates the interval, and the reward terms, observation and
info are computed from named measurements. Episodes start from the formed fin with flat rays;
the nominal wave's amplitude ramps in over gait.ramp_periods (the action can change the commands
from the first step, the ramp scales all amplitudes until it ends).
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np

from physics.errors import FormationError, PhysicsError

from fufgym.configuration import ConfigError, merge, read_config
from fufgym.envs import courses
from fufgym.envs.config import EnvConfig, load_config
from fufgym.envs.simulation import SOIL_NAME, FinModel, Simulation, check_chuck_resolved, fin_spec
from fufgym.envs.task import ActionMapping, ObservationLayout, is_real_number, reward_terms, total_reward
from fufgym.envs.threads import limit_physics_threads


# The water envs' config sections and the envs that take them (for the dry envs' errors).
WET_SECTION_ENVS = {
    "water": "fufgym/FinSwim-v0 and fufgym/FinAmphibious-v0 take",
    "swim": "fufgym/FinSwim-v0 takes",
    "amphibious": "fufgym/FinAmphibious-v0 takes",
}


class FinCrawlEnv(gym.Env):
    """The tethered crawling fin.

    Args:
        render_mode: None, "rerun" (one .rrd per episode in config.recording.folder, or a
            stream; see fufgym.recording; the path is printed on stderr at each reset) or
            "rgb_array" (render() returns a picture of the fin, fufgym.rendering: for
            gymnasium.wrappers.RecordVideo and SB3's VecVideoRecorder).
        config: None (defaults), an EnvConfig, a mapping or a YAML path.
        **overrides: top-level EnvConfig keys (sections as mappings), merged over `config`;
            e.g. fidelity="balanced", reward={"energy_weight": 0.5}.

    Attributes:
        config: the resolved EnvConfig.
        sim: the episode's fufgym.envs.simulation.Simulation (None before reset).
        last_measurements: fin.measure() of the state after the last reset/step.
        observation_layout: ObservationLayout (name -> slice, units).
        action_mapping: ActionMapping (action -> ray commands).

    reset(options=...) accepts "friction" (mu_s; envs with ground only), "base_height" [m],
    "shear_modulus" [Pa] to fix that parameter for the episode instead of drawing it.
    """

    metadata = {"render_modes": ["rerun", "rgb_array"], "render_fps": 10}
    rail = False
    terrain = False
    ground = True  # the scene has the ground plane's contact (the swim env has none)
    water = False  # the scene has water (config.water)
    # The config sections of the water envs, which the dry envs refuse; a water env lists its own.
    wet_sections: tuple[str, ...] = ()
    # Config values an env puts beneath a config given as None, a mapping or a YAML path (an
    # EnvConfig instance is taken as it is).
    env_defaults: dict = {}

    def __init__(self, render_mode: str | None = None, config=None, **overrides):
        limit_physics_threads()
        cfg = self._settle_config(self._load_config(config, overrides))
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        check_chuck_resolved(fin_spec(cfg, cfg.scene.base_height, cfg.scene.shear_modulus))
        self.config: EnvConfig = cfg
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, render_fps=cfg.control_frequency)
        n = cfg.scene.n_rays
        self.action_mapping = ActionMapping(n, cfg.action, cfg.gait)
        observe = self.terrain and cfg.terrain.observe_ground
        self.observation_layout = ObservationLayout(
            n, cfg.observation.edge_heights, rail=self.rail, ground=observe, contact=self.ground, water=self.water,
            relief=observe and courses.has_relief(cfg.terrain), soil=observe and courses.has_soil(cfg.terrain),
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(self.action_mapping.dim,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(self.observation_layout.size,), dtype=np.float32)
        self._models: dict = {}
        self.sim: Simulation | None = None
        self.episode_parameters: dict = {}
        self._failed = False
        self._step_index = 0
        self._last_thrust = 0.0
        self._last_obs = None
        self._prev_action = self.action_mapping.nominal_action().astype(np.float64)
        self._recorder = None
        self._renderer = None
        self.last_measurements: dict = {}

    # ---- configuration ----------------------------------------------------------------------
    def _load_config(self, config, overrides: dict) -> EnvConfig:
        """The EnvConfig of `config` and the keyword overrides, over env_defaults."""
        if not self.env_defaults or isinstance(config, EnvConfig):
            return load_config(config, **overrides)
        if not isinstance(config, (str, Path)):
            return load_config(merge(self.env_defaults, dict(config or {})), **overrides)
        try:
            return load_config(merge(self.env_defaults, read_config(EnvConfig, config)), **overrides)
        except ConfigError:
            load_config(config)  # an error of the file itself is reported with its name
            raise

    def _settle_config(self, cfg: EnvConfig) -> EnvConfig:
        """cfg with this env's sections filled in (defaults where null); ValueError for a section
        this env does not take."""
        if self.rail and cfg.rail is None:
            cfg = load_config(cfg, rail={})
        if not self.rail and cfg.rail is not None:
            raise ValueError("the tethered FinCrawl env takes no rail config (rail: null); use fufgym/FinCrawlRail-v0")
        if self.terrain and cfg.terrain is None:
            cfg = load_config(cfg, terrain={})
        if not self.terrain and cfg.terrain is not None:
            raise ValueError("only fufgym/FinTerrain-v0 takes a terrain config (terrain: null for uniform ground)")
        for name, takers in WET_SECTION_ENVS.items():
            if getattr(cfg, name) is not None and name not in self.wet_sections:
                raise ValueError(f"only {takers} a {name} config; this env takes {name}: null")
        return cfg

    # ---- episode parameters -----------------------------------------------------------------
    def _draw(self, options: dict) -> dict:
        """friction (with ground only), base_height, shear_modulus of the episode: options first,
        else drawn in that order from np_random over the configured ranges (a fixed range draws
        nothing)."""
        allowed = ("friction", "base_height", "shear_modulus") if self.ground else ("base_height", "shear_modulus")
        unknown = [k for k in options if k not in allowed]
        if unknown:
            raise ValueError(f"unknown reset option {unknown[0]!r}; allowed options: {', '.join(allowed)}")
        r, s = self.config.randomization, self.config.scene
        ranges = {"friction": r.friction, "base_height": r.base_height or (s.base_height,) * 2, "shear_modulus": r.shear_modulus or (s.shear_modulus,) * 2}
        out = {}
        for name in allowed:
            if name in options:
                if not is_real_number(options[name]):
                    raise ValueError(f"reset option {name} = {options[name]!r} must be a number (int or float), got {type(options[name]).__name__}")
                value = float(options[name])
                if not math.isfinite(value) or value < 0 or (value == 0 and name != "friction"):
                    raise ValueError(f"reset option {name} = {options[name]!r} must be a finite number {'>= 0' if name == 'friction' else '> 0'}")
                out[name] = value
            else:
                lo, hi = ranges[name]
                out[name] = float(lo) if lo == hi else float(self.np_random.uniform(lo, hi))
        return out

    def _model(self, base_height: float, shear_modulus: float) -> FinModel:
        key = (base_height, shear_modulus)
        if key not in self._models:
            if len(self._models) >= 4:
                self._models.pop(next(iter(self._models)))
            self._models[key] = FinModel(self.config, base_height, shear_modulus)
        return self._models[key]

    # ---- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        params = self._draw(dict(options or {}))
        model = self._model(params["base_height"], params["shear_modulus"])
        # Drawn after the episode parameters, so a seed's mu, base height and modulus do not
        # depend on whether the start is perturbed.
        displacement = model.start_displacement(self.np_random, self.config.randomization.start_perturbation)
        # The ground before the start state, whose contact history and forces depend on it.
        start = self._prepare_ground(model, params)
        self.sim = Simulation(model, params.get("friction"), rail=self.config.rail if self.rail else None, q_start=model.displaced(displacement, start))
        self.episode_parameters = params
        self._failed = False
        self._step_index = 0
        self._last_thrust = 0.0
        self._prev_action = self.action_mapping.nominal_action().astype(np.float64)
        meas = self.sim.measure()
        self.last_measurements = meas
        obs = self._observation(meas)
        info = self._base_info(meas)
        self._last_obs = obs
        if self.render_mode == "rerun":
            self._recording().start_episode(self, meas, info)
        return obs.copy(), info

    def step(self, action):
        if self.sim is None:
            raise RuntimeError("call reset() before step()")
        if self._failed:
            raise RuntimeError("the episode ended with a physics error; call reset()")
        a = self.action_mapping.check(action)  # ValueError for NaN/Inf, clipped to [-1, 1]
        commands = self.action_mapping.commands(a)
        cfg = self.config
        t_end = (self._step_index + 1) / cfg.control_frequency
        self.sim.apply(commands)
        try:
            summary = self.sim.advance(t_end)
            meas = self.sim.measure()
        except PhysicsError as exc:
            if cfg.on_physics_error == "raise":
                raise
            self._failed = True
            terms = {name: 0.0 for name in reward_terms(cfg, thrust=0.0, speed=0.0 if self.rail else None, positive_work=0.0, action_change_sq=0.0)}
            info = dict(self._failure_info(), physics_error=f"{type(exc).__name__}: {exc}", reward_terms=terms)
            terminated = cfg.on_physics_error == "terminate"
            return self._last_obs.copy(), 0.0, terminated, not terminated, info
        self._step_index += 1
        change = float(np.mean((a - self._prev_action) ** 2))
        self._prev_action = a
        thrust, distance = self._forward(summary.thrust), self._forward(summary.distance)
        speed = distance / summary.duration if self.rail else None
        terms = reward_terms(cfg, thrust=thrust, speed=speed, positive_work=summary.positive_work, action_change_sq=change)
        reward = total_reward(terms)
        self._last_thrust = thrust
        self.last_measurements = meas
        obs = self._observation(meas)
        self._last_obs = obs
        info = self._base_info(meas)
        info.update(
            reward_terms=terms,
            thrust=thrust,
            positive_work=summary.positive_work,
            mean_positive_power=summary.positive_work / summary.duration,
            physics_steps=summary.physics_steps,
            rejected_steps=summary.rejected_steps,
            action=a.copy(),
        )
        if self.rail:
            info.update(speed=speed, distance=distance)
        if self.render_mode == "rerun":
            self._recording().log_step(self, meas, info, reward)
        return obs.copy(), reward, False, False, info

    def runtime_info(self) -> dict:
        """The process this env runs in: numba's thread count, the BLAS/OpenMP thread variables
        (vector-env workers should report 1 everywhere) and the process CPU time [s]."""
        import os
        import time

        import numba

        info = {"numba": int(numba.get_num_threads()), "cpu_seconds": time.process_time(), "pid": os.getpid()}
        for var in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
            info[var] = os.environ.get(var)
        return info

    def render(self):
        """render_mode "rgb_array": an (H, W, 3) uint8 picture of the fin now (fufgym.rendering).
        render_mode "rerun" logs during reset and step, so render() returns None; so does no mode."""
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                from fufgym.rendering import FinRenderer

                self._renderer = FinRenderer()
            return self._renderer.frame(self)
        return None

    def close(self):
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
        self.sim = None

    # ---- pieces -----------------------------------------------------------------------------
    @classmethod
    def recorder_class(cls):
        """The rerun recorder of this env's episodes (fufgym.recording.RerunRecorder; the water envs
        draw the free surface too): what render_mode="rerun", RecordEpisodes, `fufgym simulate
        --rrd` and the agents' recordings use."""
        from fufgym.recording import RerunRecorder

        return RerunRecorder

    def _recording(self):
        if self._recorder is None:
            self._recorder = self.recorder_class()(self.config.recording, announce=True)
        return self._recorder

    def _forward(self, x_value: float) -> float:
        """An X quantity (force, displacement) along the task's forward direction: +X here (the
        crawl direction); the swim env counts its swimming direction."""
        return x_value

    def _prepare_ground(self, model: FinModel, params: dict) -> np.ndarray | None:
        """Set the episode's ground on the model's contact before the episode's Simulation starts
        (uniform ground: no field, the Simulation sets the episode's mu; FinTerrainEnv draws its
        course here). Returns the formed fin to start from on that ground, None: model.q0."""
        if model.contact is not None:
            model.contact.friction_field = None
        return None

    def _observation(self, meas: dict) -> np.ndarray:
        sim = self.sim
        theta, dtheta, psi, cmd = sim.gait()
        values = {
            "ray_angle": theta,
            "ray_rate": dtheta,
            "gait_phase": (math.sin(psi), math.cos(psi)),
            "amplitude_command": cmd.amplitude,
            "phase_command": np.mod(cmd.phase + np.pi, 2 * np.pi) - np.pi,
            "frequency_command": cmd.frequency,
            "thrust": self._last_thrust,
        }
        if self.ground:
            values["contact_fraction"] = meas["ground/contact_fraction"]
        if self.water:
            values["wetted_fraction"] = meas["water/wetted_fraction"]
        if "edge_height" in self.observation_layout:
            values["edge_height"] = sim.model.edge_heights(sim.state)
        if self.rail:
            values["carriage_velocity"] = sim.carriage_v
        if "ground_friction" in self.observation_layout:
            values["ground_friction"] = float(np.mean(meas["ground/mu_s"]))
        if "ground_slope" in self.observation_layout:
            values["ground_slope"] = ground_slope(meas)
        if "ground_sinkage" in self.observation_layout:
            values["ground_sinkage"] = meas[f"{SOIL_NAME}/mean_sinkage"]
        return self.observation_layout.pack(values)

    def _base_info(self, meas: dict) -> dict:
        info = self._failure_info()
        info["marker_M"] = np.asarray(meas["marker/M"], float).copy()
        if self.ground:
            info.update(
                contact_fraction=float(meas["ground/contact_fraction"]),
                n_contact=int(meas["ground/n_contact"]),
                contact_area=float(meas["ground/contact_area"]),
                normal_force=float(meas["ground/total_normal"]),
                friction_force=np.asarray(meas["ground/total_friction"], float).copy(),
                marker_M_in_contact=bool(meas["ground/in_contact/M"]),
            )
        if self.water:
            info.update(water_force=np.asarray(meas["water/force"], float).copy(), wetted_fraction=float(meas["water/wetted_fraction"]))
        return info

    def _failure_info(self) -> dict:
        """The info that needs no measurement: time, the episode's parameters, the carriage."""
        sim = self.sim
        info = {"time": sim.t}
        if self.ground:
            info["friction"] = sim.friction
        info.update(base_height=self.episode_parameters["base_height"], shear_modulus=self.episode_parameters["shear_modulus"], fidelity=self.config.fidelity.name)
        if self.rail:
            info.update(carriage_position=sim.carriage_x, carriage_velocity=sim.carriage_v)
        return info


class FinCrawlRailEnv(FinCrawlEnv):
    """The fin on a carriage sliding freely along X (config.rail: carriage mass, rail damping):
    it crawls; reward from its forward speed. The observation adds carriage_velocity."""

    rail = True


COURSE_DRAWS = 5  # courses FinTerrainEnv draws at most per reset until the fin forms on one


def ground_slope(meas: dict) -> float:
    """The mean slope dh/dx [-] of the ground under the fin's touching contact points (0 where none
    touches): -n_x / n_z of each point's normal force, which lies along the ground's normal."""
    touching = np.asarray(meas["ground/state"]) != 0
    if not touching.any():
        return 0.0
    normal = np.asarray(meas["ground/normal_force"], float)[touching]
    return float(np.mean(-normal[:, 0] / normal[:, 2]))


class FinTerrainEnv(FinCrawlRailEnv):
    """The fin on the rail over a course (config.terrain, fufgym.envs.courses): sections across X of
    random lengths and friction coefficients, flat, rough (round bumps), ramps up and down or
    soft soil, drawn per episode from np_random, so a gait that suits one section meets another
    as the fin crawls on. With terrain.observe_ground the observation adds ground_friction (the
    mean mu_s under the fin's contact points), where the course has relief ground_slope (the mean
    slope along X under them) and where it can have soft sections ground_sinkage (the mean
    sinkage of the points the soil carries); without it the ground is hidden. info holds them
    either way (with soft sections also soil_contact and deepest_rut), and info["course"] (at
    reset) the sections as (x_start, x_end, kind, mu_s, rise [m], bumps, soil modulus)."""

    terrain = True
    # On the rail the crawl is slow (a few mm/s): a speed weight of 1 s/m would leave the energy
    # term 10 times larger than the speed term, and standing still the best gait.
    env_defaults = {"reward": {"speed_weight": 100.0}}

    def course(self, friction: float) -> list:
        """The Sections (fufgym.envs.courses.Section) of a course drawn from np_random; `friction`
        (the episode's mu) holds beyond the course."""
        return courses.draw_course(self.np_random, self.config.terrain)

    def _prepare_ground(self, model: FinModel, params: dict) -> np.ndarray | None:
        """Draw the course and set it on the contact; with relief the fin is formed on it (a few
        tenths of a second per reset on the fast preset). A course whose relief flips a bay of the
        formed fin off its buckle branch is drawn again (up to COURSE_DRAWS times: the course
        distribution excludes those); then the FormationError is raised."""
        ratio, terrain = self.config.scene.kinetic_friction_ratio, self.config.terrain
        contact, mu = model.contact, float(params["friction"])
        for attempt in range(COURSE_DRAWS):
            self._course = self.course(mu)
            contact.friction_field = courses.friction_field(self._course, (mu, ratio * mu), ratio)
            if not courses.has_relief(terrain):
                return None
            if model.soil is not None:
                model.soil.set_patches(courses.soil_patches(self._course, terrain, ratio), courses.rut_grid(self._course, terrain))
            contact.set_field(courses.height_field(self._course, terrain.soil.depth if terrain.soil is not None else 0.0))
            try:
                return model.form_on_ground()
            except FormationError:
                if attempt == COURSE_DRAWS - 1:
                    raise
        return None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        info["course"] = [s.summary() for s in self._course]
        return obs, info

    def _base_info(self, meas: dict) -> dict:
        info = super()._base_info(meas)
        info["ground_friction"] = float(np.mean(meas["ground/mu_s"]))
        info["ground_slope"] = ground_slope(meas)
        if self.sim.model.soil is not None:
            info.update(ground_sinkage=float(meas[f"{SOIL_NAME}/mean_sinkage"]), soil_contact=int(meas[f"{SOIL_NAME}/n_contact"]), deepest_rut=float(meas.get(f"{SOIL_NAME}/deepest_rut", 0.0)))
        return info
