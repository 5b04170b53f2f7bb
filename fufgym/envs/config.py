"""Configuration of the fin environments: frozen sections, the one source of their defaults.

YAML files (configs/env/*.yaml) and keyword overrides (gymnasium.make(id, **overrides)) hold
overrides only. `load_config` applies them over the defaults (fufgym.configuration.load, the
loader of every config of the project); an unknown key raises ConfigError naming the key and the
allowed keys, an invalid value names the field and its allowed values. Each field's description
says what it is; units are SI except where a field name says otherwise (_deg: degrees, _hz:
hertz).

    EnvConfig
      control_frequency, on_physics_error, fidelity (a Fidelity preset name or mapping),
      scene (SceneConfig: the rig), gait (GaitConfig: nominal wave and ramp),
      action (ActionConfig), observation (ObservationConfig), reward (RewardConfig),
      randomization (RandomizationConfig), rail (RailConfig or None), terrain (TerrainConfig or None),
      water (WaterConfig or None), swim (SwimConfig or None), amphibious (AmphibiousConfig or None),
      recording (RecordingConfig)
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Mapping, Optional

from pydantic import AfterValidator, BeforeValidator, Field

from fufgym.configuration import (
    Allowed,
    ConfigError,
    FieldError,
    Integer,
    ListOf,
    Number,
    Range,
    load,
    merge,
    number,
    plain,
    read_config,
    read_mapping,
    refuse_bool,
    register_presets,
    resolve_section,
    section,
)

# ---- fidelity -----------------------------------------------------------------------------------
QUADRATURE_RULES = ("gauss3", "gauss6", "radon7", "duffy16", "duffy25")
# physics.integrators.generalized_alpha.NEWTON_MODES, spelled out so that reading a config imports
# no numerics (tests/env/test_config.py checks both lists agree).
NEWTON_MODES = ("full", "modified", "per-step")

Quadrature = Literal[QUADRATURE_RULES]
NewtonMode = Literal[NEWTON_MODES]


def _even(n: int) -> int:
    if n % 2:
        raise ValueError("odd")
    return n


# Plate elements along the base between two rays: marker M (1.5 ray spacings along the base) and
# the mid-bay edge points are mesh nodes only for an even count.
BayDivisions = Annotated[Integer, Field(ge=2), AfterValidator(_even), Allowed("an even integer >= 2 (marker M lies mid-bay)")]


@section("fidelity")
class Fidelity:
    """The numerical knobs of one simulation, bundled by the presets `fast`, `balanced`, `accurate`.

    The defaults are the `fast` preset. See docs/accuracy.md for each preset's error against a
    converged reference and its cost.
    """

    name: str = Field("fast", description="Preset name; a mapping that changes a knob is named 'custom' unless it sets the name.")
    n_radial: Integer = Field(5, ge=1, description="Plate elements across the fin width (the ray chuck must end on a node line: 2 or more).")
    n_per_bay: BayDivisions = Field(4, description="Plate elements along the base between two rays.")
    radial_grading: Number = Field(1.0, gt=0, description=(
        "Width ratio of successive radial plate cells outside the ray chucks: 1 spaces them evenly, "
        "< 1 refines toward the outer edge, where the fin touches the ground."))
    chuck_cells: Optional[Integer] = Field(2, ge=1, description=(
        "Radial plate cells within the ray chucks (the rest lie outside, where the fin bends and touches the ground); "
        "null: the chuck's share of the width (n_radial x chuck_length / width, rounded)."))
    quadrature: Quadrature = Field("gauss3", description="Force quadrature rule of the plate elements (physics.QUADRATURE_RULES).")
    h_max: Number = Field(0.005, gt=0, description="Largest time step of the adaptive stepper [s].")
    h_min: Number = Field(1e-6, gt=0, description="Smallest time step before the step raises a ConvergenceError [s].")
    rtol: Number = Field(1e-2, ge=0, description="Newton tolerance relative to the force terms.")
    atol: Number = Field(1e-8, ge=0, description="Newton absolute tolerance [N].")
    newton: NewtonMode = Field("per-step", description=(
        "Newton mode: 'per-step' factorises once per step and reuses it in its iterations, 'modified' reuses "
        "factorisations across steps, 'full' factorises every iteration."))
    rho_inf: Number = Field(0.8, ge=0, le=1, description="Spectral radius at infinity of generalised-alpha (numerical damping).")
    max_iterations: Integer = Field(15, ge=1, description="Newton iterations per step attempt.")
    contact_stiffness: Number = Field(3e6, gt=0, description=(
        "Ground penalty per unit area, normal and tangential [N/m^3]; the rig's ground is 1e7 (the calibration's), a softer "
        "penalty on a coarse mesh offsets part of the mesh's excess stiffness (docs/accuracy.md)."))
    coupling_interval: Number = Field(0.01, gt=0, description="Interval of the rail env's staggered carriage coupling [s].")

    def __post_init__(self) -> None:
        if self.h_min > self.h_max:
            raise FieldError("h_min", self.h_min, f"a finite number > 0 and <= h_max = {self.h_max!r}")
        if self.chuck_cells is not None and self.chuck_cells > self.n_radial - 1:
            raise FieldError("chuck_cells", self.chuck_cells, f"null or an integer in [1, n_radial - 1 = {self.n_radial - 1}] (at least one radial cell outside the chuck)")


FIDELITY_PRESETS: dict[str, Fidelity] = {
    # Chosen from the error-against-cost front on the paper-rig (docs/accuracy.md, `fufgym bench
    # fidelity --stage pareto`): two of the five radial cells in the chuck put three where the
    # fin bends and touches the ground; the elements along the base set the work and marker M.
    "fast": Fidelity(),
    "balanced": Fidelity(name="balanced", n_radial=5, n_per_bay=6, chuck_cells=2, coupling_interval=0.005),
    "accurate": Fidelity(name="accurate", n_radial=10, n_per_bay=8, chuck_cells=None, quadrature="gauss6", h_max=0.005, rtol=1e-5, newton="modified", contact_stiffness=1e7, coupling_interval=0.0025),
}
register_presets(Fidelity, FIDELITY_PRESETS, "knobs")


def fidelity_preset(value, base: Fidelity | None = None) -> Fidelity:
    """A Fidelity from a preset name, a Fidelity, or a mapping of knobs over a preset
    ({preset: NAME, knob: value, ...}; without `preset`, over `base`, default `fast`).
    A mapping that changes a knob is named "custom" unless it sets `name`."""
    return resolve_section(Fidelity, value, base)


# ---- the model ----------------------------------------------------------------------------------
Sign = Annotated[Literal[1, -1], BeforeValidator(refuse_bool)]

# The FinSpec fields the rig fixes (not configurable): the rubber is incompressible neo-Hookean
# (scene.shear_modulus is its one constant), the sector is cut for one design wave (its angle
# follows from the wave, physics.fin.FinSpec.angle), and marker M is the paper's, on the outer
# edge midway between the 2nd and the 3rd ray.
RIG_FIN_MODEL = {"material": "neo-hookean", "waves": 1.0, "sector_angle": None, "marker_positions": (("M", 1.5),)}
# FinSpec fields of the material laws the rig does not use (read by FinSpec.material_law only for
# 'svk' and 'mooney-rivlin').
UNUSED_LAW_CONSTANTS = ("youngs_modulus", "poisson_ratio", "mooney_c1", "mooney_c2")


@section("scene")
class SceneConfig:
    """The rig: the fin's physical model and its ground (the same at every fidelity).

    The defaults are the `paper-rig` scene (configs/scenes/paper-rig.yaml), the rig of the envs
    and the ground experiments, identified by `fufgym calibrate` from the paper's reported crawl
    (docs/calibration.md: which values are fitted, which assumed, and their sources);
    `light-touch` (SCENE_PRESETS) is the earlier assumed scene whose fin only grazes the ground. `fin_fields()` gives the physics.fin.FinSpec fields of the rig.
    """

    name: str = Field("paper-rig", description="Scene name; a mapping that changes a value is named 'custom' unless it sets the name.")
    n_rays: Integer = Field(5, ge=2, description="Number of fin-rays N; the action has 2N + 1 values.")
    base_length: Number = Field(0.4, gt=0, description="Length of the base line the rays stand on [m]; the ray spacing is base_length / (N - 1).")
    width: Number = Field(0.12, gt=0, description="Fin width r_out - r_in [m].")
    chuck_length: Number = Field(0.06, gt=0, description="Length of the rigid ray chuck from the inner edge [m]; the outer part of the fin is free.")
    design_amplitude_deg: Number = Field(30.0, gt=0, le=80, description=(
        "Ray amplitude of the one-wave pose the sector is cut to fit [deg]: it sets the sector angle (34.9 deg at 30 deg) "
        "and so the outer edge's length."))
    base_height: Number = Field(0.032, gt=0, description="Height of the ray axes above the ground [m] (randomisable).")
    shear_modulus: Number = Field(1.13747e6, gt=0, description="Shear modulus of the incompressible neo-Hookean rubber [Pa] (randomisable).")
    thickness: Number = Field(0.004, gt=0, description="Rubber thickness [m].")
    density: Number = Field(1200.0, gt=0, description="Rubber density [kg/m^3].")
    gravity: Number = Field(9.81, ge=0, description="Gravitational acceleration [m/s^2] (along -Z on flat ground).")
    slope_deg: Number = Field(0.0, ge=-45, le=45, description=(
        "Slope of the ground along the crawl direction X [deg]: > 0 uphill for a fin crawling toward +X, < 0 downhill. The rig "
        "stays parallel to the ground (base_height is measured normal to it) and gravity tilts: g (-sin, 0, -cos); on the rail "
        "the carriage and the fin feel the down-slope weight."))
    damping_time: Number = Field(0.01, ge=0, description="Kelvin-Voigt retardation time of the rubber [s]; 0 means no material damping.")
    friction: Number = Field(0.6, ge=0, description="Friction coefficient mu_s of the ground in the experiments (the envs draw mu per episode from randomization.friction).")
    kinetic_friction_ratio: Number = Field(1.0, ge=0, le=1, description="Ratio mu_k / mu_s of the ground; 1 means one coefficient.")
    rest_buckles: Annotated[tuple[Sign, ...], Allowed("a list of signs (+1 or -1), one per bay")] = Field((1, -1, 1, -1), description=(
        "Sign of each bay's outer-edge buckle in the formed fin at rest (+1 up, -1 down; N - 1 values): the equilibrium "
        "branch every episode starts from (physics.fin.Fin.form_rest)."))

    def __post_init__(self) -> None:
        if self.chuck_length >= self.width:
            raise FieldError("chuck_length", self.chuck_length, f"a length below width = {self.width!r} (the outer part of the fin is free)")
        if len(self.rest_buckles) != self.n_rays - 1:
            raise FieldError("rest_buckles", list(self.rest_buckles), f"a list of {self.n_rays - 1} signs (+1 or -1), one per bay")

    def fin_fields(self) -> dict:
        """The physics.fin.FinSpec fields of the rig: this scene's geometry, material, mounting and
        rest branch, and the model the rig fixes (RIG_FIN_MODEL)."""
        own = {FIN_NAMES.get(name, name): getattr(self, name) for name in FIN_SCENE_FIELDS}
        return {**own, **RIG_FIN_MODEL}


# The scene fields that are FinSpec fields (the others describe the ground and the rubber's
# damping), and those whose FinSpec name differs (FinSpec takes degrees without saying so).
FIN_NAMES = {"design_amplitude_deg": "design_amplitude", "slope_deg": "slope"}
FIN_SCENE_FIELDS = ("n_rays", "base_length", "width", "chuck_length", "design_amplitude_deg", "base_height", "shear_modulus", "thickness", "density", "gravity", "slope_deg", "rest_buckles")

SCENE_PRESETS: dict[str, SceneConfig] = {
    "paper-rig": SceneConfig(),
    "light-touch": SceneConfig(name="light-touch", width=0.1, base_height=0.045, shear_modulus=5e5, thickness=0.002, rest_buckles=(1, -1, 1, -1)),
}
register_presets(SceneConfig, SCENE_PRESETS, "scene values")


def scene_preset(value, base: SceneConfig | None = None) -> SceneConfig:
    """A SceneConfig from a scene name (SCENE_PRESETS), a SceneConfig, or a mapping of values over
    a scene ({preset: NAME, key: value, ...}; without `preset`, over `base`, default paper-rig).
    A mapping that changes a value is named "custom" unless it sets `name`."""
    return resolve_section(SceneConfig, value, base)


@section("gait")
class GaitConfig:
    """The nominal travelling wave (the fin's commands at reset, and the centre of the residual
    action mode) and the start-up amplitude ramp: theta_i = A sin(2 pi f t - i lag) + b."""

    amplitude_deg: Number = Field(30.0, ge=0, le=90, description="Amplitude A of the ray angles [deg].")
    frequency_hz: Number = Field(1.0, gt=0, description="Frequency f of the wave [Hz].")
    phase_lag_deg: Number = Field(90.0, description="Phase lag between neighbouring rays [deg]; phi_i = -i lag, a wave towards +X.")
    offset_deg: Number = Field(0.0, ge=-90, le=90, description="Offset b of the ray angles [deg].")
    ramp_periods: Number = Field(0.5, ge=0, description="The amplitude ramps in over this many nominal periods from reset.")


# ---- the task -----------------------------------------------------------------------------------
AmplitudeRange = Range(ge=0, le=90)
PhaseRange = Range(ge=-360, le=360)
PositiveRange = Range(gt=0)
NonNegativeRange = Range(ge=0)


@section("action.residual_center")
class ResidualCenter:
    """An open-loop gait at the centre of the residual action mode (a = 0), e.g. a CMA-ES gait,
    instead of the nominal travelling wave. One value per ray (N = scene.n_rays)."""

    amplitude_deg: ListOf(number(ge=0, le=90)) = Field(..., description="Per-ray amplitude A_i [deg] (N values).")
    phase_deg: ListOf(Number) = Field(..., description="Per-ray phase phi_i [deg] (N values): theta_i = A_i sin(2 pi f t + phi_i) + b.")
    frequency_hz: Number = Field(..., gt=0, description="Common frequency f [Hz].")


@section("action")
class ActionConfig:
    """How the Box[-1, 1]^(2N+1) action maps to ray commands (fufgym.envs.task.ActionMapping)."""

    mode: Literal["absolute", "residual"] = Field("absolute", description=(
        "Action mode: 'absolute' maps a in [-1, 1] linearly onto the ranges; 'residual' makes the action a deviation "
        "from the nominal gait (a = 0 is the nominal wave) scaled by the residual values, then clipped to the ranges."))
    amplitude_range_deg: AmplitudeRange = Field((0.0, 45.0), description="Range of the commanded amplitude [deg].")
    phase_range_deg: PhaseRange = Field((-180.0, 180.0), description="Range of each ray's commanded phase [deg].")
    frequency_range_hz: PositiveRange = Field((0.1, 2.0), description="Range of the commanded frequency [Hz].")
    residual_amplitude_deg: Number = Field(15.0, ge=0, description="Amplitude deviation of a residual action of 1 [deg].")
    residual_phase_deg: Number = Field(90.0, ge=0, description="Phase deviation of a residual action of 1 [deg].")
    residual_frequency_hz: Number = Field(0.5, ge=0, description="Frequency deviation of a residual action of 1 [Hz].")
    residual_center: Optional[ResidualCenter] = Field(None, description=(
        "The gait at a = 0 in residual mode (per-ray amplitude_deg and phase_deg, frequency_hz); null means the nominal "
        "travelling wave (gait). The episode still starts on the nominal gait."))
    amplitude_rate_deg: Number = Field(60.0, gt=0, description="Rate limit of the amplitude and the offset [deg/s].")
    phase_rate_deg: Number = Field(180.0, gt=0, description="Rate limit of the phases [deg/s].")
    frequency_rate_hz: Number = Field(1.0, gt=0, description="Rate limit of the frequency [Hz/s].")
    min_transition: Number = Field(0.2, gt=0, description="Shortest transition of a command change [s]; every change is a smooth transition.")

    __omit_when_null__ = ("residual_center",)


@section("observation")
class ObservationConfig:
    """Optional observation entries (the layout is exposed as env.observation_layout)."""

    edge_heights: bool = Field(False, description="Add the outer-edge heights at every ray and mid-bay (2N - 1 values) [m].")


@section("reward")
class RewardConfig:
    """reward = thrust_weight * thrust (tethered) or speed_weight * speed (rail)
               - energy_weight * positive actuator work - smoothness_weight * mean squared action change."""

    thrust_weight: Number = Field(1.0, ge=0, description="Weight of the mean forward force on the tethered fin over the step (ground friction along X; in water the water's force along swim.direction_x too) [1/N].")
    speed_weight: Number = Field(1.0, ge=0, description="Weight of the mean forward carriage speed over the step on the rail [s/m].")
    energy_weight: Number = Field(1.0, ge=0, description="Weight of the positive actuator work in the step [1/J].")
    smoothness_weight: Number = Field(0.0, ge=0, description="Weight of the mean squared action change.")


@section("randomization")
class RandomizationConfig:
    """Per-episode domain randomisation, drawn uniformly with the env's np_random at reset
    (reset(options={...}) fixes a value for one episode). A range [v, v] fixes the value."""

    friction: NonNegativeRange = Field((0.1, 1.0), description="Range of the ground friction coefficient mu_s.")
    base_height: Optional[PositiveRange] = Field(None, description="Range of the base height [m]; null means scene.base_height.")
    shear_modulus: Optional[PositiveRange] = Field(None, description="Range of the rubber's shear modulus [Pa]; null means scene.shear_modulus.")
    start_perturbation: Number = Field(1e-6, ge=0, description=(
        "Radius of the start state's randomisation [m]: every free plate node of the formed fin is displaced by a vector "
        "drawn uniformly from the ball of this radius (slopes unchanged), so that seeds give distinct starts; 0 means "
        "every episode starts from the same state."))


@section("rail")
class RailConfig:
    """The carriage of FinCrawlRail-v0: a frictionless rail along X carrying the robot."""

    carriage_mass: Number = Field(1.0, ge=0, description="Mass moving with the fin besides the fin itself [kg].")
    rail_damping: Number = Field(0.0, ge=0, description="Viscous drag on the carriage [N s/m].")


TerrainKind = Literal["friction", "rough", "ramp", "soft"]
SlopeRange = Range(ge=-30, le=30)


@section("terrain.soil")
class SoilConfig:
    """The soft sections of a FinTerrain-v0 course (physics.effects.soil): Bekker's loading law
    p = k z^n with k drawn per section, an elastic unloading line of slope k_u, damping on the
    sinkage rate, the rigid bed under the soil and the cells that keep its ruts. The defaults: a
    soft, damp soil under the fin's light pressure (docs/terrain.md: a few millimetres of sinkage)."""

    modulus: Range(gt=0) = Field((3.0e4, 3.0e5), description="Range of each soft section's modulus k [Pa/m^n] (n = exponent).")
    exponent: Number = Field(1.0, ge=1, le=3, description="Exponent n of the loading law p = k z^n [-].")
    unloading_stiffness: Number = Field(1.0e6, gt=0, description=(
        "Slope k_u of the elastic unloading and reloading line [Pa/m]; with n = 1 it must exceed the largest modulus (unloading is stiffer than loading)."))
    damping: Number = Field(1.0e3, ge=0, description="Damping c_s on the sinkage rate [Pa s/m] (about critical for the rubber fin's 4.8 kg/m^2 on k = 1e5 Pa/m).")
    depth: Number = Field(0.01, gt=0, le=0.1, description="Depth of the soil over the rigid bed [m]: a point that sinks that far rests on the bed.")
    rut_cell: Number = Field(0.002, gt=0, le=0.05, description="Side of the ground's cells that keep the soil's ruts [m].")

    def __post_init__(self) -> None:
        if self.exponent == 1.0 and self.unloading_stiffness <= self.modulus[1]:
            raise FieldError("unloading_stiffness", self.unloading_stiffness, f"a number > the largest modulus {self.modulus[1]!r} (with exponent 1, unloading must be stiffer than loading)")


