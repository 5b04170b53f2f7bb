"""Tests of physics.mesh: structure, geometry, node sets and validation of triangle meshes."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest

from physics.mesh import (
    Mesh,
    annular_sector_mesh,
    mesh_from_arrays,
    rectangle_mesh,
    sector_radial_line,
    slit_annulus_mesh,
)

DIAGONAL_PATTERNS = ("right", "left", "alternating")
RECTANGLE_PATTERNS = DIAGONAL_PATTERNS + ("crossed",)


def signed_areas(mesh: Mesh) -> np.ndarray:
    """Signed triangle areas [m^2] computed independently of the module (shoelace per triangle)."""
    x = mesh.nodes[mesh.triangles, 0]
    y = mesh.nodes[mesh.triangles, 1]
    return 0.5 * (
        x[:, 0] * (y[:, 1] - y[:, 2])
        + x[:, 1] * (y[:, 2] - y[:, 0])
        + x[:, 2] * (y[:, 0] - y[:, 1])
    )


def boundary_shoelace_area(mesh: Mesh) -> float:
    """Area [m^2] enclosed by the oriented boundary edges (outer loop CCW, holes CW)."""
    p = mesh.nodes[mesh.boundary_edges()]
    return 0.5 * float(np.sum(p[:, 0, 0] * p[:, 1, 1] - p[:, 1, 0] * p[:, 0, 1]))


def directed_edges(mesh: Mesh) -> set[tuple[int, int]]:
    t = mesh.triangles
    return {
        (int(a), int(b))
        for tri in t
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0]))
    }


def polygon_area(points: np.ndarray) -> float:
    """Shoelace area [m^2] of a closed polygon given as (k, 2) vertices in order."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def unit_square() -> tuple[np.ndarray, np.ndarray]:
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    triangles = np.array([[0, 1, 2], [0, 2, 3]])
    return nodes, triangles


# --------------------------------------------------------------------------------------------
# Rectangle
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("pattern", RECTANGLE_PATTERNS)
@pytest.mark.parametrize("nx, ny", [(1, 1), (3, 2), (5, 7)])
def test_rectangle_counts(pattern, nx, ny):
    mesh = rectangle_mesh(2.0, 1.0, nx, ny, pattern=pattern)
    grid = (nx + 1) * (ny + 1)
    if pattern == "crossed":
        assert mesh.n_nodes == grid + nx * ny
        assert mesh.n_triangles == 4 * nx * ny
    else:
        assert mesh.n_nodes == grid
        assert mesh.n_triangles == 2 * nx * ny
    assert mesh.nodes.shape == (mesh.n_nodes, 2) and mesh.nodes.dtype == np.float64
    assert mesh.triangles.shape == (mesh.n_triangles, 3) and mesh.triangles.dtype == np.int64


@pytest.mark.parametrize("pattern", RECTANGLE_PATTERNS)
def test_rectangle_area_and_orientation(pattern):
    length, width = 0.37, 0.11
    mesh = rectangle_mesh(length, width, 6, 4, pattern=pattern, origin=(-2.0, 5.0))
    assert mesh.total_area == pytest.approx(length * width, rel=1e-13)
    assert np.all(signed_areas(mesh) > 0.0)
    np.testing.assert_allclose(mesh.areas(), signed_areas(mesh), rtol=1e-13)
    assert mesh.areas().shape == (mesh.n_triangles,) and mesh.areas().dtype == np.float64
    # Structured cells: every triangle of a pattern has the same area.
    cells = 2 if pattern != "crossed" else 4
    np.testing.assert_allclose(mesh.areas(), length * width / (6 * 4 * cells), rtol=1e-12)


def test_rectangle_node_numbering_x_fastest():
    length, width, nx, ny, origin = 3.0, 2.0, 3, 2, (1.0, -1.0)
    mesh = rectangle_mesh(length, width, nx, ny, origin=origin)
    for j in range(ny + 1):
        for i in range(nx + 1):
            node = i + (nx + 1) * j
            np.testing.assert_allclose(
                mesh.nodes[node],
                [origin[0] + length * i / nx, origin[1] + width * j / ny],
                atol=1e-15,
            )


def test_rectangle_crossed_centres_after_grid_nodes():
    nx, ny = 3, 2
    mesh = rectangle_mesh(3.0, 2.0, nx, ny, pattern="crossed")
    grid = (nx + 1) * (ny + 1)
    centres = mesh.nodes[grid:]
    expected = np.array([[i + 0.5, j + 0.5] for j in range(ny) for i in range(nx)])
    np.testing.assert_allclose(centres, expected, atol=1e-15)
    # Every centre is a vertex of exactly the four triangles of its cell.
    counts = np.bincount(mesh.triangles.ravel(), minlength=mesh.n_nodes)
    assert np.all(counts[grid:] == 4)


def test_rectangle_diagonal_directions():
    nx = 2
    c00, c10, c01, c11 = 0, 1, nx + 1, nx + 2
    right = directed_edges(rectangle_mesh(2.0, 1.0, nx, 1, pattern="right"))
    left = directed_edges(rectangle_mesh(2.0, 1.0, nx, 1, pattern="left"))
    assert (c00, c11) in right or (c11, c00) in right
    assert (c10, c01) not in right and (c01, c10) not in right
    assert (c10, c01) in left or (c01, c10) in left
    assert (c00, c11) not in left and (c11, c00) not in left


