"""Config -> scene, and one episode's simulation (the physics side of the env).

`FinModel` is the fin of one set of physical parameters and fidelity: the Fin scene with ground
contact (except in the swim env, which has no ground: its scene computes no contact), water
(config.water: resistive drag and buoyancy, physics.effects.fluid) and material damping, and its
formed shape (flat rays; the gait's amplitude ramp starts from it). `Simulation` integrates one
episode on a FinModel: it applies ray commands through the rate-limited kinematics, advances
one control interval, and accumulates what the task needs over that interval from per-step data
that costs little (the contact history the integrator already stores, the water's force, and the
ray torques):

- thrust: the time mean of the X force of the surroundings on the fin, ground friction plus
  water (trapezoid rule over the physics steps) [N];
- positive work: Int sum_i max(tau_i theta_i', 0) dt of the ray actuators (trapezoid rule over
  the physics steps; the torque comes from the forces of each step's converged Newton iterate:
  fin.ray_reactions with the integrator's last_residual) [J].

The rail carriage (FinCrawlRail-v0) is coupled explicitly (staggered): each control interval is
split into coupling intervals of fidelity.coupling_interval; over one, the carriage moves with the
constant acceleration a = (F_x - c v) / (m_carriage + m_fin), F_x the X force of the ground and
the water on the fin at the interval's start, c the rail damping; the fin's ray poses follow that
motion (extras["carriage"], physics.fin.carriage_motion). Treating the fin as moving rigidly with
the carriage neglects the fin's own X momentum changes relative to the carriage; the explicit
coupling error is first order in the interval (docs/accuracy.md measures it).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from physics.effects.base import EvaluationContext
from physics.effects.contact import GroundContact, Plane, plate_nodes
from physics.effects.fluid import ResistiveDrag, Water
from physics.effects.heightfield import HeightField, HeightFieldContact
from physics.effects.material_damping import KelvinVoigtDamping
from physics.effects.soil import SoftGroundContact
from physics.fin import Fin, FinSpec, carriage_motion
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.rays import RayKinematics

from fufgym.envs.config import UNUSED_LAW_CONSTANTS, ConfigError, EnvConfig, Fidelity, SceneConfig
from fufgym.envs.courses import feature_capacity, has_relief, has_soil, soil_of

CONTACT_NAME = "ground"
HISTORY_KEY = f"contact/{CONTACT_NAME}"
WATER_NAME = "water"
SOIL_NAME = "soil"

# Formed shapes are static solves (0.1-1 s); they depend only on the spec, shared per process.
_FORM_CACHE: dict = {}
_FORM_CACHE_SIZE = 16


def rig_fin_spec(scene: SceneConfig, *, amplitude: float, frequency: float, phase_lag: float, offset: float, ramp_periods: float, n_radial: int, n_per_bay: int, quadrature: str, radial_grading: float = 1.0, chuck_cells: int | None = None) -> FinSpec:
    """The FinSpec of the rig `scene` with a nominal gait (amplitude, phase_lag and offset [deg],
    frequency [Hz], ramp over ramp_periods periods) and a mesh (n_radial x n_per_bay cells per
    bay, the quadrature rule, the radial grading: width ratio of successive radial cells outside
    the chuck; the radial cells within the chuck, None for its share of the width).

    Every FinSpec field the fin depends on comes from here: the rig's from scene.fin_fields(), the
    gait and the mesh from the arguments; none is left to FinSpec's own defaults (the physics
    layer's, not the rig's). A FinSpec field this function does not know (one added to physics)
    raises TypeError until the rig says what it is."""
    values = {
        **scene.fin_fields(),
        "amplitude": float(amplitude), "frequency": float(frequency), "phase_lag": float(phase_lag), "offset": float(offset),
        "ramp_periods": float(ramp_periods), "n_radial": int(n_radial), "n_per_bay": int(n_per_bay), "quadrature": quadrature,
        "radial_grading": float(radial_grading), "chuck_cells": None if chuck_cells is None else int(chuck_cells),
    }
    unset = [f.name for f in dataclasses.fields(FinSpec) if f.name not in values and f.name not in UNUSED_LAW_CONSTANTS]
    if unset:
        raise TypeError(f"FinSpec field(s) {', '.join(unset)} have no value from the rig: add them to SceneConfig.fin_fields (fufgym/envs/config.py) or to rig_fin_spec's gait and mesh")
    return FinSpec(**values)


def fin_spec(config: EnvConfig, base_height: float, shear_modulus: float) -> FinSpec:
    """The FinSpec of an env config at one episode's base height [m] and shear modulus [Pa]."""
    g, f = config.gait, config.fidelity
    scene = dataclasses.replace(config.scene, base_height=float(base_height), shear_modulus=float(shear_modulus))
    return rig_fin_spec(
        scene, amplitude=g.amplitude_deg, frequency=g.frequency_hz, phase_lag=g.phase_lag_deg, offset=g.offset_deg, ramp_periods=g.ramp_periods,
        n_radial=f.n_radial, n_per_bay=f.n_per_bay, quadrature=f.quadrature, radial_grading=f.radial_grading, chuck_cells=f.chuck_cells,
    )


