"""Courses of FinTerrain-v0: sections of ground across the crawl direction X, drawn per episode.

A course is a list of Sections, each [x_start, x_end) along X, of one kind:
    friction: flat ground of its own friction coefficient;
    rough:    round bumps (stones) of random heights and sizes scattered over the section (each
              at least two radii inside it), on the section's friction coefficient;
    ramp:     the ground rises (or falls) over the section: a slope up or down, a smooth step
              centred on the section whose steepest slope is the section's slope angle and which
              completes 99.5 % of its rise inside the section (width = length / 6);
    soft:     soft soil (physics.effects.soil: Bekker's p = k z^n, a stiffer unloading line, ruts
              kept in the ground) of a modulus k drawn per section, its surface flush with the
              ground around it, filling a pit of depth terrain.soil.depth in the rigid ground: the pit's
              walls are two smooth steps of width length / 24, each complete (99.5 %) within a
              quarter of the section from its ends, so the soil thins towards the section's ends
              and a point that sinks near them meets the rigid bed rising under it.
The friction of every section goes into one FrictionField, the relief of the rough, ramp and soft
sections into one HeightField (physics.effects.heightfield), the soft sections into the patches of
one SoftGroundContact (soil_patches; the soil's own friction is the section's mu); a ramp raises
the ground for every section after it, so a course climbs and descends. Relief starts only from
relief_start on (a soft section is relief too).

Everything is drawn from the env's np_random: the same seed, the same course.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from physics.effects.heightfield import HeightBump, HeightField, HeightStep
from physics.effects.soil import BekkerSoil, RutGrid, SoilPatch
from physics.effects.terrain import FrictionField, FrictionPatch

KINDS = ("friction", "rough", "ramp", "soft")


@dataclass(frozen=True)
class Section:
    """One section of a course: [x_start, x_end) [m], its kind (KINDS), friction coefficient mu_s
    [-], rise [m] (ramp: the height gained over the section, negative downhill), bumps (rough: the
    HeightBumps on it), level [m] (the ground's height before the section: the sum of the rises
    before it), soil_modulus [Pa/m^n] (soft: the soil's k; 0 for the other kinds)."""

    x_start: float
    x_end: float
    kind: str
    mu: float
    rise: float = 0.0
    bumps: tuple = field(default=())
    level: float = 0.0
    soil_modulus: float = 0.0

    @property
    def slope_deg(self) -> float:
        """The ramp's steepest slope [deg] (0 for the other kinds): atan(rise / (2 w)), w = length / 6."""
        return math.degrees(math.atan(3.0 * self.rise / (self.x_end - self.x_start))) if self.kind == "ramp" else 0.0

    def summary(self) -> tuple:
        """(x_start, x_end, kind, mu_s, rise [m], number of bumps, soil modulus [Pa/m^n]): what
        info["course"] reports."""
        return (self.x_start, self.x_end, self.kind, self.mu, self.rise, len(self.bumps), self.soil_modulus)


def _uniform(rng: np.random.Generator, bounds) -> float:
    low, high = float(bounds[0]), float(bounds[1])
    return float(rng.uniform(low, high)) if low < high else low


def feature_capacity(terrain) -> int:
    """The most height-field features a course of `terrain` has: one step per section (two with
    soft sections: the pit's walls) at the shortest section length, and three times the expected
    number of bumps were every section rough, plus 10 (draw_course stops scattering bumps there)."""
    y_low, y_high = terrain.lateral_extent
    sections = math.ceil(terrain.course_length / terrain.section_length[0]) + 1
    return (2 if "soft" in terrain.kinds else 1) * sections + math.ceil(3.0 * terrain.bump_density * terrain.course_length * (y_high - y_low)) + 10


def draw_course(rng: np.random.Generator, terrain) -> list[Section]:
    """The sections of one course drawn from rng for a TerrainConfig `terrain` (its course_start,
    course_length, section_length, friction, kinds, relief_start, bump_height, bump_radius,
    bump_density, lateral_extent, ramp_slope_deg). A section that would start relief before
    relief_start is flat (kind friction); a course has at most feature_capacity(terrain) features.
    A soft section draws its soil modulus from terrain.soil.modulus, after its kind and mu."""
    sections, x, end = [], float(terrain.course_start), float(terrain.course_start + terrain.course_length)
    level = 0.0
    room = feature_capacity(terrain)
    kinds = tuple(terrain.kinds)
    y_low, y_high = terrain.lateral_extent
    while x < end:
        length = _uniform(rng, terrain.section_length)
        x_end = min(x + length, end)
        mu = _uniform(rng, terrain.friction)
        kind = kinds[int(rng.integers(len(kinds)))] if len(kinds) > 1 else kinds[0]
        if kind != "friction" and x < terrain.relief_start:
            kind = "friction"
        rise, bumps, modulus = 0.0, (), 0.0
        if kind == "soft":
            modulus = _uniform(rng, terrain.soil.modulus)
        elif kind == "rough":
            n = min(int(rng.poisson(terrain.bump_density * (x_end - x) * (y_high - y_low))), room - 1)
            drawn = []
            for _ in range(n):
                height, radius = _uniform(rng, terrain.bump_height), _uniform(rng, terrain.bump_radius)
                centre_x, centre_y = float(rng.uniform(x, x_end)), float(rng.uniform(y_low, y_high))
                if x + 2.0 * radius <= centre_x <= x_end - 2.0 * radius:  # a bump too close to an edge is left out
                    drawn.append(HeightBump(height, centre_x, centre_y, radius))
            bumps = tuple(drawn)
        elif kind == "ramp":
            # tanh step of width w: steepest slope rise / (2 w) with w = length / 6.
            rise = (x_end - x) * math.tan(math.radians(_uniform(rng, terrain.ramp_slope_deg))) / 3.0
        room -= len(bumps) + (kind == "ramp") + 2 * (kind == "soft")
        sections.append(Section(x, x_end, kind, mu, rise, bumps, level, modulus))
        level += rise
        x += length
    return sections


def friction_field(sections: list[Section], default: tuple[float, float], kinetic_ratio: float) -> FrictionField:
    """The course's friction: each section a strip of its mu_s (mu_k = kinetic_ratio mu_s), the
    default (mu_s, mu_k) beyond the course."""
    return FrictionField(default, tuple(FrictionPatch.strip_x(s.x_start, s.x_end, s.mu, kinetic_ratio * s.mu) for s in sections))


def height_field(sections: list[Section], soil_depth: float = 0.0) -> HeightField:
    """The course's relief: its bumps, for each ramp a smooth step of its rise centred on the
    section, of width length / 6 (so tanh(3) = 99.5 % of the rise happens inside the section), and
    for each soft section the rigid bed under its soil: a pit soil_depth [m] deep whose walls are
    steps of width length / 24 centred an eighth of the section from its ends."""
    steps = []
    for s in sections:
        length = s.x_end - s.x_start
        if s.kind == "ramp" and s.rise != 0.0:
            steps.append(HeightStep(s.rise, 0.5 * (s.x_start + s.x_end), length / 6.0))
        elif s.kind == "soft" and soil_depth > 0.0:
            steps += [HeightStep(-soil_depth, s.x_start + length / 8.0, length / 24.0), HeightStep(soil_depth, s.x_end - length / 8.0, length / 24.0)]
    bumps = tuple(b for s in sections for b in s.bumps)
    return HeightField(0.0, steps=tuple(steps), bumps=bumps)


def soil_of(terrain, modulus: float) -> BekkerSoil:
    """The BekkerSoil of a soft section of `terrain` (a TerrainConfig) of modulus k [Pa/m^n]."""
    soil = terrain.soil
    return BekkerSoil(modulus, soil.exponent, soil.unloading_stiffness, soil.damping)


def soil_patches(sections: list[Section], terrain, kinetic_ratio: float) -> tuple[SoilPatch, ...]:
    """The soft sections as strips of soil across Y: each flush with the ground before it (its
    level), of its own soil and friction (mu_s its mu, mu_k = kinetic_ratio mu_s)."""
    return tuple(
        SoilPatch(s.x_start, s.x_end, level=s.level, soil=soil_of(terrain, s.soil_modulus), mu_s=s.mu, mu_k=kinetic_ratio * s.mu) for s in sections if s.kind == "soft"
    )


def rut_grid(sections: list[Section], terrain) -> RutGrid | None:
    """The cells (terrain.soil.rut_cell) over the soft sections and terrain.lateral_extent in which the
    soil keeps its ruts, or None without soft sections."""
    soft = [s for s in sections if s.kind == "soft"]
    if not soft:
        return None
    y_low, y_high = terrain.lateral_extent
    return RutGrid(min(s.x_start for s in soft), max(s.x_end for s in soft), y_low, y_high, terrain.soil.rut_cell)


def has_relief(terrain) -> bool:
    """Whether a TerrainConfig can draw rough, ramp or soft sections (the env then needs the height-field contact)."""
    return any(k != "friction" for k in terrain.kinds)


def has_soil(terrain) -> bool:
    """Whether a TerrainConfig can draw soft sections (the env's fin then carries a soil effect)."""
    return "soft" in terrain.kinds