@section("terrain")
class TerrainConfig:
    """The course of FinTerrain-v0 (fufgym.envs.courses): sections of ground across the crawl
    direction X, each with its own friction coefficient and kind (flat, rough with round bumps, or
    a ramp up or down), drawn per episode from the env's np_random (the same seed, the same
    course). Beyond the course the ground has the episode's mu (randomization.friction)."""

    course_start: Number = Field(-0.1, description="X where the course's first section begins [m] (the fin's base runs from 0 to scene.base_length at reset).")
    course_length: Number = Field(1.5, gt=0, description="Length of the course along X [m].")
    section_length: PositiveRange = Field((0.05, 0.2), description="Range of each section's length along X [m].")
    friction: NonNegativeRange = Field((0.2, 1.0), description="Range of each section's friction coefficient mu_s (mu_k = scene.kinetic_friction_ratio mu_s).")
    kinds: ListOf(TerrainKind) = Field(("friction", "rough", "ramp", "soft"), description=(
        "The kinds a section is drawn from, each equally likely: 'friction' (flat), 'rough' (round bumps), 'ramp' (a slope "
        "up or down), 'soft' (soft soil: terrain.soil). [friction] alone is flat ground with friction strips and keeps the "
        "plane's contact; without 'soft' the fin carries no soil effect."))
    relief_start: Number = Field(-0.1, description=(
        "X before which every section is flat [m]. The fin is formed on each episode's ground, so relief may lie under it "
        "from the start (the default: the whole course); a larger value keeps the ground under the fin's start flat."))
    bump_height: Range(ge=0, le=0.05) = Field((0.002, 0.006), description="Range of a rough section's bump heights [m].")
    bump_radius: Range(gt=0, le=0.2) = Field((0.01, 0.03), description="Range of a bump's radius (the Gaussian's standard deviation) [m].")
    bump_density: Number = Field(150.0, ge=0, le=2000, description="Mean number of bumps per square metre of a rough section [1/m^2].")
    lateral_extent: Range() = Field((-0.02, 0.14), description="Range of Y over which bumps are scattered [m] (the fin spans 0..scene.width).")
    ramp_slope_deg: SlopeRange = Field((-10.0, 10.0), description="Range of a ramp's steepest slope [deg] (> 0: uphill along +X).")
    observe_ground: bool = Field(True, description=(
        "Add the ground under the fin to the observation: ground_friction (mean mu_s under the fin's contact points), "
        "with rough, ramp or soft sections ground_slope (mean slope along X under them), and with soft sections "
        "ground_sinkage (mean sinkage of the points the soil carries). False makes the task partially observed: the "
        "policy must infer the ground from its own motion."))
    soil: Optional[SoilConfig] = Field(None, description=(
        "The soft sections' soil (terrain.soil); filled with its defaults when kinds has 'soft', and null (whatever is given) "
        "when it has not."))

    __omit_when_null__ = ("soil",)

    def __post_init__(self) -> None:
        if "soft" in self.kinds and self.soil is None:
            object.__setattr__(self, "soil", SoilConfig())
        elif "soft" not in self.kinds:  # a course without soft sections has no soil (and its plain form no entry)
            object.__setattr__(self, "soil", None)


