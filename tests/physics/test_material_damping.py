"""Kelvin-Voigt material damping: velocity tangent, dissipation, no damping of rigid motion."""

import numpy as np
import pytest

import physics as ph
from physics.effects.material_damping import KelvinVoigtDamping


def scene_and_state(seed=0):
    mesh = ph.rectangle_mesh(0.3, 0.2, 3, 2, pattern="alternating")
    plate = ph.Plate(mesh, ph.NeoHookean(5e5), 0.002, 1200.0)
    kv = KelvinVoigtDamping(plate, 0.01, 0.02)
    scene = ph.Scene([plate], [kv])
    rng = np.random.default_rng(seed)
    q = plate.reference_coordinates() + 0.05 * rng.standard_normal(plate.n_coordinates)
    v = rng.standard_normal(plate.n_coordinates)
    return scene, kv, q, v


def applied(kv, scene, q, v):
    f = np.zeros(scene.n_coordinates)
    kv.evaluate(ph.EvaluationContext(scene, q, v), f, False)
    return f


@pytest.mark.slow
def test_velocity_tangent_matches_finite_differences():
    scene, kv, q, v = scene_and_state()
    [(_, D)] = kv.evaluate(ph.EvaluationContext(scene, q, v), np.zeros(scene.n_coordinates), True)
    [dofs] = kv.coupling(scene)
    C = np.zeros((scene.n_coordinates,) * 2)
    for e in range(dofs.shape[0]):
        C[np.ix_(dofs[e], dofs[e])] += D[e]
    h = 1e-6
    C_fd = np.empty_like(C)
    for i in range(v.size):
        dv = np.zeros(v.size)
        dv[i] = h
        C_fd[:, i] = -(applied(kv, scene, q, v + dv) - applied(kv, scene, q, v - dv)) / (2 * h)
    # The force is linear in v: central differences are exact up to round-off (1e-8 relative).
    assert np.abs(C - C_fd).max() <= 1e-8 * np.abs(C).max()
    assert np.abs(C - C.T).max() <= 1e-12 * np.abs(C).max()


def test_dissipation_is_non_negative_and_equals_v_dot_force():
    for seed in range(4):
        scene, kv, q, v = scene_and_state(seed)
        power = kv.measurements(ph.EvaluationContext(scene, q, v))["power"]
        assert power >= 0.0
        assert power == pytest.approx(-float(v @ applied(kv, scene, q, v)), rel=1e-12)


def test_rigid_velocity_fields_are_not_damped():
    scene, kv, q, _ = scene_and_state()
    # v = w x r + u for positions, w x r_x, w x r_y for the slopes: a rigid velocity field.
    w, u = np.array([0.3, -1.2, 0.7]), np.array([0.5, 0.1, -0.2])
    nodes = q.reshape(-1, 3, 3)
    v = np.cross(w, nodes)
    v[:, 0] += u
    f = applied(kv, scene, q, v.ravel())
    _, _, v_random = scene_and_state()[1:]
    scale = np.abs(applied(kv, scene, q, v_random)).max()
    # Rigid motion has zero strain rate: the force vanishes to round-off relative to a generic one.
    assert np.abs(f).max() <= 1e-12 * scale


def test_bad_retardation_time_is_rejected():
    mesh = ph.rectangle_mesh(1, 1, 1, 1, pattern="right")
    plate = ph.Plate(mesh, ph.NeoHookean(5e5), 0.002, 1200.0)
    with pytest.raises(ValueError, match="retardation_time"):
        KelvinVoigtDamping(plate, -1.0)
    with pytest.raises(ValueError, match="bending_retardation_time"):
        KelvinVoigtDamping(plate, 0.1, float("nan"))


