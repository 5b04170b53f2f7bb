"""Rough ground (physics.effects.heightfield): the surface, the closest-point projection, a flat
field against the plane contact, the skip rule and the projection's failure. The resting sheet and
the tangent are the validation cases heightfield-rest and heightfield-tangent."""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.contact import GroundContact, Plane, body_points, plate_nodes
from physics.effects.heightfield import HeightBump, HeightField, HeightFieldContact, HeightMode, HeightStep, _project, _surface
from physics.errors import ConvergenceError
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene
from physics.bodies.reference_node import PointMass

FIELD = HeightField(0.01, (HeightMode(0.004, 0.12, 0.2, 0.3), HeightMode(0.002, math.inf, -0.09, 1.0)), (HeightStep(0.003, 0.05, 0.01), HeightStep(-0.002, -0.04, 0.02)), (HeightBump(0.003, 0.02, -0.01, 0.015), HeightBump(-0.002, -0.05, 0.04, 0.01)))


@pytest.mark.parametrize("make, message", [
    (lambda: HeightMode(0.01, 0.0), "wavelength_x"),
    (lambda: HeightMode(float("nan")), "amplitude"),
    (lambda: HeightStep(0.01, 0.0, 0.0), "width"),
    (lambda: HeightStep(float("inf")), "finite"),
    (lambda: HeightField(float("nan")), "base"),
    (lambda: HeightBump(0.01, radius=-0.01), "radius"),
])
def test_bad_fields_raise(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_bad_types_raise():
    with pytest.raises(TypeError, match="HeightMode"):
        HeightField(0.0, (HeightStep(0.01),))
    plate = Plate(rectangle_mesh(0.1, 0.1, 1, 1, "crossed"), NeoHookean(5e5), 0.004, 1200.0)
    with pytest.raises(TypeError, match="HeightField"):
        HeightFieldContact(Plane(), plate_nodes(plate))


def test_surface_derivatives_match_finite_differences():
    rng = np.random.default_rng(0)
    features = FIELD.feature_array()
    h = 1e-6
    for x, y in rng.uniform(-0.1, 0.1, (20, 2)):
        v = np.array(_surface(x, y, FIELD.base, features))
        dx = (np.array(_surface(x + h, y, FIELD.base, features)) - np.array(_surface(x - h, y, FIELD.base, features))) / (2 * h)
        dy = (np.array(_surface(x, y + h, FIELD.base, features)) - np.array(_surface(x, y - h, FIELD.base, features))) / (2 * h)
        # Reference: central differences of h and its first derivatives; tolerance 1e-6 of the
        # derivatives' scale (truncation h^2 |h'''| ~ 1e-9, round-off 1e-16 / h ~ 1e-10).
        np.testing.assert_allclose([dx[0], dy[0], dx[1], dx[2], dy[2]], [v[1], v[2], v[3], v[4], v[5]], rtol=0, atol=1e-6 * max(1.0, np.abs(v[3:]).max()))


def test_projection_is_the_closest_point():
    rng = np.random.default_rng(1)
    features = FIELD.feature_array()
    c, n, N = np.zeros(3), np.zeros(3), np.zeros((3, 3))
    for xy in rng.uniform(-0.08, 0.08, (10, 2)):
        x = np.array([xy[0], xy[1], float(FIELD.height(*xy)) + rng.uniform(-0.004, 0.004)])
        assert _project(x, FIELD.base, features, c, n, N) > 0
        # The closest point lies on the surface and x - c is along its normal (1e-12 m).
        assert c[2] == pytest.approx(float(FIELD.height(c[0], c[1])), abs=1e-15)
        r = x - c
        assert np.linalg.norm(r - (r @ n) * n) <= 1e-12
        # Against a brute-force search over a 1 um grid around c (the distance may only be smaller there by the grid's resolution).
        g = np.linspace(-2e-3, 2e-3, 401)
        X, Y = np.meshgrid(c[0] + g, c[1] + g)
        d = np.sqrt((X - x[0]) ** 2 + (Y - x[1]) ** 2 + (FIELD.height(X, Y) - x[2]) ** 2)
        assert np.linalg.norm(r) <= d.min() + 1e-9


def _flat_pair():
    """The same sheet, anchors and states on a flat height field and on the plane at its base."""
    plate = Plate(rectangle_mesh(0.1, 0.1, 2, 2, "crossed"), NeoHookean(5e5), 0.004, 1200.0)
    kw = dict(normal_stiffness=1e6, tangential_stiffness=5e5, mu_s=0.6, mu_k=0.4, normal_damping=300.0, tangential_damping=200.0)
    flat = HeightFieldContact(HeightField(0.02), plate_nodes(plate), **kw)
    plane = GroundContact(Plane((0.0, 0.0, 0.02)), plate_nodes(plate), **kw)
    rng = np.random.default_rng(4)
    q = np.zeros((plate.mesh.n_nodes, 9))
    q[:, 0:2] = plate.mesh.nodes
    q[:, 3] = q[:, 7] = 1.0
    q[:, 2] = 0.022 - rng.uniform(-0.001, 0.003, plate.mesh.n_nodes)
    return plate, flat, plane, q.ravel(), rng.uniform(-0.05, 0.05, q.size)


def test_a_flat_field_is_the_plane():
    plate, flat, plane, q, v = _flat_pair()
    results = []
    for effect in (flat, plane):
        scene = Scene([plate], [effect])
        extras = scene.with_history(EvaluationContext(scene, q))
        h = extras[effect.history_key]
        shifted = type(h)(h.anchor + np.where(np.arange(h.state.size) % 2 == 0, 1e-5, 2e-3)[:, None], np.full(h.state.size, 1), h.normal_force, h.friction_force, 0.0)
        extras[effect.history_key] = shifted
        ctx = EvaluationContext(scene, q, v, 0.0, 1.0, extras)
        f = np.zeros(scene.n_coordinates)
        [(K, D)] = effect.evaluate(ctx, f, True)
        committed = effect.commit(ctx)[effect.history_key]
        results.append((f, K, D, committed))
    (f1, K1, D1, h1), (f2, K2, D2, h2) = results
    # Reference: GroundContact on the plane z = base; the height field's projection of a flat
    # ground is exact, so the two agree to round-off (1e-12 of the largest entry).
    assert np.any(h2.state == 2) and np.any(h2.state == 1)
    np.testing.assert_allclose(f1, f2, rtol=0, atol=1e-12 * np.abs(f2).max())
    np.testing.assert_allclose(K1, K2, rtol=0, atol=1e-12 * np.abs(K2).max())
    np.testing.assert_allclose(D1, D2, rtol=0, atol=1e-12 * np.abs(D2).max())
    np.testing.assert_array_equal(h1.state, h2.state)
    np.testing.assert_allclose(h1.anchor, h2.anchor, rtol=0, atol=1e-15)
    np.testing.assert_allclose(h1.friction_force, h2.friction_force, rtol=0, atol=1e-12 * np.abs(h2.friction_force).max())


def _point_over(field, x, y, height, offset=0.0):
    mass = PointMass(0.1)
    ground = HeightFieldContact(field, body_points(mass, None, 1e-4, offset), 1e7, name="ground")
    scene = Scene([mass], [ground])
    q = np.array([x, y, float(field.height(x, y)) + height])
    return scene, ground, q


def test_points_on_a_slope_touch_along_the_normal_and_far_ones_are_skipped():
    slope = HeightField(0.0, (HeightMode(0.01, 0.1),))  # steepest slope 2 pi 0.01 / 0.1 = 0.63 at x = 0.025
    # 0.5 mm above the surface vertically but, on the 32 degree flank, 0.42 mm along the normal:
    # a 0.45 mm gap offset touches (penetration 0.5 cos(32 deg) - 0.45 = -0.026 mm).
    scene, ground, q = _point_over(slope, 0.025, 0.0, 0.5e-3, offset=0.45e-3)
    extras = scene.with_history(EvaluationContext(scene, q))
    f = np.zeros(3)
    ground.evaluate(EvaluationContext(scene, q, np.zeros(3), 0.0, 1.0, extras), f, False)
    n = np.array([0.2 * np.pi, 0.0, 1.0]) / np.hypot(0.2 * np.pi, 1.0)
    assert np.linalg.norm(f) > 0.0
    # The force is along the closest point's normal, which differs from the normal under the point
    # only by the curvature over the 0.4 mm offset (< 1 degree); tolerance 2 degrees.
    assert np.degrees(np.arccos(f @ n / np.linalg.norm(f))) < 2.0
    # A point 1 cm above the surface is beyond the skip height and is not projected (no normal recorded).
    scene, ground, q = _point_over(slope, 0.025, 0.0, 0.01)
    extras = scene.with_history(EvaluationContext(scene, q))
    ground._run(EvaluationContext(scene, q, np.zeros(3), 0.0, 1.0, extras), extras[ground.history_key], False, None)
    assert np.isinf(ground._normals[1][0])


def test_a_projection_that_fails_raises_a_convergence_error():
    # 5 cm below a 4 mm-radius crest (a = 0.02 m, wavelength 0.06 m: curvature 0.02 (2 pi / 0.06)^2 = 219 /m).
    sharp = HeightField(0.0, (HeightMode(0.02, 0.06),))
    scene, ground, q = _point_over(sharp, 0.0, 0.0, -0.05)
    with pytest.raises(ConvergenceError, match="height field"):
        scene.with_history(EvaluationContext(scene, q))


def _slide_up_a_kerb(compiled: bool, mu: float = 0.0):
    """A point mass launched at 1.5 m/s along +X over a 5 mm kerb at x = 0.15 m whose flank (about
    0.1 m long) is gentle enough to keep it on the ground (top curvature 0.77 H / w^2 = 1.5 /m
    < g / v^2 = 4.4 /m), 0.35 s; rows (t, q (3), v (3), mechanical energy [J])."""
    from physics.effects.loads import Gravity
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    g, area, penalty = 9.81, 1e-3, 1e8
    body = PointMass(1.0, position=(0.0, 0.0, -g / (penalty * area)), name="slider")
    kerb = HeightField(0.0, steps=(HeightStep(0.005, 0.15, 0.05),))
    contact = HeightFieldContact(kerb, body_points(body, None, area), penalty, mu_s=mu, name="ground")
    scene = Scene([body], [Gravity([body], (0.0, 0.0, -g)), contact])
    assert scene.compiled  # the height field offers its own compiled term
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=1.0, h_max=2e-4, h_min=1e-8, rtol=1e-10, atol=1e-12, compiled_iterations=compiled))
    rows = []

    def record(s):
        energy = 0.5 * float(s.v @ s.v) + g * float(s.q[2]) + contact.potential_energy(EvaluationContext(scene, s.q, s.v, s.t, 1.0, s.extras))
        rows.append((s.t, *s.q, *s.v, energy))

    ga.advance(ga.initial_state(v=(1.5, 0.0, 0.0), h=2e-4), 0.35, on_step=record)
    return np.array(rows)