def test_rectangle_alternating_is_union_jack():
    nx, ny = 4, 4
    mesh = rectangle_mesh(1.0, 1.0, nx, ny, pattern="alternating")
    edges = {tuple(sorted(e)) for e in directed_edges(mesh)}
    degree = np.zeros(mesh.n_nodes, dtype=int)
    for a, b in edges:
        degree[a] += 1
        degree[b] += 1
    for j in range(1, ny):
        for i in range(1, nx):
            # Interior nodes alternate between the centres of the "jacks" (all 4 diagonals meet)
            # and the nodes between them (no diagonal).
            expected = 8 if (i + j) % 2 == 0 else 4
            assert degree[i + (nx + 1) * j] == expected
    # Cell (0, 0) is split along lower-left to upper-right, its neighbour the other way.
    assert (0, nx + 2) in edges and (2, nx + 2) in edges


@pytest.mark.parametrize("pattern", RECTANGLE_PATTERNS)
def test_rectangle_node_sets(pattern):
    length, width, ox, oy = 2.0, 0.5, 0.25, -0.75
    nx, ny = 4, 3
    mesh = rectangle_mesh(length, width, nx, ny, pattern=pattern, origin=(ox, oy))
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    eps = 1e-12
    expected = {
        "left": np.flatnonzero(np.abs(x - ox) < eps),
        "right": np.flatnonzero(np.abs(x - (ox + length)) < eps),
        "bottom": np.flatnonzero(np.abs(y - oy) < eps),
        "top": np.flatnonzero(np.abs(y - (oy + width)) < eps),
    }
    for name, indices in expected.items():
        np.testing.assert_array_equal(mesh.node_set(name), indices)
    assert len(mesh.node_set("left")) == ny + 1 and len(mesh.node_set("bottom")) == nx + 1
    boundary = np.unique(np.concatenate(list(expected.values())))
    np.testing.assert_array_equal(mesh.node_set("boundary"), boundary)
    # The boundary node set is exactly the set of nodes on boundary edges.
    np.testing.assert_array_equal(np.unique(mesh.boundary_edges()), boundary)
    corners = {
        "corner_lower_left": (ox, oy),
        "corner_lower_right": (ox + length, oy),
        "corner_upper_left": (ox, oy + width),
        "corner_upper_right": (ox + length, oy + width),
    }
    for name, point in corners.items():
        node = mesh.node_set(name)
        assert node.shape == (1,) and node.dtype == np.int64
        np.testing.assert_allclose(mesh.nodes[node[0]], point, atol=1e-15)


@pytest.mark.parametrize("pattern", RECTANGLE_PATTERNS)
def test_rectangle_boundary_edges(pattern):
    nx, ny = 5, 3
    mesh = rectangle_mesh(2.0, 1.0, nx, ny, pattern=pattern)
    edges = mesh.boundary_edges()
    assert edges.shape == (2 * (nx + ny), 2) and edges.dtype == np.int64
    # Oriented as in their triangle, hence counter-clockwise around the material.
    all_directed = directed_edges(mesh)
    assert all(tuple(e) in all_directed for e in edges.tolist())
    assert boundary_shoelace_area(mesh) == pytest.approx(2.0, rel=1e-13)


def test_rectangle_accepts_numpy_integers():
    mesh = rectangle_mesh(1, 1, np.int64(2), np.int32(3))
    assert mesh.n_triangles == 12


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"length": 0.0}, "length"),
        ({"length": -1.0}, "length"),
        ({"length": float("nan")}, "length"),
        ({"length": float("inf")}, "length"),
        ({"width": -0.5}, "width"),
        ({"width": float("nan")}, "width"),
        ({"width": "1"}, "width"),
        ({"nx": 0}, "nx"),
        ({"nx": 2.0}, "nx"),
        ({"nx": True}, "nx"),
        ({"ny": -3}, "ny"),
        ({"ny": 1.5}, "ny"),
        ({"pattern": "diagonal"}, "pattern"),
        ({"origin": (0.0, float("nan"))}, "origin"),
        ({"origin": (0.0, 1.0, 2.0)}, "origin"),
    ],
)
def test_rectangle_rejects_bad_input(kwargs, match):
    args = {"length": 1.0, "width": 1.0, "nx": 2, "ny": 2}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        rectangle_mesh(**args)


def test_rectangle_bad_value_is_named():
    with pytest.raises(ValueError, match=r"length.*-2\.5"):
        rectangle_mesh(-2.5, 1.0, 1, 1)


# --------------------------------------------------------------------------------------------
# Annular sector
# --------------------------------------------------------------------------------------------

R_IN, R_OUT, ANGLE = 0.05, 0.2, 2.0


def sector_polygon_area(inner, outer, angle, n_angular):
    """Area of the straight-sided polygon with vertices on the arcs: n/2 sin(angle/n)(R^2 - r^2)."""
    return 0.5 * n_angular * math.sin(angle / n_angular) * (outer**2 - inner**2)


@pytest.mark.parametrize("pattern", DIAGONAL_PATTERNS)
@pytest.mark.parametrize("n_radial, n_angular", [(1, 2), (3, 5), (4, 12)])
def test_sector_counts_and_orientation(pattern, n_radial, n_angular):
    mesh = annular_sector_mesh(R_IN, R_OUT, ANGLE, n_radial, n_angular, pattern=pattern)
    assert mesh.n_nodes == (n_radial + 1) * (n_angular + 1)
    assert mesh.n_triangles == 2 * n_radial * n_angular
    assert np.all(signed_areas(mesh) > 0.0)