def test_rayleigh_is_mass_plus_stiffness_proportional():
    from physics.effects.material_damping import RayleighDamping
    from physics.effects.springs import MassDamping

    scene, kv, q, v = scene_and_state()
    plate = scene.bodies[0]
    ray = RayleighDamping(plate, 0.7, 0.01)
    mass = MassDamping([plate], 0.7)
    ctx = ph.EvaluationContext(scene, q, v)
    f_ray, f_sum = np.zeros(scene.n_coordinates), np.zeros(scene.n_coordinates)
    ray.evaluate(ctx, f_ray, False)
    mass.evaluate(ctx, f_sum, False)
    KelvinVoigtDamping(plate, 0.01).evaluate(ctx, f_sum, False)
    # Same arithmetic in the same order of the two parts: equal to round-off.
    np.testing.assert_allclose(f_ray, f_sum, rtol=0, atol=1e-12 * np.abs(f_sum).max())
    scratch = np.zeros(scene.n_coordinates)
    [(_, D)] = ray.evaluate(ctx, scratch, True)
    [(_, Dm)] = mass.evaluate(ctx, scratch, True)
    [(_, Dk)] = KelvinVoigtDamping(plate, 0.01).evaluate(ctx, scratch, True)
    np.testing.assert_allclose(D, Dm + Dk, rtol=0, atol=1e-12 * np.abs(D).max())
    assert ray.measurements(ctx)["power"] == pytest.approx(-float(v @ f_ray), rel=1e-12)


def test_scene_folds_kelvin_voigt_into_the_plate_kernels():
    # The scene evaluates a plate's Kelvin-Voigt force inside the plate's force pass and, for a
    # weighted tangent a K + b C, its velocity tangent inside the plate's tangent pass. Both must
    # equal the separate evaluations (the elastic kernel alone plus the effect's own kernels) to
    # round-off: 1e-13 of the largest entry (sums taken in a different order).
    scene, kv, q, v = scene_and_state(seed=2)
    plate = kv.body
    ctx = ph.EvaluationContext(scene, q, v)
    dofs = plate.element_coordinates
    fe, Ke, _ = plate.elastic_forces(q, dofs, True)
    residual = np.zeros(scene.n_coordinates)
    np.add.at(residual, dofs, fe)
    residual -= applied(kv, scene, q, v)
    [(_, Ce)] = kv.evaluate(ctx, np.zeros(scene.n_coordinates), True)
    a, b = 2.5e-6, 4e-3  # beta h^2 and gamma h of a 5 ms step
    weighted = np.zeros((scene.n_coordinates,) * 2)
    for e in range(dofs.shape[0]):
        weighted[np.ix_(dofs[e], dofs[e])] += a * Ke[e] + b * Ce[e]
    for want_tangent in (False, True):
        ev = scene.evaluate(ctx, want_tangent, tangent_weights=(a, b) if want_tangent else None)
        assert np.abs(ev.residual - residual).max() <= 1e-13 * np.abs(residual).max()
    dense = scene.pattern.matrix(ev.combined).toarray()
    assert np.abs(dense - weighted).max() <= 1e-13 * np.abs(weighted).max()
    assert ev.stiffness is None and ev.damping is None
    # A third weight c adds c M, the scene's mass matrix (the integrator's whole iteration matrix):
    # the same entries plus c M exactly where M is stored (1e-13 of the largest entry again).
    c = 0.9
    with_mass = scene.pattern.matrix(scene.evaluate(ctx, True, tangent_weights=(a, b, c)).combined).toarray()
    mass = scene.pattern.matrix(scene.mass_data).toarray()
    assert np.abs(with_mass - (dense + c * mass)).max() <= 1e-13 * np.abs(with_mass).max()
    # Without weights the scene still returns K and C apart, C from the effect itself.
    ev = scene.evaluate(ctx, True)
    assert np.abs(a * scene.pattern.matrix(ev.stiffness).toarray() + b * scene.pattern.matrix(ev.damping).toarray() - dense).max() <= 1e-13 * np.abs(dense).max()


def test_stiffness_weight_must_be_positive():
    scene, kv, q, v = scene_and_state()
    with pytest.raises(ValueError, match="stiffness_weight"):
        kv.body.elastic_forces(q, kv.body.element_coordinates, True, stiffness_weight=0.0)
