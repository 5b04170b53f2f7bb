"""Prescribed slopes turn along great circles, PrescribeRotation along its rotation.

Reference: a strip clamped at one end whose other end's slopes are turned by theta (position
free) is in pure bending: a circular arc of angle theta (tip at L sin(theta)/theta,
L (1 - cos(theta))/theta); theta = 2 pi closes the circle (tip back at the root). Tolerances:
the 16-cell discretisation error of pure bending (validation case moment-load: 8e-3 L at 16 cells for the full circle).
"""

import numpy as np
import pytest

import physics as ph
from physics.boundary import MAX_STEP_ANGLE, rotation_matrix


def _strip(nx=16):
    mesh = ph.rectangle_mesh(1.0, 0.1, nx, 1, pattern="crossed")
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1.2e6, 0.0), 0.01, 1000.0)
    return mesh, plate, mesh.node_set("right")


@pytest.mark.parametrize("turns", [0.5, 1.0])
def test_rotation_prescribed_in_one_load_step_follows_the_turn(turns):
    mesh, plate, tip = _strip()
    theta = 2 * np.pi * turns
    turn = ph.PrescribeRotation(plate, tip, (0.0, -theta, 0.0))
    sol = ph.solve_static(ph.Scene([plate], [], [ph.Clamp(plate, mesh.node_set("left")), turn]), load_steps=1)
    # The solver split the one requested step so that no slope turned by more than MAX_STEP_ANGLE.
    assert sol.substeps >= int(np.ceil(theta / MAX_STEP_ANGLE))
    p = sol.positions(plate, tip).mean(axis=0)
    exact = np.array([np.sin(theta), 0.05, 1 - np.cos(theta)]) / np.array([theta, 1.0, theta])
    assert np.abs(p - exact).max() < 1e-2
    # The held slopes are the turned reference slopes, exactly.
    q = sol.body_coordinates(plate).reshape(-1, 3, 3)
    np.testing.assert_allclose(q[tip, 1], np.tile(rotation_matrix([0.0, -theta, 0.0])[:, 0], (2, 1)), atol=1e-12)


def test_full_turn_given_as_values_is_no_turn_but_as_a_rotation_closes_the_circle():
    # Values cannot tell a full turn from none: the slope target equals the start, nothing moves.
    mesh, plate, tip = _strip()
    as_values = ph.Prescribe(plate, tip, ph.SLOPE_X, (1.0, 0.0, 0.0))
    sol = ph.solve_static(ph.Scene([plate], [], [ph.Clamp(plate, mesh.node_set("left")), as_values]), load_steps=2)
    assert np.abs(sol.positions(plate, tip) - np.column_stack([mesh.nodes[tip], np.zeros(2)])).max() < 1e-12
    turn = ph.PrescribeRotation(plate, tip, (0.0, -2 * np.pi, 0.0))
    sol = ph.solve_static(ph.Scene([plate], [], [ph.Clamp(plate, mesh.node_set("left")), turn]), load_steps=2)
    assert np.linalg.norm(sol.positions(plate, tip).mean(axis=0)[[0, 2]]) < 1e-2


def test_whole_slope_values_move_along_the_great_circle():
    mesh, plate, tip = _strip(4)
    target = np.array([0.0, 0.0, 2.0])  # a quarter turn about -Y, doubled in length
    support = ph.Prescribe(plate, tip, ph.SLOPE_X, target)
    scene = ph.Scene([plate], [], [ph.Clamp(plate, mesh.node_set("left")), support])
    start = scene.reference[scene.prescribed]
    mid = scene.static_prescribed(0.5, start, scene.static_targets())
    pos = np.searchsorted(scene.prescribed, scene.offset(plate) + support.local_coordinates)
    rx = mid[pos].reshape(2, 3)
    # Half way: half the angle (45 degrees), half the change of length (1.5), not the chord.
    np.testing.assert_allclose(rx, np.tile(1.5 * np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5)]), (2, 1)), atol=1e-14)
    # Positions and partly held slopes stay linear.
    partial = ph.Prescribe(plate, tip, ["z", "z_x"], [0.1, 0.5])
    scene = ph.Scene([plate], [], [ph.Clamp(plate, mesh.node_set("left")), partial])
    start = scene.reference[scene.prescribed]
    np.testing.assert_allclose(scene.static_prescribed(0.5, start, scene.static_targets()), 0.5 * (start + scene.static_targets()), atol=1e-15)


def test_opposite_slope_target_raises_instead_of_passing_through_zero():
    mesh, plate, tip = _strip(4)
    flip = ph.Prescribe(plate, tip, ph.SLOPE_X, (-1.0, 0.0, 0.0))
    scene = ph.Scene([plate], [], [ph.Clamp(plate, mesh.node_set("left")), flip])
    with pytest.raises(ValueError, match="PrescribeRotation"):
        ph.solve_static(scene, load_steps=2)


def test_rotation_about_a_centre_holds_positions_on_the_arc():
    mesh, plate, tip = _strip(4)
    turn = ph.PrescribeRotation(plate, tip, (0.0, 0.0, np.pi / 2), centre=(1.0, 0.0, 0.0))
    scene = ph.Scene([plate], [], [ph.Clamp(plate, mesh.node_set("left")), turn])
    start = scene.reference[scene.prescribed]
    pos = np.searchsorted(scene.prescribed, scene.offset(plate) + turn.local_coordinates)
    half = scene.static_prescribed(0.5, start, scene.static_targets())[pos].reshape(2, 3, 3)
    # Node (1, 0.1) turned by 45 degrees about (1, 0): on the circle of radius 0.1, not the chord.
    top = half[np.argmax(mesh.nodes[tip, 1])]
    np.testing.assert_allclose(top[0], [1.0 - 0.1 * np.sqrt(0.5), 0.1 * np.sqrt(0.5), 0.0], atol=1e-15)
    np.testing.assert_allclose(top[1], [np.sqrt(0.5), np.sqrt(0.5), 0.0], atol=1e-15)
    with pytest.raises(ValueError, match="rotation"):
        ph.PrescribeRotation(plate, tip, (0.0, 1.0))