def test_sector_default_pattern_is_alternating():
    default = annular_sector_mesh(R_IN, R_OUT, ANGLE, 3, 4)
    alternating = annular_sector_mesh(R_IN, R_OUT, ANGLE, 3, 4, pattern="alternating")
    np.testing.assert_array_equal(default.triangles, alternating.triangles)


def test_sector_node_numbering_radius_fastest():
    n_radial, n_angular = 3, 4
    mesh = annular_sector_mesh(R_IN, R_OUT, ANGLE, n_radial, n_angular)
    for j in range(n_angular + 1):
        for i in range(n_radial + 1):
            r = R_IN + (R_OUT - R_IN) * i / n_radial
            a = ANGLE * j / n_angular
            np.testing.assert_allclose(
                mesh.nodes[i + (n_radial + 1) * j], [r * math.cos(a), r * math.sin(a)], atol=1e-15
            )


@pytest.mark.parametrize("pattern", DIAGONAL_PATTERNS)
@pytest.mark.parametrize("angle", [0.3, 2.0, math.pi, 5.0, 2.0 * math.pi])
def test_sector_area_equals_polygon_area(pattern, angle):
    n_angular = 16
    mesh = annular_sector_mesh(R_IN, R_OUT, angle, 3, n_angular, pattern=pattern)
    expected = sector_polygon_area(R_IN, R_OUT, angle, n_angular)
    assert mesh.total_area == pytest.approx(expected, rel=1e-13)
    # The same polygon walked explicitly: outer arc out, end edge in, inner arc back, start edge.
    outer = mesh.nodes[mesh.node_set("outer_arc")]
    inner = mesh.nodes[mesh.node_set("inner_arc")][::-1]
    start = mesh.nodes[mesh.node_set("start_edge")][1:-1]
    end = mesh.nodes[mesh.node_set("end_edge")][::-1][1:-1]
    loop = np.vstack([outer, end, inner, start])
    assert polygon_area(loop) == pytest.approx(mesh.total_area, rel=1e-13)
    assert boundary_shoelace_area(mesh) == pytest.approx(mesh.total_area, rel=1e-13)


def test_sector_area_converges_second_order():
    exact = 0.5 * ANGLE * (R_OUT**2 - R_IN**2)
    ns = np.array([4, 8, 16, 32, 64])
    errors = np.array(
        [exact - annular_sector_mesh(R_IN, R_OUT, ANGLE, 2, int(n)).total_area for n in ns]
    )
    # Chords always cut inside the arcs.
    assert np.all(errors > 0.0)
    rates = np.log2(errors[:-1] / errors[1:])
    np.testing.assert_allclose(rates, 2.0, atol=0.02)
    # 1 - sin(h)/h = h^2/6 - h^4/120 + O(h^6) with h = angle/n: the O(1/n^2) constant, corrected.
    h = ANGLE / ns
    np.testing.assert_allclose(
        errors * ns**2, exact * ANGLE**2 / 6.0 * (1.0 - h**2 / 20.0), rtol=1e-4
    )


def test_sector_node_sets():
    n_radial, n_angular = 3, 5
    mesh = annular_sector_mesh(R_IN, R_OUT, ANGLE, n_radial, n_angular)
    r = np.hypot(mesh.nodes[:, 0], mesh.nodes[:, 1])
    a = np.arctan2(mesh.nodes[:, 1], mesh.nodes[:, 0])
    eps = 1e-12

    inner = mesh.node_set("inner_arc")
    np.testing.assert_array_equal(inner, np.flatnonzero(np.abs(r - R_IN) < eps))
    assert np.all(np.diff(a[inner]) > 0.0)
    np.testing.assert_array_equal(
        mesh.node_set("outer_arc"), np.flatnonzero(np.abs(r - R_OUT) < eps)
    )
    assert len(inner) == n_angular + 1

    start = mesh.node_set("start_edge")
    np.testing.assert_array_equal(start, np.flatnonzero(np.abs(a) < eps))
    end = mesh.node_set("end_edge")
    np.testing.assert_array_equal(end, np.flatnonzero(np.abs(a - ANGLE) < eps))
    for line in (start, end):
        assert len(line) == n_radial + 1
        assert np.all(np.diff(r[line]) > 0.0)
        np.testing.assert_allclose(r[line], np.linspace(R_IN, R_OUT, n_radial + 1), rtol=1e-14)

    for j in range(n_angular + 1):
        line = mesh.node_set(f"radial_line_{j}")
        np.testing.assert_array_equal(line, np.flatnonzero(np.abs(a - ANGLE * j / n_angular) < eps))
        assert np.all(np.diff(r[line]) > 0.0)
    assert f"radial_line_{n_angular + 1}" not in mesh.node_sets
    np.testing.assert_array_equal(mesh.node_set("radial_line_0"), start)
    np.testing.assert_array_equal(mesh.node_set(f"radial_line_{n_angular}"), end)

    boundary = np.unique(np.concatenate([inner, mesh.node_set("outer_arc"), start, end]))
    np.testing.assert_array_equal(mesh.node_set("boundary"), boundary)
    np.testing.assert_array_equal(np.unique(mesh.boundary_edges()), boundary)
    assert len(mesh.boundary_edges()) == 2 * (n_radial + n_angular)