def check_chuck_resolved(spec: FinSpec) -> None:
    """The Fin ties each ray's chuck to the plate nodes within chuck_length of the inner edge and
    puts a node line at the chuck's end (physics.fin.Fin), which takes two radial divisions or
    more; one division holds the chuck only if it spans the whole width. Raise ConfigError
    naming the field otherwise."""
    if spec.n_radial < 2 and spec.chuck_length < spec.width:
        raise ConfigError(f"fidelity.n_radial = {spec.n_radial} cannot hold the {spec.chuck_length} m ray chuck of the {spec.width} m wide fin; allowed values: an integer >= 2")


def integrator_settings(fidelity: Fidelity) -> IntegratorSettings:
    return IntegratorSettings(
        rho_inf=fidelity.rho_inf,
        newton=fidelity.newton,
        rtol=fidelity.rtol,
        atol=fidelity.atol,
        max_iterations=fidelity.max_iterations,
        h_min=fidelity.h_min,
        h_max=fidelity.h_max,
    )


def build_fin(spec: FinSpec, normal_stiffness: float, tangential_stiffness: float | None = None, mu_s: float = 0.6, mu_k: float | None = None, damping_time: float = 0.0, normal_damping: float = 0.0, tangential_damping: float = 0.0, *, ground: bool = True, extra_effects=(), relief_capacity: int | None = None):
    """(fin, ground contact) of the rig: the Fin of `spec` on the ground plane z = 0, every plate
    node a slave on the plate's face (marker points named), with Kelvin-Voigt material damping of
    retardation time damping_time [s] (none at 0). Penalties per unit area [N/m^3] (tangential
    default: the normal one), damping per unit area [N s/m^3]. ground=False leaves the contact out
    (contact None: the scene computes none); extra_effects (effects or callables fin -> Effect,
    as physics.fin.Fin takes them) follow the damping. relief_capacity: the ground is a height
    field instead (physics.effects.heightfield.HeightFieldContact, flat until its set_field) that
    can take that many features."""
    made = {"contact": None}

    def contact(fin):
        kw = dict(mu_s=mu_s, mu_k=mu_k, normal_damping=normal_damping, tangential_damping=tangential_damping, named_points={name: (0, node) for name, node in fin.markers.items()}, name=CONTACT_NAME)
        if relief_capacity is None:
            made["contact"] = GroundContact(Plane(), plate_nodes(fin.plate), normal_stiffness, tangential_stiffness, **kw)
        else:
            made["contact"] = HeightFieldContact(HeightField(0.0), plate_nodes(fin.plate), normal_stiffness, tangential_stiffness, capacity=relief_capacity, **kw)
        return made["contact"]

    effects = [contact] if ground else []
    if damping_time > 0:
        effects.append(lambda fin: KelvinVoigtDamping(fin.plate, damping_time))
    fin = Fin(spec, extra_effects=effects + list(extra_effects))
    return fin, made["contact"]


def water_surface(config: EnvConfig) -> tuple[float, tuple[float, float, float]]:
    """(level [m], up (3,)) of the free surface of config.water in the rig's frame: up is the
    world's up, (sin slope, 0, cos slope) (the rig frame tilts with the ground, gravity along
    -up: physics.fin.FinSpec.gravity_vector); level is up . x on the surface. On the beach
    (config.amphibious) the surface meets the ground z = 0 at x = shoreline_x; otherwise
    water.level, deep water (inf) when it is null."""
    slope = math.radians(config.scene.slope_deg)
    up = (0.0, 0.0, 1.0) if slope == 0.0 else (math.sin(slope), 0.0, math.cos(slope))
    if config.amphibious is not None:
        return config.amphibious.shoreline_x * math.sin(slope), up
    level = config.water.level
    return (math.inf if level is None else float(level)), up


def water_of(config: EnvConfig, spec: FinSpec) -> Water:
    """The physics Water of config.water in the rig's frame (water_surface)."""
    level, up = water_surface(config)
    return Water(density=config.water.density, level=level, current=tuple(config.water.current), gravity=spec.gravity, up=up)