@pytest.mark.slow
def test_a_frictionless_slider_climbs_a_kerb_with_its_energy_and_both_paths_agree():
    compiled, loop = _slide_up_a_kerb(True), _slide_up_a_kerb(False)
    # The compiled core and the Python loop evaluate the same kernel: equal to round-off (m, m/s).
    np.testing.assert_allclose(compiled, loop, rtol=0, atol=1e-12)
    x, z, vx, vz, energy = compiled[:, 1], compiled[:, 3], compiled[:, 4], compiled[:, 6], compiled[:, 7]
    assert x[-1] > 0.4 and np.all(np.isfinite(compiled))
    # Reference: a frictionless ground conserves kinetic + gravitational + penalty energy; the
    # trapezoidal rule (rho_inf = 1) keeps it to its truncation on the 0.2 ms steps (measured 9e-8
    # of the kinetic energy; tolerance 1e-5), and the speed on top is sqrt(v0^2 - 2 g H) (6e-5; tolerance 5e-4).
    assert np.abs(energy - energy[0]).max() <= 1e-5 * 0.5 * 1.5**2
    on_top = x > 0.35
    assert np.hypot(vx[on_top], vz[on_top]).mean() == pytest.approx(np.sqrt(1.5**2 - 2 * 9.81 * 0.005), rel=5e-4)
    assert z[on_top].mean() == pytest.approx(0.005, abs=1e-4)  # on top of the kerb (penetration 0.1 mm)