def test_sector_radial_line_lookup():
    n_radial, n_angular = 4, 6
    mesh = annular_sector_mesh(R_IN, R_OUT, ANGLE, n_radial, n_angular)
    for j in range(n_angular + 1):
        line = sector_radial_line(mesh, ANGLE * j / n_angular)
        np.testing.assert_array_equal(line, mesh.node_set(f"radial_line_{j}"))
        radii = np.hypot(*mesh.nodes[line].T)
        assert np.all(np.diff(radii) > 0.0)
    np.testing.assert_array_equal(
        sector_radial_line(mesh, ANGLE / 3 + 1e-11), mesh.node_set("radial_line_2")
    )
    with pytest.raises(ValueError, match=r"grid lines lie at \[0\.0, 0\.333"):
        sector_radial_line(mesh, 0.5)
    with pytest.raises(ValueError, match="grid lines lie at"):
        sector_radial_line(mesh, ANGLE / 3 + 1e-6)
    with pytest.raises(ValueError, match="radial_line"):
        sector_radial_line(rectangle_mesh(1.0, 1.0, 1, 1, pattern="right"), 0.0)


def test_full_angle_sector_is_a_slit_ring():
    n_radial, n_angular = 2, 6
    mesh = annular_sector_mesh(R_IN, R_OUT, 2.0 * math.pi, n_radial, n_angular)
    start, end = mesh.node_set("start_edge"), mesh.node_set("end_edge")
    assert not set(start.tolist()) & set(end.tolist())
    np.testing.assert_array_equal(mesh.nodes[start], mesh.nodes[end])
    np.testing.assert_array_equal(sector_radial_line(mesh, 2.0 * math.pi), end)
    np.testing.assert_array_equal(sector_radial_line(mesh, 0.0), start)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"inner_radius": 0.0}, "inner_radius"),
        ({"inner_radius": -0.1}, "inner_radius"),
        ({"inner_radius": float("nan")}, "inner_radius"),
        ({"outer_radius": float("nan")}, "outer_radius"),
        ({"outer_radius": -1.0}, "outer_radius"),
        ({"inner_radius": 0.2, "outer_radius": 0.2}, "inner_radius.*outer_radius"),
        ({"inner_radius": 0.3, "outer_radius": 0.2}, "inner_radius.*outer_radius"),
        ({"angle": 0.0}, "angle"),
        ({"angle": -1.0}, "angle"),
        ({"angle": float("nan")}, "angle"),
        ({"angle": float("inf")}, "angle"),
        ({"angle": 7.0}, "slit_annulus_mesh"),
        ({"n_radial": 0}, "n_radial"),
        ({"n_radial": 2.0}, "n_radial"),
        ({"n_angular": 0}, "n_angular"),
        ({"n_angular": 3.5}, "n_angular"),
        ({"angle": math.pi, "n_angular": 1}, "n_angular"),
        ({"angle": 5.0, "n_angular": 1}, "n_angular"),
        ({"pattern": "crossed"}, "pattern"),
        ({"pattern": "other"}, "pattern"),
    ],
)
def test_sector_rejects_bad_input(kwargs, match):
    args = {
        "inner_radius": R_IN,
        "outer_radius": R_OUT,
        "angle": ANGLE,
        "n_radial": 2,
        "n_angular": 4,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        annular_sector_mesh(**args)


def test_sector_half_turn_with_one_cell_per_quarter_is_valid():
    mesh = annular_sector_mesh(R_IN, R_OUT, math.pi, 1, 2)
    assert np.all(signed_areas(mesh) > 0.0)


# --------------------------------------------------------------------------------------------
# Slit annulus
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n_radial, n_angular", [(1, 3), (2, 8), (5, 31)])
def test_slit_annulus_counts_and_area(n_radial, n_angular):
    mesh = slit_annulus_mesh(R_IN, R_OUT, n_radial, n_angular)
    assert mesh.n_nodes == (n_radial + 1) * (n_angular + 1)
    assert mesh.n_triangles == 2 * n_radial * n_angular
    assert np.all(signed_areas(mesh) > 0.0)
    expected = sector_polygon_area(R_IN, R_OUT, 2.0 * math.pi, n_angular)
    assert mesh.total_area == pytest.approx(expected, rel=1e-13)
    assert boundary_shoelace_area(mesh) == pytest.approx(expected, rel=1e-13)


def test_slit_annulus_area_converges_to_ring():
    exact = math.pi * (R_OUT**2 - R_IN**2)
    coarse = exact - slit_annulus_mesh(R_IN, R_OUT, 2, 32).total_area
    fine = exact - slit_annulus_mesh(R_IN, R_OUT, 2, 64).total_area
    assert math.log2(coarse / fine) == pytest.approx(2.0, abs=0.01)


def test_slit_faces_are_distinct_but_coincident():
    n_radial, n_angular = 3, 12
    mesh = slit_annulus_mesh(R_IN, R_OUT, n_radial, n_angular)
    start, end = mesh.node_set("slit_start"), mesh.node_set("slit_end")
    assert len(start) == len(end) == n_radial + 1
    assert not set(start.tolist()) & set(end.tolist())
    # Bitwise the same place, ordered inner to outer, on the positive x axis.
    np.testing.assert_array_equal(mesh.nodes[start], mesh.nodes[end])
    np.testing.assert_allclose(
        mesh.nodes[start, 0], np.linspace(R_IN, R_OUT, n_radial + 1), rtol=1e-14
    )
    np.testing.assert_array_equal(mesh.nodes[start, 1], 0.0)
    # No triangle joins the two faces: the ring is genuinely cut.
    start_set, end_set = set(start.tolist()), set(end.tolist())
    for tri in mesh.triangles.tolist():
        assert not (start_set & set(tri) and end_set & set(tri))
    # Both faces are boundary: 2 arcs of n_angular edges plus 2 faces of n_radial edges.
    edges = mesh.boundary_edges()
    assert len(edges) == 2 * n_angular + 2 * n_radial
    boundary = np.unique(
        np.concatenate(
            [mesh.node_set(n) for n in ("inner_arc", "outer_arc", "slit_start", "slit_end")]
        )
    )
    np.testing.assert_array_equal(mesh.node_set("boundary"), boundary)
    np.testing.assert_array_equal(np.unique(edges), boundary)
    # A point on the slit finds both faces.
    np.testing.assert_array_equal(mesh.nodes_near([R_IN, 0.0]), [start[0], end[0]])


def test_slit_annulus_arcs_and_radial_lines():
    n_radial, n_angular = 2, 8
    mesh = slit_annulus_mesh(R_IN, R_OUT, n_radial, n_angular)
    r = np.hypot(mesh.nodes[:, 0], mesh.nodes[:, 1])
    np.testing.assert_allclose(r[mesh.node_set("inner_arc")], R_IN, rtol=1e-14)
    np.testing.assert_allclose(r[mesh.node_set("outer_arc")], R_OUT, rtol=1e-14)
    assert len(mesh.node_set("inner_arc")) == n_angular + 1
    np.testing.assert_array_equal(mesh.node_set("radial_line_0"), mesh.node_set("slit_start"))
    np.testing.assert_array_equal(
        mesh.node_set(f"radial_line_{n_angular}"), mesh.node_set("slit_end")
    )
    quarter = sector_radial_line(mesh, math.pi / 2)
    np.testing.assert_allclose(mesh.nodes[quarter, 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(
        mesh.nodes[quarter, 1], np.linspace(R_IN, R_OUT, n_radial + 1), rtol=1e-14
    )


def test_duplicate_allowance_is_private_to_the_slit():
    mesh = slit_annulus_mesh(R_IN, R_OUT, 2, 6)
    # The same arrays, rebuilt through the public path, trip the duplicate check.
    with pytest.raises(ValueError, match=r"nodes 0 and 18 coincide"):
        mesh_from_arrays(mesh.nodes, mesh.triangles)
    # Deriving a mesh keeps the allowance.
    tagged = mesh.with_node_set("ray", mesh.node_set("radial_line_3"))
    np.testing.assert_array_equal(tagged.node_set("ray"), mesh.node_set("radial_line_3"))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"inner_radius": 0.0}, "inner_radius"),
        ({"outer_radius": float("nan")}, "outer_radius"),
        ({"inner_radius": 0.3, "outer_radius": 0.1}, "inner_radius.*outer_radius"),
        ({"n_radial": 0}, "n_radial"),
        ({"n_angular": 2}, "n_angular"),
        ({"n_angular": 8.0}, "n_angular"),
    ],
)
def test_slit_annulus_rejects_bad_input(kwargs, match):
    args = {"inner_radius": R_IN, "outer_radius": R_OUT, "n_radial": 2, "n_angular": 8}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        slit_annulus_mesh(**args)


