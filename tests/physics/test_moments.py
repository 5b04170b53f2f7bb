"""NodalMoment and EdgeMoment: virtual work, tangent, follower frame, edge lumping.

References: the virtual work of a moment M on a rigid rotation delta_theta is M . delta_theta
(exact, round-off tolerances); the tangent is checked against central differences of the force
(tolerance 1e-7 relative: truncation O(h^2) with h = 1e-6).
"""

import numpy as np
import pytest

import physics as ph
from physics.effects.moments import slope_forces


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _random_frames(n, rng):
    R = np.array([_rotation(rng.standard_normal(3), rng.uniform(0, np.pi)) for _ in range(n)])
    return R[:, :, 0], R[:, :, 1]


@pytest.mark.parametrize("follower", [False, True])
def test_virtual_work_of_a_rigid_rotation_is_moment_times_angle(follower):
    rng = np.random.default_rng(0)
    rx, ry = _random_frames(20, rng)
    M = rng.standard_normal((20, 3))
    Qx, Qy = slope_forces(rx, ry, M, follower)
    # The global moment the load stands for: M itself, or its frame components turned with the node.
    nh = np.cross(rx, ry)
    M_global = M if not follower else M[:, :1] * rx + M[:, 1:2] * np.cross(nh, rx) + M[:, 2:] * nh
    for _ in range(5):
        dtheta = rng.standard_normal((20, 3))
        work = np.sum(Qx * np.cross(dtheta, rx) + Qy * np.cross(dtheta, ry), axis=1)
        np.testing.assert_allclose(work, np.sum(M_global * dtheta, axis=1), rtol=0, atol=1e-12)


def test_follower_moment_on_a_rotated_node_is_the_rotated_fixed_moment():
    rng = np.random.default_rng(1)
    R = _rotation([0.3, -1.0, 0.4], 1.1)
    rx = (R @ np.array([1.2, 0.1, 0.0]))[None]  # stretched and sheared slopes
    ry = (R @ np.array([0.05, 0.9, 0.0]))[None]
    M = rng.standard_normal((1, 3))
    # At the reference the frame is X, Y, Z: follower and fixed agree; rotated, the follower
    # acts as the fixed moment R M.
    ref = slope_forces(np.array([[1.2, 0.1, 0.0]]), np.array([[0.05, 0.9, 0.0]]), M, True)
    Qx, Qy = slope_forces(rx, ry, M, True)
    np.testing.assert_allclose(Qx[0], R @ ref[0][0], atol=1e-14)
    np.testing.assert_allclose(Qy[0], R @ ref[1][0], atol=1e-14)


def _moment_scene(follower, load_type):
    mesh = ph.rectangle_mesh(1.0, 0.2, 3, 2, pattern="crossed")
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e6, 0.3), 0.01, 1000.0)
    tip = mesh.node_set("right")
    if load_type == "edge":
        load = ph.EdgeMoment(plate, tip, moment_per_length=(0.3, -1.0, 0.2), follower=follower)
    else:
        load = ph.NodalMoment(plate, tip, (0.3, -1.0, 0.2), follower=follower)
    return plate, ph.Scene([plate], [load], [ph.Clamp(plate, mesh.node_set("left"))]), load


@pytest.mark.parametrize("follower", [False, True])
@pytest.mark.parametrize("load_type", ["nodal", "edge"])
def test_moment_tangent_matches_finite_differences(follower, load_type):
    plate, scene, load = _moment_scene(follower, load_type)
    rng = np.random.default_rng(2)
    q = scene.reference + 0.2 * rng.standard_normal(scene.n_coordinates)
    ctx = ph.EvaluationContext(scene=scene, q=q, load_factor=0.7)
    [(K, D)] = load.evaluate(ctx, np.zeros(scene.n_coordinates), True)
    assert D is None
    [dofs] = load.coupling(scene)
    h = 1e-6
    for n in range(len(dofs)):
        Kfd = np.empty((6, 6))
        for k in range(6):
            fp = np.zeros(scene.n_coordinates)
            fm = np.zeros(scene.n_coordinates)
            qp, qm = q.copy(), q.copy()
            qp[dofs[n, k]] += h
            qm[dofs[n, k]] -= h
            load.evaluate(ph.EvaluationContext(scene=scene, q=qp, load_factor=0.7), fp, False)
            load.evaluate(ph.EvaluationContext(scene=scene, q=qm, load_factor=0.7), fm, False)
            Kfd[:, k] = -(fp[dofs[n]] - fm[dofs[n]]) / (2 * h)
        np.testing.assert_allclose(K[n], Kfd, rtol=0, atol=1e-7 * np.abs(Kfd).max())


def test_fixed_direction_moment_tangent_is_not_symmetric_in_3d():
    _, scene, load = _moment_scene(False, "nodal")
    rng = np.random.default_rng(3)
    q = scene.reference + 0.2 * rng.standard_normal(scene.n_coordinates)
    [(K, _)] = load.evaluate(ph.EvaluationContext(scene=scene, q=q), np.zeros(scene.n_coordinates), True)
    assert np.abs(K - np.swapaxes(K, 1, 2)).max() > 1e-3 * np.abs(K).max()


def test_edge_moment_lumps_its_total_on_the_edge_nodes():
    mesh = ph.rectangle_mesh(1.0, 0.3, 2, 3)
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e6, 0.3), 0.01, 1000.0)
    tip = mesh.node_set("right")
    load = ph.EdgeMoment(plate, tip, total_moment=(0.0, -0.6, 0.0))
    assert load.length == pytest.approx(0.3)
    np.testing.assert_allclose(load.moments.sum(axis=0), [0.0, -0.6, 0.0], atol=1e-15)
    # Interior edge nodes carry two half-edges, the corners one: 0.1, 0.2, 0.2, 0.1 of the total 0.6.
    order = np.argsort(mesh.nodes[load.nodes, 1])
    np.testing.assert_allclose(-load.moments[order, 1], [0.1, 0.2, 0.2, 0.1], atol=1e-15)
    with pytest.raises(ValueError, match="exactly one"):
        ph.EdgeMoment(plate, tip)
    with pytest.raises(ValueError, match="no boundary edge"):
        ph.EdgeMoment(plate, [0, 5], moment_per_length=(0.0, 1.0, 0.0))


def test_end_moment_bends_a_strip_into_a_half_circle():
    # Pure bending: radius EI/M (analytic); at M = pi EI/L the tip is at x = 0, z = 2L/pi.
    L, b, t, E = 1.0, 0.1, 0.01, 1.2e6
    EI = E * b * t**3 / 12
    mesh = ph.rectangle_mesh(L, b, 16, 1, pattern="crossed")
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(E, 0.0), t, 1000.0)
    tip = mesh.node_set("right")
    moment = ph.NodalMoment(plate, tip, (0.0, -np.pi * EI / L / 2, 0.0), follower=True)
    sol = ph.solve_static(ph.Scene([plate], [moment], [ph.Clamp(plate, mesh.node_set("left"))]), load_steps=4)
    p = sol.positions(plate, tip).mean(axis=0)
    # 16 cells: the discretisation error is ~2e-3 L at the half circle (validation case moment-load; the
    # model's own shortening, 3e-4 at the full circle, is a quarter of that here).
    assert abs(p[0]) < 2e-3 and abs(p[2] - 2 * L / np.pi) < 2e-3
