"""FinTerrain-v0's course generator (fufgym.envs.courses): sections, relief, friction, seeding."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from fufgym.envs import courses


def _terrain(**kw):
    base = dict(course_start=-0.1, course_length=1.5, section_length=(0.05, 0.2), friction=(0.2, 1.0), kinds=("friction", "rough", "ramp"),
                relief_start=0.5, bump_height=(0.002, 0.006), bump_radius=(0.01, 0.03), bump_density=150.0, lateral_extent=(-0.02, 0.14), ramp_slope_deg=(-10.0, 10.0))
    base.update(kw)
    return SimpleNamespace(**base)


def test_a_course_tiles_its_length_and_keeps_relief_off_the_start():
    terrain = _terrain()
    sections = courses.draw_course(np.random.default_rng(0), terrain)
    starts = np.array([s.x_start for s in sections])
    ends = np.array([s.x_end for s in sections])
    assert starts[0] == terrain.course_start and ends[-1] == pytest.approx(terrain.course_start + terrain.course_length, abs=1e-12)
    np.testing.assert_array_equal(starts[1:], ends[:-1])  # no gaps, no overlaps
    assert {s.kind for s in sections} == set(terrain.kinds)
    assert all(s.kind == "friction" for s in sections if s.x_start < terrain.relief_start)
    field = courses.height_field(sections)
    x = np.linspace(terrain.course_start, terrain.relief_start - 0.03, 200)
    # Flat where the fin forms: a bump sits two radii inside its section (its tail 3 radii off, 1.1 %
    # of <= 6 mm), a ramp leaks 0.25 % of its <= 12 mm rise; so below 0.1 mm up to 3 cm before relief_start.
    for seed in range(10):
        field = courses.height_field(courses.draw_course(np.random.default_rng(seed), terrain))
        heights = np.concatenate([field.height(x, np.full_like(x, y)) for y in (0.0, 0.06, 0.12)])
        assert np.abs(heights).max() < 1e-4


def test_sections_carry_what_their_kind_says():
    terrain = _terrain()
    sections = courses.draw_course(np.random.default_rng(3), terrain)
    for s in sections:
        assert terrain.friction[0] <= s.mu <= terrain.friction[1]
        if s.kind == "ramp":
            assert abs(s.slope_deg) <= 10.0 + 1e-9 and s.bumps == ()
            step = next(st for st in courses.height_field([s]).steps)
            assert math.degrees(math.atan(abs(step.height) / (2 * step.width))) == pytest.approx(abs(s.slope_deg), rel=1e-12)
        elif s.kind == "rough":
            assert s.rise == 0.0
            for b in s.bumps:
                assert s.x_start + 2 * b.radius <= b.x <= s.x_end - 2 * b.radius and -0.02 <= b.y <= 0.14
                assert 0.002 <= b.amplitude <= 0.006 and 0.01 <= b.radius <= 0.03
        else:
            assert s.rise == 0.0 and s.bumps == ()
    field = courses.height_field(sections)
    # A ramp raises the ground for the rest of the course: far beyond it the height is the sum of the rises (1e-9 m).
    total = sum(s.rise for s in sections)
    far = sections[-1].x_end + 10.0
    assert float(field.height(far, 1.0)) == pytest.approx(total, abs=1e-9)
    assert len(field.bumps) + len(field.steps) <= courses.feature_capacity(terrain)


def test_the_same_seed_gives_the_same_course_and_friction():
    terrain = _terrain()
    a = courses.draw_course(np.random.default_rng(7), terrain)
    b = courses.draw_course(np.random.default_rng(7), terrain)
    c = courses.draw_course(np.random.default_rng(8), terrain)
    assert a == b and a != c
    field = courses.friction_field(a, (0.6, 0.48), 0.8)
    mid = [(0.5 * (s.x_start + s.x_end), 0.05) for s in a]
    mu_s, mu_k = field.coefficients(np.array(mid))
    np.testing.assert_allclose(mu_s, [s.mu for s in a], rtol=1e-15)
    np.testing.assert_allclose(mu_k, [0.8 * s.mu for s in a], rtol=1e-15)


def test_a_friction_only_course_has_no_relief_and_the_capacity_holds():
    flat = courses.draw_course(np.random.default_rng(1), _terrain(kinds=("friction",)))
    assert all(s.kind == "friction" for s in flat) and not courses.has_relief(_terrain(kinds=("friction",)))
    assert courses.height_field(flat) == courses.height_field([])
    dense = _terrain(kinds=("rough",), bump_density=5000.0)
    sections = courses.draw_course(np.random.default_rng(2), dense)
    assert sum(len(s.bumps) for s in sections) <= courses.feature_capacity(dense)
    assert math.isfinite(float(courses.height_field(sections).height(0.7, 0.05)))


SOIL = SimpleNamespace(modulus=(3e4, 3e5), exponent=1.0, unloading_stiffness=1e6, damping=1e3, depth=0.01, rut_cell=0.002)


def test_soft_sections_fill_pits_flush_with_the_ground_before_them():
    """Courses of ramps and soft sections (10 seeds): each soft section is a strip of soil at the
    height the ramps before it reached (its level, the sum of their rises), of its own modulus and
    friction; the rigid bed under it lies soil.depth below that level in its middle and rises to
    the level at its ends. Tolerance 1e-4 m: a ramp leaks 0.25 % of its <= 12 mm rise beyond its
    section, a pit wall 0.25 % of the 10 mm depth beyond its quarter."""
    terrain = _terrain(kinds=("soft", "ramp"), relief_start=-0.1, soil=SOIL)
    seen = set()
    for seed in range(10):
        sections = courses.draw_course(np.random.default_rng(seed), terrain)
        field = courses.height_field(sections, SOIL.depth)
        patches = courses.soil_patches(sections, terrain, 0.8)
        soft = [s for s in sections if s.kind == "soft"]
        assert len(patches) == len(soft) and len(field.steps) + len(field.bumps) <= courses.feature_capacity(terrain)
        rise = 0.0
        for s in sections:
            assert s.level == rise and (s.soil_modulus > 0.0) == (s.kind == "soft")
            rise += s.rise
            seen.add(s.kind)
        for s, patch in zip(soft, patches):
            assert (patch.x_min, patch.x_max, patch.level, patch.mu_s, patch.mu_k) == (s.x_start, s.x_end, s.level, s.mu, 0.8 * s.mu)
            assert patch.soil.modulus == s.soil_modulus and SOIL.modulus[0] <= s.soil_modulus <= SOIL.modulus[1]
            middle, ends = 0.5 * (s.x_start + s.x_end), np.array([s.x_start, s.x_end - 1e-9])
            assert abs(float(field.height(middle, 0.05)) - (s.level - SOIL.depth)) < 1e-4
            assert np.abs(field.height(ends, np.full(2, 0.05)) - s.level).max() < 1e-4
        grid = courses.rut_grid(sections, terrain)
        if soft:
            assert (grid.x_min, grid.x_max, grid.y_min, grid.y_max, grid.cell) == (soft[0].x_start, soft[-1].x_end, -0.02, 0.14, SOIL.rut_cell)
        else:
            assert grid is None
    assert seen == {"soft", "ramp"}