# --------------------------------------------------------------------------------------------
# mesh_from_arrays validation
# --------------------------------------------------------------------------------------------


def test_from_arrays_accepts_lists_and_copies():
    nodes, triangles = unit_square()
    mesh = mesh_from_arrays(nodes.tolist(), triangles.tolist(), {"diagonal": [2, 0, 2]})
    assert mesh.nodes.dtype == np.float64 and mesh.triangles.dtype == np.int64
    np.testing.assert_array_equal(mesh.node_set("diagonal"), [0, 2])
    assert mesh.node_set("diagonal").dtype == np.int64
    mine = nodes.copy()
    mesh = mesh_from_arrays(mine, triangles)
    mine[0] = 9.0
    np.testing.assert_array_equal(mesh.nodes[0], [0.0, 0.0])


def test_from_arrays_accepts_integer_coordinates_and_empty_sets():
    mesh = mesh_from_arrays([[0, 0], [2, 0], [0, 2]], [[0, 1, 2]], {"none": []})
    assert mesh.total_area == 2.0
    assert mesh.node_set("none").shape == (0,)


@pytest.mark.parametrize(
    "nodes, match",
    [
        (np.zeros((4, 3)), r"nodes.*shape"),
        (np.zeros(8), r"nodes.*shape"),
        (np.zeros((0, 2)), r"nodes.*shape"),
        (np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, 1.0], [0.0, 1.0]]), r"node 2\b.*non-finite"),
        (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, np.inf]]), r"node 3\b.*non-finite"),
        (np.full((4, 2), "a"), "nodes must be real"),
        (np.zeros((4, 2), dtype=complex), "nodes must be real"),
        (np.zeros((4, 2), dtype=bool), "nodes must be real"),
    ],
)
def test_from_arrays_rejects_bad_nodes(nodes, match):
    with pytest.raises(ValueError, match=match):
        mesh_from_arrays(nodes, unit_square()[1])