def test_set_field_changes_the_ground_of_a_compiled_scene_in_place():
    from physics.effects.loads import Gravity

    mass = PointMass(0.1, position=(0.02, 0.0, 0.004))
    ground = HeightFieldContact(HeightField(0.0), body_points(mass, None, 1e-4), 1e7, capacity=2)
    scene = Scene([mass], [Gravity([mass], (0.0, 0.0, -9.81)), ground])
    assert scene.compiled
    q = np.array([0.02, 0.0, 0.004])
    extras = scene.with_history(EvaluationContext(scene, q))

    def compiled_force():
        return -scene.evaluate(EvaluationContext(scene, q, np.zeros(3), 0.0, 1.0, extras), False).residual.copy()  # the applied force: a point mass has no internal force

    above = compiled_force()  # 4 mm above the flat ground: gravity only
    ground.set_field(HeightField(0.0, bumps=(HeightBump(0.005, 0.02, 0.0, 0.01),)))  # a 5 mm bump under the point
    pressed = compiled_force()
    # Reference: the penalty law, f = k_N A (h - z) = 1e7 1e-4 (0.005 - 0.004) = 1 N up at the bump's top.
    assert pressed[2] - above[2] == pytest.approx(1.0, rel=1e-9)
    ground.set_field(HeightField(0.0))
    np.testing.assert_array_equal(compiled_force(), above)
    with pytest.raises(ValueError, match="capacity 2"):
        ground.set_field(HeightField(0.0, bumps=tuple(HeightBump(0.001, x) for x in (0.0, 0.1, 0.2))))


def test_the_slope_bound_holds_and_does_not_add_up_distant_steps():
    """Twenty random steps along 1.5 m (pit walls and ramps): the bound is at least the steepest
    slope sampled every 0.05 mm (the bound's claim), at most the sum of the steps' steepest slopes,
    and for steps far apart it is close to the steepest one alone (1 % here), not their sum."""
    rng = np.random.default_rng(3)
    steps = tuple(HeightStep(float(rng.uniform(-0.012, 0.012)), float(rng.uniform(0.0, 1.5)), float(rng.uniform(0.002, 0.03))) for _ in range(20))
    field = HeightField(0.0, steps=steps)
    x = np.arange(-0.1, 1.6, 5e-5)
    slopes = np.abs(np.gradient(field.height(x, np.zeros_like(x)), x))
    total = sum(abs(s.height) / (2.0 * s.width) for s in steps)
    assert slopes.max() <= field.max_slope <= total
    apart = HeightField(0.0, steps=tuple(HeightStep(0.01, 0.2 * k, 0.003) for k in range(8)))
    assert apart.max_slope == pytest.approx(0.01 / 0.006, rel=0.01) and 8 * 0.01 / 0.006 > 7 * apart.max_slope
