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
    assert {s.kind for s in sections} == set(courses.KINDS)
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