Vector3 = Annotated[tuple[Number, Number, Number], Allowed("a list of 3 finite numbers [x, y, z]")]


@section("water")
class WaterConfig:
    """The water of FinSwim-v0 and FinAmphibious-v0 (physics.effects.fluid.ResistiveDrag): resistive
    drag per surface element, df = -1/2 rho (C_n |v_n| v_n + C_t |v_t| v_t) dA with v the velocity
    relative to the current, buoyancy of the wetted part, and optionally the added mass of the
    water moving with the fin's normal motion."""

    density: Number = Field(1000.0, gt=0, description="Density rho of the water [kg/m^3].")
    level: Optional[Number] = Field(None, description=(
        "Height of the free surface above the ground plane's origin, measured along the world's up [m]: a point is wetted "
        "where up . x < level. null: deep water, the fin always submerged (FinSwim-v0). FinAmphibious-v0 places the "
        "surface by amphibious.shoreline_x and takes null here."))
    normal_coefficient: Number = Field(2.0, gt=0, description="Drag coefficient C_n of motion normal to the fin's surface [-] (a flat plate broadside: about 2).")
    tangential_coefficient: Number = Field(0.05, ge=0, description="Drag coefficient C_t of motion along the fin's surface [-] (skin friction).")
    current: Vector3 = Field((0.0, 0.0, 0.0), description="Velocity of the water in the rig's frame [m/s].")
    buoyancy: bool = Field(True, description="Add the buoyancy of the wetted part of the fin (the displaced water's weight, along the world's up).")
    added_mass: bool = Field(False, description=(
        "Add the water's inertia to the fin's normal motion: strip theory's pi rho b^2 / 4 per unit length over the fin's width b, "
        "pi rho b / 4 per wetted area (about 94 kg/m^2 for the paper-rig fin against the rubber's 4.8), held over each step."))