@pytest.mark.parametrize(
    "triangles, match",
    [
        (np.array([[0.0, 1.0, 2.0], [0.0, 2.0, 3.0]]), "integer"),
        (np.array([[True, False, True]]), "integer"),
        (np.array([[0, 1], [2, 3]]), r"triangles.*shape"),
        (np.array([0, 1, 2]), r"triangles.*shape"),
        (np.zeros((0, 3), dtype=int), r"triangles.*shape"),
        (np.array([[0, 1, 2], [0, 2, 7]]), r"triangle 1\b.*node 7\b.*out of range"),
        (np.array([[0, 1, 2], [-1, 2, 3]]), r"triangle 1\b.*node -1\b"),
        (np.array([[0, 1, 2], [0, 2, 2]]), r"triangle 1\b.*repeats"),
        (np.array([[0, 1, 2], [0, 3, 2]]), r"triangle 1\b.*clockwise"),
    ],
)
def test_from_arrays_rejects_bad_triangles(triangles, match):
    with pytest.raises(ValueError, match=match):
        mesh_from_arrays(unit_square()[0], triangles)


def test_clockwise_triangle_is_not_reordered():
    nodes, _ = unit_square()
    with pytest.raises(ValueError, match=r"triangle 0 is clockwise"):
        mesh_from_arrays(nodes, [[0, 2, 1], [0, 3, 2]])
    with pytest.raises(ValueError, match=r"triangle 1 is clockwise.*2 clockwise"):
        mesh_from_arrays(nodes, [[0, 1, 2], [0, 3, 2], [0, 2, 1]])


def test_degenerate_triangle_is_named():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    # Triangle 1 is the collinear (0, 1, 3).
    with pytest.raises(ValueError, match=r"triangle 1 is degenerate"):
        mesh_from_arrays(nodes, [[0, 1, 2], [0, 1, 3], [1, 3, 2]])


def test_degenerate_threshold_is_relative_to_mesh_size():
    nodes, triangles = unit_square()
    tiny = mesh_from_arrays(nodes * 1e-6, triangles)
    assert tiny.total_area == pytest.approx(1e-12, rel=1e-12)
    # A sliver of area 1e-13 in a mesh of diagonal ~2 is below 1e-12 L^2.
    sliver = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 2e-13], [0.5, 1.0]])
    with pytest.raises(ValueError, match=r"triangle 0 is degenerate"):
        mesh_from_arrays(sliver, [[0, 1, 2], [0, 2, 3], [2, 1, 3]])
    thin = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1e-9], [0.5, 1.0]])
    assert mesh_from_arrays(thin, [[0, 1, 2], [0, 2, 3], [2, 1, 3]]).n_triangles == 3


def test_duplicate_nodes_are_named():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]])
    triangles = [[0, 1, 2], [0, 4, 2], [0, 2, 3]]
    with pytest.raises(ValueError, match=r"nodes 1 and 4 coincide"):
        mesh_from_arrays(nodes, [[0, 1, 2], [0, 2, 3], [4, 2, 3]])
    near = nodes.copy()
    near[4] += [1e-13, -1e-13]
    with pytest.raises(ValueError, match=r"nodes 1 and 4 coincide"):
        mesh_from_arrays(near, triangles)


def test_duplicate_check_far_from_origin():
    nodes, triangles = unit_square()
    shifted = np.vstack([nodes, nodes[1]]) + [1e7, -3e6]
    with pytest.raises(ValueError, match=r"nodes 1 and 4 coincide"):
        mesh_from_arrays(shifted, [[0, 1, 2], [0, 2, 3], [4, 2, 3]])


