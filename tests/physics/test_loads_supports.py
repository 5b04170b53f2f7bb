"""Unit tests of applied loads (physics.effects.loads) and supports (physics.boundary).

References: the consistent (cubic Hermite) edge load of a uniform line load, Int N^T q ds, with
end values q l/2 on positions and +/- q l^2/12 on the edge-wise slopes; the same integral by a dense
Gauss-Legendre rule coded here; total force and first moments of gravity (rho h A g, rho h g A x_c);
Euler-Bernoulli tip deflection P L^3 / (3 E I) of a cantilever (nu = 0 makes the plate a beam).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from physics import (
    POSITION,
    SLOPE_X,
    SLOPE_Y,
    Clamp,
    EvaluationContext,
    Fix,
    Gravity,
    LineLoad,
    NodalForce,
    Pin,
    Plate,
    Prescribe,
    SaintVenantKirchhoff,
    Scene,
    Support,
    SurfaceLoad,
    mesh_from_arrays,
    rectangle_mesh,
    solve_static,
)
from physics.boundary import COORDINATE_NAMES
from physics.elements.ancf_triangle import shape_values

RHO, H = 800.0, 0.02  # density [kg/m^3], thickness [m]


def plate_on(mesh):
    return Plate(mesh, SaintVenantKirchhoff(1.0e6, 0.3), H, RHO)


def irregular_mesh():
    """A quadrilateral with slanted edges, split at an interior node (no edge along an axis but one)."""
    nodes = np.array([[0.0, 0.0], [1.5, 0.0], [1.8, 1.1], [0.3, 0.9], [0.9, 0.5]])
    triangles = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return mesh_from_arrays(nodes, triangles, {"slanted": [1, 2], "bottom": [0, 1], "top_left": [2, 3, 0]})


def nodal(force_vector, n_nodes):
    """(n_nodes, 3 slots, 3 components) view of a generalised force."""
    return np.asarray(force_vector).reshape(n_nodes, 3, 3)


def dense_edge_integral(mesh, edges, q_line, n_gauss=12):
    """Int_edges N^T q ds by an n_gauss-point Gauss-Legendre rule per edge (exact: the traces are cubic)."""
    s, w = np.polynomial.legendre.leggauss(n_gauss)
    s, w = 0.5 * (s + 1.0), 0.5 * w
    out = np.zeros((mesh.n_nodes, 3, 3))
    for u, v in edges:
        tri = next(t for t in mesh.triangles if u in t and v in t)
        iu, iv = int(np.flatnonzero(tri == u)[0]), int(np.flatnonzero(tri == v)[0])
        L = np.zeros((n_gauss, 3))
        L[:, iu], L[:, iv] = 1.0 - s, s
        N = shape_values(mesh.nodes[tri][None], L).N[0]  # (n_gauss, 9)
        length = np.linalg.norm(mesh.nodes[v] - mesh.nodes[u])
        weights = length * (w @ N)  # (9,) Int N_a ds
        for i, node in enumerate(tri):
            for slot in range(3):
                out[node, slot] += weights[3 * i + slot] * np.asarray(q_line)
    return out


# ---------------------------------------------------------------------------------------------
# Line loads
# ---------------------------------------------------------------------------------------------


def test_line_load_on_a_single_edge_along_x_is_the_hermite_consistent_load():
    l = 1.7
    mesh = rectangle_mesh(l, 0.6, 1, 1, pattern="right")
    plate = plate_on(mesh)
    q_line = np.array([0.3, -1.1, 2.5])  # [N/m]
    load = LineLoad(plate, mesh.node_set("bottom"), force_per_length=q_line)
    assert load.length == pytest.approx(l, rel=1e-15)
    f = nodal(load.generalised_force(), mesh.n_nodes)
    a, b = 0, 1  # bottom-left, bottom-right
    # Cubic Hermite: Int H ds = l/2 at each end; Int of the slope functions = +l^2/12 (start)
    # and -l^2/12 (end) along the edge direction (x), 0 across it (y). 1e-14: round-off.
    tol = dict(rtol=0, atol=1e-14)
    np.testing.assert_allclose(f[a, 0], q_line * l / 2, **tol)
    np.testing.assert_allclose(f[b, 0], q_line * l / 2, **tol)
    np.testing.assert_allclose(f[a, 1], q_line * l**2 / 12, **tol)
    np.testing.assert_allclose(f[b, 1], -q_line * l**2 / 12, **tol)
    np.testing.assert_allclose(f[[a, b], 2], 0.0, **tol)
    others = [n for n in range(mesh.n_nodes) if n not in (a, b)]
    np.testing.assert_allclose(f[others], 0.0, **tol)


def test_line_load_equals_dense_quadrature_on_slanted_edges():
    mesh = irregular_mesh()
    plate = plate_on(mesh)
    q_line = np.array([1.0, 2.0, -0.5])
    for set_name in ("slanted", "top_left", "bottom"):
        nodes = mesh.node_set(set_name)
        load = LineLoad(plate, nodes, force_per_length=q_line)
        in_set = np.isin(mesh.boundary_edges(), nodes).all(axis=1)
        edges = mesh.boundary_edges()[in_set]
        reference = dense_edge_integral(mesh, edges, q_line)
        # Reference exact (cubic traces, 12-point rule). 1e-14 relative to the largest entry.
        f = nodal(load.generalised_force(), mesh.n_nodes)
        np.testing.assert_allclose(f, reference, rtol=0, atol=1e-14 * np.abs(reference).max())
        # Closed form per edge: positions q l/2, slopes q (x_b - x_a) l/12 and q (y_b - y_a) l/12
        # at node a of edge (a, b) (Hermite along the edge, r_s = t_x r_x + t_y r_y).
        expected = np.zeros_like(f)
        for u, v in edges:
            d = mesh.nodes[v] - mesh.nodes[u]
            length = np.linalg.norm(d)
            for a, sign in ((u, 1.0), (v, -1.0)):
                expected[a, 0] += q_line * length / 2
                expected[a, 1] += sign * q_line * d[0] * length / 12
                expected[a, 2] += sign * q_line * d[1] * length / 12
        np.testing.assert_allclose(f, expected, rtol=0, atol=1e-14 * np.abs(expected).max())


def test_line_load_total_force_and_moments_on_a_polyline_edge():
    # Edge y = 0 of a 3x1 mesh of length l: 3 segments. Virtual work of the generalised force on the
    # coordinates of an exactly represented field phi(x) equals Int q phi ds: phi = 1 (total force),
    # phi = x (first moment, x-slopes 1), phi = x^2 (second moment, x-slopes 2x; cubic Hermite
    # integrates x^2 exactly). References: q l, q l^2/2, q l^3/3.
    l = 2.4
    mesh = rectangle_mesh(l, 0.5, 3, 1, pattern="right")
    plate = plate_on(mesh)
    qz = 1.7
    load = LineLoad(plate, mesh.node_set("bottom"), force_per_length=(0.0, 0.0, qz))
    f = nodal(load.generalised_force(), mesh.n_nodes)[:, :, 2]  # z components, (n, 3 slots)
    x = mesh.nodes[:, 0]
    for phi, phi_x, exact in ((np.ones_like(x), 0 * x, qz * l), (x, np.ones_like(x), qz * l**2 / 2), (x**2, 2 * x, qz * l**3 / 3)):
        work = float(f[:, 0] @ phi + f[:, 1] @ phi_x)
        assert work == pytest.approx(exact, rel=1e-14)
    # Interior slope contributions cancel: only the two end nodes carry x-slope loads, +/- q h^2/12
    # with the end segment length h = l/3.
    bottom = mesh.node_set("bottom")
    np.testing.assert_allclose(f[bottom, 1], [qz * (l / 3) ** 2 / 12, 0, 0, -qz * (l / 3) ** 2 / 12], rtol=0, atol=1e-14)


def test_line_load_total_force_is_the_sum_of_position_components():
    mesh = irregular_mesh()
    plate = plate_on(mesh)
    total = np.array([3.0, -4.0, 12.0])
    load = LineLoad(plate, mesh.node_set("top_left"), total_force=total)
    f = nodal(load.generalised_force(), mesh.n_nodes)
    # Partition of unity: the position components sum to the total force (1e-13 relative).
    np.testing.assert_allclose(f[:, 0].sum(axis=0), total, rtol=1e-13)
    # Equivalent per-length load over the loaded length (two slanted edges 2-3 and 3-0).
    edges_length = np.linalg.norm(mesh.nodes[3] - mesh.nodes[2]) + np.linalg.norm(mesh.nodes[0] - mesh.nodes[3])
    assert load.length == pytest.approx(edges_length, rel=1e-14)
    same = LineLoad(plate, mesh.node_set("top_left"), force_per_length=total / edges_length)
    np.testing.assert_allclose(load.generalised_force(), same.generalised_force(), rtol=0, atol=1e-13)


def test_line_load_argument_validation():
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")
    plate = plate_on(mesh)
    bottom = mesh.node_set("bottom")
    with pytest.raises(ValueError, match="exactly one"):
        LineLoad(plate, bottom)
    with pytest.raises(ValueError, match="exactly one"):
        LineLoad(plate, bottom, force_per_length=(0, 0, 1), total_force=(0, 0, 1))
    with pytest.raises(ValueError):
        LineLoad(plate, bottom, force_per_length=(0, 0, np.nan))
    with pytest.raises(ValueError):
        LineLoad(plate, bottom, force_per_length=(0, 1))


def test_line_load_without_boundary_edge_raises():
    mesh = rectangle_mesh(1.0, 0.5, 2, 2)  # 3x3 grid, node 4 is interior
    plate = plate_on(mesh)
    for nodes in ([4], [0], [0, 2], [1, 4, 7]):  # interior / single / non-adjacent / interior edges only
        with pytest.raises(ValueError, match="no boundary edge"):
            LineLoad(plate, nodes, force_per_length=(0.0, 0.0, 1.0))


# ---------------------------------------------------------------------------------------------
# Nodal forces, surface loads, gravity
# ---------------------------------------------------------------------------------------------


def test_nodal_force_acts_on_positions_only_and_scales_with_load_factor():
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")
    plate = plate_on(mesh)
    forces = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, 0.0]])
    load = NodalForce(plate, [1, 5], forces)
    f = nodal(load.generalised_force(), mesh.n_nodes)
    np.testing.assert_array_equal(f[[1, 5], 0], forces)
    assert np.count_nonzero(f) == np.count_nonzero(forces)
    scene = Scene([plate], [load])
    applied = np.zeros(scene.n_coordinates)
    assert load.evaluate(EvaluationContext(scene=scene, q=scene.reference, load_factor=0.25), applied, False) is None
    np.testing.assert_array_equal(applied, 0.25 * load.generalised_force())
    with pytest.raises(ValueError):
        NodalForce(plate, [1, 5], np.ones((3, 3)))


def test_gravity_total_force_and_moment():
    mesh = irregular_mesh()
    plate = plate_on(mesh)
    g = np.array([0.0, 0.0, -9.81])
    gravity = Gravity(plate, g)
    scene = Scene([plate], [gravity])
    f = np.zeros(scene.n_coordinates)
    gravity.evaluate(EvaluationContext(scene=scene, q=scene.reference), f, False)
    fn = nodal(f, mesh.n_nodes)
    # Reference: m g with m = rho h A (1e-13 relative: round-off).
    np.testing.assert_allclose(fn[:, 0].sum(axis=0), plate.mass * g, rtol=1e-13, atol=1e-13 * plate.mass * 9.81)
    assert plate.mass == pytest.approx(RHO * H * mesh.total_area, rel=1e-14)
    # Moment: virtual work on the field phi = x (positions x_i, x-slopes 1) is rho h g_z Int x dA
    # = m g_z x_c, with the centroid x_c = sum_e A_e x_e / A from the triangle centroids.
    tri_centroids = mesh.nodes[mesh.triangles].mean(axis=1)
    x_c = float(mesh.areas() @ tri_centroids[:, 0]) / mesh.total_area
    work = float(fn[:, 0, 2] @ mesh.nodes[:, 0] + fn[:, 1, 2].sum())
    assert work == pytest.approx(plate.mass * g[2] * x_c, rel=1e-13)


def test_surface_load_total_force():
    mesh = irregular_mesh()
    plate = plate_on(mesh)
    p = np.array([0.5, 0.0, 20.0])  # [N/m^2]
    load = SurfaceLoad(plate, p)
    f = nodal(load.generalised_force(), mesh.n_nodes)
    np.testing.assert_allclose(f[:, 0].sum(axis=0), p * mesh.total_area, rtol=1e-13)


def test_loads_on_a_missing_node_raise_index_error_naming_it():
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")  # 6 nodes
    plate = plate_on(mesh)
    for bad in (6, 17, -1):
        with pytest.raises(IndexError, match=rf"node {bad}\b"):
            NodalForce(plate, [0, bad], (0.0, 0.0, 1.0))
        with pytest.raises(IndexError, match=rf"node {bad}\b"):
            LineLoad(plate, [0, 1, bad], force_per_length=(0.0, 0.0, 1.0))


# ---------------------------------------------------------------------------------------------
# Supports
# ---------------------------------------------------------------------------------------------


def test_supports_on_a_missing_node_raise_index_error_naming_it():
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")
    plate = plate_on(mesh)
    for bad in (6, 40, -2):
        for make in (
            lambda n: Clamp(plate, [0, n]),
            lambda n: Pin(plate, [n]),
            lambda n: Fix(plate, [n], ["z"]),
            lambda n: Prescribe(plate, [n], ["x"], 1.0),
            lambda n: Support(plate, [n], POSITION),
        ):
            with pytest.raises(IndexError, match=rf"node {bad}\b"):
                make(bad)


def test_support_component_names_and_groups():
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")
    plate = plate_on(mesh)
    assert COORDINATE_NAMES == ("x", "y", "z", "x_x", "y_x", "z_x", "x_y", "y_y", "z_y")
    assert POSITION == (0, 1, 2) and SLOPE_X == (3, 4, 5) and SLOPE_Y == (6, 7, 8)
    by_name = Fix(plate, [2, 4], ["x", "z_x", "y_y"])
    by_index = Fix(plate, [2, 4], [0, 5, 7])
    np.testing.assert_array_equal(by_name.components, [0, 5, 7])
    # Local coordinate = 9 node + component.
    np.testing.assert_array_equal(by_name.local_coordinates, [18, 23, 25, 36, 41, 43])
    np.testing.assert_array_equal(by_index.local_coordinates, by_name.local_coordinates)
    np.testing.assert_array_equal(Clamp(plate, [1]).local_coordinates, 9 + np.arange(9))
    np.testing.assert_array_equal(Pin(plate, [1]).local_coordinates, 9 + np.arange(3))
    # Fix holds reference values, Prescribe its own (broadcast over nodes).
    scene = Scene([plate], [], [Fix(plate, [5], ["x", "x_x"]), Prescribe(plate, [0, 3], ["z", "y_y"], [0.2, 1.1])])
    targets = dict(zip(scene.prescribed.tolist(), scene.static_targets().tolist()))
    assert targets == {45: mesh.nodes[5, 0], 48: 1.0, 2: 0.2, 7: 1.1, 29: 0.2, 34: 1.1}


@pytest.mark.parametrize("components", [["w"], ["X"], [9], [-1], [2.5], [], ["x", 0], [3, 3]])
def test_support_rejects_bad_components(components):
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")
    plate = plate_on(mesh)
    with pytest.raises(ValueError):
        Fix(plate, [0], components)


def test_support_unknown_name_lists_known_names():
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")
    plate = plate_on(mesh)
    with pytest.raises(ValueError) as info:
        Fix(plate, [0], ["theta"])
    message = str(info.value)
    assert "theta" in message and "known names" in message
    listed = set(re.findall(r"[a-z_]+", message.split("known names", 1)[1]))
    assert set(COORDINATE_NAMES) <= listed


def test_support_rejects_empty_nodes_and_bad_values():
    mesh = rectangle_mesh(1.0, 0.5, 2, 1, pattern="right")
    plate = plate_on(mesh)
    with pytest.raises(ValueError, match="empty"):
        Clamp(plate, [])
    with pytest.raises(ValueError, match="broadcast"):
        Prescribe(plate, [0, 1], ["x", "y"], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="finite"):
        Prescribe(plate, [0], ["x"], np.nan)


# ---------------------------------------------------------------------------------------------
# Linear cantilever against beam theory
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("load_kind", ["nodal", "line"])
def test_cantilever_small_load_tip_deflection(load_kind):
    # L = 10 m, b = 1 m, t = 0.1 m, E = 1.2e6 Pa, nu = 0 on a 16x1 mesh; EI = 100 N m^2.
    # P = 1e-3 N: deflection L/3000, geometric nonlinearity ~(w/L)^2 ~ 1e-7, negligible.
    # Reference: Euler-Bernoulli P L^3 / (3 E I); tolerance 1 % (observed error 0.04 %).
    L, b, t, E = 10.0, 1.0, 0.1, 1.2e6
    EI = E * b * t**3 / 12.0
    P = 1.0e-3
    mesh = rectangle_mesh(L, b, 16, 1, pattern="right")
    plate = Plate(mesh, SaintVenantKirchhoff(E, 0.0), t, 1000.0)
    tip = mesh.node_set("right")
    if load_kind == "nodal":
        load = NodalForce(plate, tip, (0.0, 0.0, P / len(tip)))
    else:
        load = LineLoad(plate, tip, total_force=(0.0, 0.0, P))
    scene = Scene([plate], [load], [Clamp(plate, mesh.node_set("left"))])
    solution = solve_static(scene, load_steps=1)
    w = solution.positions(plate, tip)[:, 2].mean()
    assert w == pytest.approx(P * L**3 / (3.0 * EI), rel=0.01)
    # The support reactions balance the load (residual tolerance, 1e-9 relative; bound 1e-6).
    node, comp = scene.prescribed // 9, scene.prescribed % 9
    assert solution.final.reactions[comp == 2].sum() == pytest.approx(-P, rel=1e-6)