@section("swim")
class SwimConfig:
    """The task of FinSwim-v0: the fin in deep water, on the rail carriage or tethered."""

    tethered: bool = Field(False, description=(
        "Hold the base fixed (no carriage): the reward counts the thrust of the water along direction_x (reward.thrust_weight) "
        "instead of the carriage's speed (reward.speed_weight)."))
    direction_x: Sign = Field(-1, description=(
        "The swimming direction along X the reward counts (+1 or -1): the nominal wave travels toward +X and the water's "
        "thrust points against the travel, so -1 rewards the nominal wave."))


@section("amphibious")
class AmphibiousConfig:
    """The beach of FinAmphibious-v0: the ground rises toward +X at scene.slope_deg > 0 and the
    horizontal free surface meets it at the shoreline, so the fin starts in the water and
    crawls out up the slope."""

    shoreline_x: Number = Field(0.6, gt=0, description=(
        "X of the shoreline on the ground plane [m] (the fin's base runs from 0 to scene.base_length at reset): the free "
        "surface lies shoreline_x sin(slope) above the ground's origin, along the world's up."))


@section("recording")
class RecordingConfig:
    """Where render_mode="rerun" writes: one .rrd per episode in `folder`, or a stream."""

    folder: str = Field("recordings", description="Output folder of the episode_NNNN.rrd files.")
    stream: Literal["none", "spawn", "connect"] = Field("none", description=(
        "Where the recording goes: 'none' writes files, 'spawn' starts a viewer and streams to it, 'connect' streams to "
        "a running viewer at url."))
    url: Optional[str] = Field(None, description="The gRPC url for stream 'connect'; null means rerun's default.")
    force_scale: Number = Field(0.05, gt=0, description="Arrow length per newton of contact force [m/N].")