def test_nearby_but_distinct_nodes_are_accepted():
    # Node 4 sits 1.4e-6 from node 0: far above the 1e-12 x diagonal duplicate tolerance.
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1e-6, 1e-6]])
    mesh = mesh_from_arrays(nodes, [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    assert mesh.total_area == pytest.approx(1.0, rel=1e-12)


def test_allowed_duplicates_accepts_only_the_listed_pair():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    triangles = [[0, 1, 2], [0, 2, 3], [4, 2, 5]]
    with pytest.raises(ValueError, match=r"nodes 3 and 5 coincide"):
        mesh_from_arrays(nodes, triangles, _allowed_duplicates=[(4, 1)])
    mesh = mesh_from_arrays(nodes, triangles, _allowed_duplicates=[(1, 4), (5, 3)])
    assert mesh.n_nodes == 6


def test_unused_node_is_named():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [5.0, 5.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"node 3 is not used"):
        mesh_from_arrays(nodes, [[0, 1, 2], [0, 2, 4]])


@pytest.mark.parametrize(
    "node_sets, match",
    [
        ({"clamp": [0, 4]}, r"'clamp'.*index 4\b.*out of range"),
        ({"clamp": [-1]}, r"'clamp'.*index -1\b"),
        ({"clamp": [0.0, 1.0]}, r"'clamp'.*integer"),
        ({"clamp": [[0, 1]]}, r"'clamp'.*1-D"),
        ({3: [0]}, "names must be non-empty strings"),
        ({"": [0]}, "names must be non-empty strings"),
    ],
)
def test_from_arrays_rejects_bad_node_sets(node_sets, match):
    nodes, triangles = unit_square()
    with pytest.raises(ValueError, match=match):
        mesh_from_arrays(nodes, triangles, node_sets)


# --------------------------------------------------------------------------------------------
# Mesh methods and immutability
# --------------------------------------------------------------------------------------------


def test_mesh_is_immutable():
    mesh = rectangle_mesh(1.0, 1.0, 2, 2)
    with pytest.raises(ValueError):
        mesh.nodes[0, 0] = 5.0
    with pytest.raises(ValueError):
        mesh.triangles[0, 0] = 1
    with pytest.raises(ValueError):
        mesh.node_set("left")[0] = 1
    with pytest.raises(TypeError):
        mesh.node_sets["new"] = np.array([0])
    with pytest.raises(AttributeError):
        mesh.nodes = np.zeros((9, 2))
    with pytest.raises(AttributeError):
        mesh.extra = 1
    assert not mesh.nodes.flags.writeable and not mesh.triangles.flags.writeable


def test_node_set_unknown_name_lists_known_names():
    mesh = annular_sector_mesh(R_IN, R_OUT, ANGLE, 1, 3)
    with pytest.raises(KeyError, match=r"'clamped'.*inner_arc.*outer_arc.*radial_line_\{0\.\.3\}"):
        mesh.node_set("clamped")


def test_repr_summarises():
    text = repr(annular_sector_mesh(R_IN, R_OUT, ANGLE, 1, 30))
    assert "n_nodes=62" in text and "radial_line_{0..30}" in text and "radial_line_17" not in text


def test_select_by_predicate():
    mesh = rectangle_mesh(2.0, 1.0, 4, 2)
    picked = mesh.select(lambda x, y: (x <= 0.5 + 1e-12) & (y > 0.25))
    expected = [i for i, (x, y) in enumerate(mesh.nodes) if x <= 0.5 + 1e-12 and y > 0.25]
    np.testing.assert_array_equal(picked, expected)
    assert picked.dtype == np.int64
    assert mesh.select(lambda x, y: x > 10.0).shape == (0,)
    np.testing.assert_array_equal(mesh.select(lambda x, y: x == 0.0), mesh.node_set("left"))


@pytest.mark.parametrize(
    "predicate, match",
    [
        (lambda x, y: True, "shape"),
        (lambda x, y: x[:3] > 0.0, "shape"),
        (lambda x, y: np.stack([x > 0, y > 0]), "shape"),
        (lambda x, y: x, "bool"),
        (lambda x, y: (x > 0).astype(int), "bool"),
    ],
)
def test_select_rejects_bad_predicates(predicate, match):
    with pytest.raises(ValueError, match=match):
        rectangle_mesh(1.0, 1.0, 2, 2).select(predicate)


def test_nodes_near():
    mesh = rectangle_mesh(2.0, 1.0, 4, 2)
    np.testing.assert_array_equal(mesh.nodes_near([0.5, 0.5]), [6])
    np.testing.assert_array_equal(mesh.nodes_near([[2.0, 1.0], [0.0, 0.0], [0.0, 0.0]]), [0, 14])
    np.testing.assert_array_equal(mesh.nodes_near([0.5 + 1e-10, 0.5]), [6])
    np.testing.assert_array_equal(mesh.nodes_near([0.55, 0.5], tol=0.06), [6])
    # Grid spacing 0.5 in x and y: tol 0.6 reaches the four neighbours, not the diagonal ones.
    np.testing.assert_array_equal(mesh.nodes_near([0.5, 0.5], tol=0.6), [1, 5, 6, 7, 11])
    with pytest.raises(ValueError, match=r"point 1 at \[0\.25, 0\.5\]"):
        mesh.nodes_near([[0.0, 0.0], [0.25, 0.5]])
    with pytest.raises(ValueError, match=r"point 0\b"):
        mesh.nodes_near([0.5 + 1e-6, 0.5])
    with pytest.raises(ValueError, match="shape"):
        mesh.nodes_near([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="point 0"):
        mesh.nodes_near([np.nan, 0.0])
    with pytest.raises(ValueError, match="tol"):
        mesh.nodes_near([0.0, 0.0], tol=-1.0)


def test_with_node_set():
    mesh = rectangle_mesh(1.0, 1.0, 2, 2)
    tagged = mesh.with_node_set("middle", [7, 4, 4, 1])
    np.testing.assert_array_equal(tagged.node_set("middle"), [1, 4, 7])
    assert "middle" not in mesh.node_sets
    assert set(tagged.node_sets) == set(mesh.node_sets) | {"middle"}
    np.testing.assert_array_equal(tagged.nodes, mesh.nodes)
    np.testing.assert_array_equal(tagged.triangles, mesh.triangles)
    assert not tagged.node_set("middle").flags.writeable
    with pytest.raises(ValueError, match=r"'middle'.*index 9\b"):
        mesh.with_node_set("middle", [0, 9])
    with pytest.raises(ValueError, match=r"'left'.*already exists"):
        mesh.with_node_set("left", [0])


def test_boundary_edges_of_one_triangle():
    mesh = mesh_from_arrays([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [[0, 1, 2]])
    np.testing.assert_array_equal(mesh.boundary_edges(), [[0, 1], [1, 2], [2, 0]])
    assert mesh.total_area == 0.5


def test_mesh_constructor_validates_too():
    nodes, _ = unit_square()
    with pytest.raises(ValueError, match="triangle 0 is clockwise"):
        Mesh(nodes, [[0, 2, 1], [0, 3, 2]])


@pytest.mark.parametrize(
    "build",
    [
        lambda: rectangle_mesh(1.0, 1.0, 140, 140, pattern="crossed"),
        lambda: rectangle_mesh(1.0, 1.0, 20000, 1, pattern="alternating"),
        lambda: annular_sector_mesh(R_IN, R_OUT, ANGLE, 20, 1000),
        lambda: slit_annulus_mesh(R_IN, R_OUT, 20, 1000),
    ],
)
def test_large_meshes_build_and_validate(build):
    # Build time is reported by the benchmark, not asserted here (shared machines are noisy).
    mesh = build()
    assert mesh.n_nodes >= 20000
    assert np.all(mesh.areas() > 0.0)


def test_pickle_and_deepcopy_round_trip():
    mesh = slit_annulus_mesh(R_IN, R_OUT, 2, 6).with_node_set("ray", [3, 4])
    for clone in (pickle.loads(pickle.dumps(mesh)), copy.deepcopy(mesh)):
        np.testing.assert_array_equal(clone.nodes, mesh.nodes)
        np.testing.assert_array_equal(clone.triangles, mesh.triangles)
        assert set(clone.node_sets) == set(mesh.node_sets)
        for name in mesh.node_sets:
            np.testing.assert_array_equal(clone.node_set(name), mesh.node_set(name))
            assert not clone.node_set(name).flags.writeable
        assert not clone.nodes.flags.writeable and not clone.triangles.flags.writeable
        # The slit allowance survives: deriving again still works.
        assert clone.with_node_set("more", [0]).n_nodes == mesh.n_nodes


def test_default_pattern_warns_for_a_strip_one_cell_across():
    import warnings

    from physics.mesh import MeshBiasWarning

    with pytest.warns(MeshBiasWarning, match="one cell across"):
        rectangle_mesh(1.0, 0.1, 8, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rectangle_mesh(1.0, 0.1, 8, 2)  # two cells across: no warning
        rectangle_mesh(1.0, 0.1, 8, 1, pattern="right")  # an explicit choice: no warning
        rectangle_mesh(1.0, 0.1, 8, 1, pattern="crossed")


def test_crossed_strip_bends_without_drift_and_right_diagonals_drift():
    # Pure bending of a strip one cell across (validation case moment-load's scene, 24 cells):
    # the mirror-symmetric crossed pattern stays in its plane to round-off; one diagonal
    # direction drifts sideways by several % of the length (measured 3.9 %; docs/physics.md).
    from physics.validation.cases.plate import _end_moment_strip

    for pattern, low, high in (("crossed", 0.0, 1e-10), ("right", 1e-2, 1e-1)):
        _, tips, y_ref = _end_moment_strip(24, True, pattern)
        drift = np.abs(tips[:, :, 1].mean(axis=1) - y_ref.mean()).max()
        assert low <= drift <= high, (pattern, drift)


def _radii(mesh, n_radial):
    """The radii of the first radial line (node i_r + 0), inner to outer."""
    return np.linalg.norm(mesh.nodes[: n_radial + 1], axis=1)


def test_sector_radial_grading_grows_cells_by_the_ratio():
    # Exact: cell widths of a geometric grading are w0 * g^k (tolerance: round-off, 1e-12 relative).
    mesh = annular_sector_mesh(R_IN, R_OUT, ANGLE, 4, 3, radial_grading=0.5)
    w = np.diff(_radii(mesh, 4))
    np.testing.assert_allclose(w[1:] / w[:-1], 0.5, rtol=1e-12)
    assert abs(w.sum() - (R_OUT - R_IN)) < 1e-12


def test_sector_radial_grading_applies_outside_the_break_only():
    r_b = R_IN + 0.5 * (R_OUT - R_IN)
    mesh = annular_sector_mesh(R_IN, R_OUT, ANGLE, 5, 3, radial_break=r_b, radial_grading=0.7, break_cells=2)
    r = _radii(mesh, 5)
    assert abs(r[2] - r_b) < 1e-12
    np.testing.assert_allclose(np.diff(r[:3]), (r_b - R_IN) / 2, rtol=1e-12)  # even inside the break
    w = np.diff(r[2:])
    np.testing.assert_allclose(w[1:] / w[:-1], 0.7, rtol=1e-12)


def test_sector_grading_one_and_proportional_break_cells_are_the_default_mesh():
    r_b = R_IN + 0.3 * (R_OUT - R_IN)
    a = annular_sector_mesh(R_IN, R_OUT, ANGLE, 5, 3, radial_break=r_b)
    b = annular_sector_mesh(R_IN, R_OUT, ANGLE, 5, 3, radial_break=r_b, radial_grading=1.0, break_cells=None)
    np.testing.assert_array_equal(a.nodes, b.nodes)


@pytest.mark.parametrize("kwargs, match", [
    ({"radial_grading": 0.0}, "radial_grading"),
    ({"radial_grading": float("nan")}, "radial_grading"),
    ({"radial_grading": True}, "radial_grading"),
    ({"break_cells": 0}, "break_cells"),
    ({"break_cells": 5}, "break_cells"),
    ({"break_cells": 2.0}, "break_cells"),
])
def test_sector_bad_grading_or_break_cells_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        annular_sector_mesh(R_IN, R_OUT, ANGLE, 5, 3, radial_break=R_IN + 0.5 * (R_OUT - R_IN), **kwargs)