class FinModel:
    """The fin scene of one spec: Fin with GroundContact (all plate nodes on the face, marker M
    named; none when config.swim is set: the swim env's fin has no ground), ResistiveDrag named
    "water" when config.water is set, and Kelvin-Voigt damping, rate limits from the action
    config, and the formed q0. contact and water are None where the scene has no such effect."""

    def __init__(self, config: EnvConfig, base_height: float, shear_modulus: float):
        self.config = config
        self.spec = spec = fin_spec(config, base_height, shear_modulus)
        fid, scene = config.fidelity, config.scene
        check_chuck_resolved(spec)
        self.water: ResistiveDrag | None = None
        extra = []
        if config.water is not None:
            w = config.water

            def water(fin):
                # The plate's own force rule (fidelity.quadrature) integrates the drag too.
                added = math.pi * w.density * spec.width / 4.0 if w.added_mass else 0.0  # strip theory, per wetted area [kg/m^2]
                self.water = ResistiveDrag(fin.plate, water_of(config, spec), w.normal_coefficient, w.tangential_coefficient, buoyancy=w.buoyancy, quadrature=spec.quadrature, name=WATER_NAME, added_mass=added)
                return self.water

            extra.append(water)
        relief = feature_capacity(config.terrain) if config.terrain is not None and has_relief(config.terrain) else None
        self.soil: SoftGroundContact | None = None
        if config.terrain is not None and has_soil(config.terrain):

            def soil(fin):
                # No soil anywhere until an episode lays its course's soft sections (set_patches);
                # the stick spring of the soil is its unloading stiffness (physics.effects.soil).
                self.soil = SoftGroundContact(plate_nodes(fin.plate), soil_of(config.terrain, config.terrain.soil.modulus[0]), name=SOIL_NAME, patches=())
                return self.soil

            extra.append(soil)
        self.fin, self.contact = build_fin(
            spec, fid.contact_stiffness, mu_s=scene.friction, mu_k=scene.friction * scene.kinetic_friction_ratio, damping_time=scene.damping_time,
            ground=config.swim is None, extra_effects=extra, relief_capacity=relief,
        )
        fin = self.fin
        a = config.action
        fin.kinematics = RayKinematics(
            spec.n_rays,
            spec.nominal_commands(),
            ramp_time=spec.ramp_periods / spec.frequency,
            amplitude_rate=np.deg2rad(a.amplitude_rate_deg),
            phase_rate=np.deg2rad(a.phase_rate_deg),
            offset_rate=np.deg2rad(a.amplitude_rate_deg),
            frequency_rate=a.frequency_rate_hz,
            min_transition=a.min_transition,
        )
        # The rest formation does not depend on the nominal gait (its rays rest at the offset):
        # waves that differ only in amplitude, lag or frequency share it.
        # The water's drag and buoyancy act on the settling fin: its surface (level and up, which
        # the beach derives from the shoreline) and coefficients are part of the key.
        water = None if config.water is None else (config.water, water_surface(config))
        # The fin forms on flat ground either way, but a height field's flat ground agrees with the
        # plane only to round-off: the kind of ground is part of the key.
        key = (dataclasses.replace(spec, amplitude=0.0, frequency=1.0, phase_lag=0.0, ramp_periods=0.0), fid.contact_stiffness if self.contact else None, scene.damping_time, water, relief is not None, self.soil is not None)
        if key not in _FORM_CACHE:
            if len(_FORM_CACHE) >= _FORM_CACHE_SIZE:
                _FORM_CACHE.pop(next(iter(_FORM_CACHE)))
            q0 = fin.form(0.0)
            q0.setflags(write=False)
            _FORM_CACHE[key] = q0
        self.q0 = _FORM_CACHE[key]
        self.plate_mass = float(fin.plate.mass)
        # Global indices (n_free, 3) of the position coordinates of the plate nodes not tied to a ray.
        off = fin.scene.offset(fin.plate)
        positions = off + 9 * np.arange(fin.mesh.n_nodes)[:, None] + np.arange(3)
        free = np.isin(positions, fin.scene.unknowns).all(axis=1)
        self._free_positions = positions[free]
        n_edge = (spec.n_rays - 1) * spec.n_per_bay + 1
        self.edge_index = np.arange(0, n_edge, spec.n_per_bay // 2)
        self._plate_slice = fin.scene.body_slice(fin.plate)

    def perturbed_start(self, rng: np.random.Generator, radius: float, start: np.ndarray | None = None) -> np.ndarray:
        """(n_global,) the formed fin (`start`, default q0) with every free plate node displaced by
        a vector drawn uniformly from the ball of `radius` [m] (slopes and tied nodes unchanged);
        radius 0 returns the start itself."""
        return self.displaced(self.start_displacement(rng, radius), start)

    def start_displacement(self, rng: np.random.Generator, radius: float) -> np.ndarray | None:
        """(n_free, 3) displacements [m] of the free plate nodes drawn uniformly from the ball of
        `radius`, or None for radius 0 (perturbed_start's draw, for a start formed later)."""
        if radius == 0.0:
            return None
        n = self._free_positions.shape[0]
        direction = rng.standard_normal((n, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        length = radius * rng.random(n) ** (1.0 / 3.0)  # uniform in the ball's volume
        return direction * length[:, None]

    def displaced(self, displacement: np.ndarray | None, start: np.ndarray | None = None) -> np.ndarray:
        """The start (default q0) with the free plate nodes moved by `displacement` (None: the start itself)."""
        start = self.q0 if start is None else start
        if displacement is None:
            return start
        q = start.copy()
        q[self._free_positions] += displacement
        return q

    def form_on_ground(self) -> np.ndarray:
        """(n_global,) the fin formed at rest on the contact's current ground (a height field set by
        the episode), from the flat-ground formation q0 (physics.fin.Fin.form_rest: the same
        buckle branch, checked; raises FormationError if the ground flips a bay)."""
        return self.fin.form_rest(guess=self.q0)

    # ---- cheap reads of a state -------------------------------------------------------------
    def friction_x(self, state) -> float:
        """X component of the total friction force on the fin at a converged state [N]: the
        ground's, and the soil's where the scene has soft soil."""
        fx = float(state.extras[HISTORY_KEY].friction_force[:, 0].sum())
        if self.soil is not None:
            fx += float(state.extras[self.soil.history_key].friction_force[:, 0].sum())
        return fx

    def water_force(self, state) -> np.ndarray:
        """(3,) total force of the water on the fin at a state [N] (drag and buoyancy)."""
        ctx = EvaluationContext(self.fin.scene, state.q, state.v, state.t, 1.0, state.extras)
        return self.water.measurements(ctx)["force"]

    def x_force(self, state) -> float:
        """X component of the surroundings' force on the fin at a converged state [N]: the
        ground's friction (if the scene has ground) plus the water's force (if it has water)."""
        fx = self.friction_x(state) if self.contact is not None else 0.0
        if self.water is not None:
            fx += float(self.water_force(state)[0])
        return fx

    def ray_power(self, state, forces=None) -> np.ndarray:
        """(N,) actuator power tau_i theta_i' of each ray [W] (one force evaluation unless `forces`,
        the scene's force residual at the state, is given: see Fin.ray_reactions)."""
        fin = self.fin
        reactions, _ = fin.ray_reactions(state.q, state.v, state.qdd, state.t, state.extras, forces)
        theta, dtheta, _, _ = fin.ray_angles(state.extras["rays"], state.t)
        torque = reactions[:, 4] * -np.sin(theta) + reactions[:, 5] * np.cos(theta)
        return torque * dtheta

    def edge_heights(self, state) -> np.ndarray:
        """(2N - 1,) outer-edge heights at every ray and mid-bay [m]."""
        return self.fin.outer_edge(state.q)[self.edge_index, 2]

    def plate_positions(self, state) -> np.ndarray:
        """(n_nodes, 3) plate node positions [m]."""
        return self.fin.plate.positions(state.q[self._plate_slice])


@dataclass(frozen=True)
class IntervalSummary:
    """What one control interval produced.

    Attributes:
        duration [s]; thrust: time mean of the X force of the ground and the water [N]; positive_work [J];
        distance: carriage displacement [m] (0 tethered); physics_steps, rejected_steps: counts.
    """

    duration: float
    thrust: float
    positive_work: float
    distance: float
    physics_steps: int
    rejected_steps: int


class Simulation:
    """One episode on a FinModel.

    Args:
        model: FinModel; friction: mu_s of the episode (mu_k = ratio mu_s), None for a model
            without ground; rail: carriage mass
            and damping (RailConfig) or None for the tethered fin; q_start: (n_global,) start
            coordinates (default: the formed fin, model.q0; see FinModel.perturbed_start).
    """

    def __init__(self, model: FinModel, friction: float | None, rail=None, q_start: np.ndarray | None = None):
        self.model = model
        cfg = model.config
        fin = model.fin
        if (model.contact is None) != (friction is None):
            raise ValueError(f"friction must be None exactly when the model has no ground contact; got {friction!r} with {'no ' if model.contact is None else ''}ground")
        if model.contact is not None:
            model.contact.with_friction(float(friction), float(friction) * cfg.scene.kinetic_friction_ratio)
        self.friction = None if friction is None else float(friction)
        self.fidelity = cfg.fidelity
        self.integ = GeneralizedAlpha(fin.scene, integrator_settings(cfg.fidelity))
        self.rail = rail
        extras = fin.initial_extras()
        self.carriage_x = 0.0
        self.carriage_v = 0.0
        if rail is not None:
            extras["carriage"] = (0.0, 0.0, 0.0, 0.0)
            self.total_mass = rail.carriage_mass + model.plate_mass
            # The carriage and the fin's weight along the slope (the X component of gravity) [m/s^2].
            self._slope_acceleration = model.fin.spec.gravity_vector[0]
        self.state = self.integ.initial_state(q=model.q0 if q_start is None else q_start, extras=extras, h=cfg.fidelity.h_max)
        self._power = model.ray_power(self.state)

    @property
    def t(self) -> float:
        return float(self.state.t)

    def apply(self, commands) -> None:
        """Head the rays for `commands` (RayCommands) from now, through the rate limiter.

        Phases are angles: each target phase is moved by a multiple of 2 pi to the one nearest
        the ray's current phase, so that e.g. +179 deg after -179 deg is a 2 deg change, not a
        358 deg sweep through every other wave shape (the ray law depends on the phase modulo
        2 pi only)."""
        st = self.state
        kin = self.model.fin.kinematics
        current = kin.current_commands(st.extras["rays"], st.t).phase
        phase = commands.phase + 2 * np.pi * np.round((current - commands.phase) / (2 * np.pi))
        commands = dataclasses.replace(commands, phase=phase)
        rays = kin.with_commands(st.extras["rays"], st.t, commands)
        self.state = dataclasses.replace(st, extras={**st.extras, "rays": rays})

    def advance(self, t_end: float) -> IntervalSummary:
        """Integrate to t_end [s]; raises physics.errors.PhysicsError (ConvergenceError) on failure."""
        model = self.model
        t_start = self.t
        duration = t_end - t_start
        acc = {"fx": 0.0, "work": 0.0, "t": t_start, "fx_prev": model.x_force(self.state), "p_prev": self._power, "steps": 0}

        def on_step(state):
            dt = state.t - acc["t"]
            fx = model.x_force(state)
            p = model.ray_power(state, self.integ.last_residual)  # the step's own converged forces
            acc["fx"] += 0.5 * dt * (fx + acc["fx_prev"])
            acc["work"] += 0.5 * dt * float(np.sum(np.maximum(p, 0.0) + np.maximum(acc["p_prev"], 0.0)))
            acc["fx_prev"], acc["p_prev"], acc["t"] = fx, p, state.t
            acc["steps"] += 1

        rejected0 = self.integ.stats.rejected
        x0 = self.carriage_x
        if self.rail is None:
            self.state = self.integ.advance(self.state, t_end, on_step=on_step)
        else:
            n = max(1, int(round(duration / self.fidelity.coupling_interval)))
            for k in range(n):
                t0 = self.t
                t1 = t_end if k == n - 1 else t_start + (k + 1) * duration / n
                a0 = (model.x_force(self.state) - self.rail.rail_damping * self.carriage_v) / self.total_mass + self._slope_acceleration
                carriage = (t0, self.carriage_x, self.carriage_v, a0)
                self.state = dataclasses.replace(self.state, extras={**self.state.extras, "carriage": carriage})
                self.state = self.integ.advance(self.state, t1, on_step=on_step)
                self.carriage_x, self.carriage_v, _ = carriage_motion(carriage, t1)
        self._power = acc["p_prev"]
        return IntervalSummary(
            duration=duration,
            thrust=acc["fx"] / duration if duration > 0 else 0.0,
            positive_work=acc["work"],
            distance=self.carriage_x - x0,
            physics_steps=acc["steps"],
            rejected_steps=self.integ.stats.rejected - rejected0,
        )

    def measure(self) -> dict:
        """fin.measure of the current state (named measurements), one force evaluation."""
        return self.model.fin.measure(self.state)

    def gait(self):
        """(theta, theta_dot, psi, current RayCommands) of the rays now."""
        kin = self.model.fin.kinematics
        theta, dtheta, _, psi = kin.angles(self.state.extras["rays"], self.state.t)
        return theta, dtheta, psi, kin.current_commands(self.state.extras["rays"], self.state.t)