@section("")
class EnvConfig:
    """Everything an environment is built from."""

    control_frequency: Number = Field(10.0, gt=0, description="Env steps per simulated second [Hz].")
    on_physics_error: Literal["truncate", "terminate", "raise"] = Field("truncate", description=(
        "What a PhysicsError in a step does: 'truncate' the episode (info['physics_error'] holds the message), "
        "'terminate' it, or 'raise' it."))
    fidelity: Fidelity = Field(default_factory=Fidelity, description="The numerical knobs: a preset name (fast, balanced, accurate) or a mapping of knobs.")
    scene: SceneConfig = Field(default_factory=SceneConfig, description="The rig: a scene name (paper-rig, light-touch) or a mapping of scene values.")
    gait: GaitConfig = Field(default_factory=GaitConfig, description="The nominal gait and its ramp.")
    action: ActionConfig = Field(default_factory=ActionConfig, description="The action's mapping to ray commands.")
    observation: ObservationConfig = Field(default_factory=ObservationConfig, description="Optional observation entries.")
    reward: RewardConfig = Field(default_factory=RewardConfig, description="The reward's weights.")
    randomization: RandomizationConfig = Field(default_factory=RandomizationConfig, description="Per-episode domain randomisation.")
    rail: Optional[RailConfig] = Field(None, description="The carriage of the rail env (FinCrawlRail-v0); null for the tethered fin.")
    terrain: Optional[TerrainConfig] = Field(None, description="The course of friction strips of FinTerrain-v0; null for uniform ground.")
    water: Optional[WaterConfig] = Field(None, description="The water of FinSwim-v0 and FinAmphibious-v0; null for the dry envs.")
    swim: Optional[SwimConfig] = Field(None, description="The task of FinSwim-v0 (rail or tethered); null elsewhere.")
    amphibious: Optional[AmphibiousConfig] = Field(None, description="The beach of FinAmphibious-v0; null elsewhere.")
    recording: RecordingConfig = Field(default_factory=RecordingConfig, description="Where rerun recordings go.")

    def __post_init__(self) -> None:
        lo, hi = self.action.frequency_range_hz
        if not lo <= self.gait.frequency_hz <= hi:
            raise FieldError("gait.frequency_hz", self.gait.frequency_hz, f"within action.frequency_range_hz {list(self.action.frequency_range_hz)}")

    @property
    def control_period(self) -> float:
        return 1.0 / self.control_frequency

    def to_dict(self) -> dict:
        """Plain nested dict (YAML-serialisable: tuples become lists)."""
        return plain(self)


# ---- building from mappings ---------------------------------------------------------------------
def config_from_dict(data: Mapping | None = None, base: EnvConfig | None = None) -> EnvConfig:
    """An EnvConfig from nested overrides (over `base`, default EnvConfig()).

    Sections may be mappings (merged into the base section), instances (replace it) or, for
    `rail`, None. `fidelity` and `scene` may be a preset name, an instance or a mapping
    {preset, key: value, ...}.
    """
    return load(EnvConfig, data, base)


def read_yaml(path: str | Path) -> dict:
    """The mapping in a YAML file (an empty file is an empty mapping); ConfigError names the file,
    line and column of a YAML syntax error."""
    return read_mapping(path, ConfigError)


def load_config(config=None, **overrides) -> EnvConfig:
    """Resolve a config: `config` is None (defaults), an EnvConfig, a mapping or a YAML path;
    keyword overrides (top-level keys, sections as mappings) are applied over it."""
    if isinstance(config, EnvConfig):
        return load(EnvConfig, overrides, config) if overrides else config
    if config is None:
        return load(EnvConfig, overrides)
    if isinstance(config, Mapping):
        return load(EnvConfig, merge(config, overrides))
    if isinstance(config, (str, Path)):
        data = read_config(EnvConfig, config)
        try:
            return load(EnvConfig, merge(data, overrides))
        except ConfigError:
            load(EnvConfig, data, source=config)  # an error of the file itself is reported with its name
            raise
    raise ConfigError(f"config must be None, an EnvConfig, a mapping or a YAML path, got {type(config).__name__}")
