"""Flat triangle meshes in material coordinates for the ANCF thin-plate model.

A mesh is the reference (undeformed, stress-free) configuration of a plate: node positions
(x, y) [m] in the material plane, counter-clockwise triangles over them, and named node sets
that effects and bodies use to attach loads, ties, springs and rays ("left", "inner_arc",
"radial_line_3", ...). Meshes are immutable and validated on construction, so every consumer
can rely on: finite coordinates, in-range indices, counter-clockwise non-degenerate triangles,
no coincident nodes (except the explicit faces of a slit) and no unused nodes.

Constructors:
    mesh_from_arrays      arbitrary nodes and triangles (every other constructor goes through it)
    rectangle_mesh        structured rectangle, four diagonal patterns
    annular_sector_mesh   the fin: polar grid over an annular sector
    slit_annulus_mesh     a full ring cut along one radius (two coincident but distinct faces)
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np

__all__ = [
    "Mesh",
    "MeshBiasWarning",
    "annular_sector_mesh",
    "mesh_from_arrays",
    "rectangle_mesh",
    "sector_radial_line",
    "slit_annulus_mesh",
]

class MeshBiasWarning(UserWarning):
    """A mesh whose diagonal pattern biases the solution (a strip one cell across, one diagonal direction)."""


# Relative tolerances, scaled by the bounding-box diagonal L of the mesh: a triangle with
# |area| <= DEGENERATE_REL * L^2 is degenerate, two nodes closer than DUPLICATE_REL * L coincide.
DEGENERATE_REL = 1e-12
DUPLICATE_REL = 1e-12

RECTANGLE_PATTERNS = ("right", "left", "alternating", "crossed")
SECTOR_PATTERNS = ("right", "left", "alternating")

# Direction onto which nodes are projected to find close pairs by sorting. Any direction works
# for correctness (nodes within tol project within tol); an irrational angle keeps structured
# grids from lining up along it, which keeps the candidate windows short.
_PROJECTION_ANGLE = (math.sqrt(5.0) - 1.0) / 2.0
_PROJECTION = np.array([math.cos(_PROJECTION_ANGLE), math.sin(_PROJECTION_ANGLE)])


def _readonly(array: np.ndarray) -> np.ndarray:
    """A read-only copy of `array` (callers cannot mutate the mesh through it)."""
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out


def _close_pairs(
    queries: np.ndarray, points: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """All pairs (query q, point p) with |queries[q] - points[p]| <= tol.

    Args:
        queries: (k, 2) float64 positions [m].
        points: (n, 2) float64 positions [m].
        tol: distance [m], >= 0.

    Returns:
        (q, p): two (n_pairs,) int64 arrays, sorted by q then by position along the projection.
    """
    proj_points = points @ _PROJECTION
    proj_queries = queries @ _PROJECTION
    order = np.argsort(proj_points, kind="stable")
    sorted_proj = proj_points[order]
    # Widen the window by the rounding error of the projections, so that pairs exactly at
    # the tolerance (in particular exact duplicates far from the origin) are never missed.
    scale = max(np.max(np.abs(proj_points), initial=0.0), np.max(np.abs(proj_queries), initial=0.0))
    window = tol + 8.0 * np.finfo(np.float64).eps * scale
    lo = np.searchsorted(sorted_proj, proj_queries - window, side="left")
    hi = np.searchsorted(sorted_proj, proj_queries + window, side="right")
    counts = hi - lo
    total = int(counts.sum())
    q = np.repeat(np.arange(len(queries), dtype=np.int64), counts)
    starts = np.cumsum(counts) - counts
    offsets = np.arange(total, dtype=np.int64) - np.repeat(starts, counts)
    p = order[np.repeat(lo, counts) + offsets].astype(np.int64)
    d = queries[q] - points[p]
    close = np.einsum("ij,ij->i", d, d) <= tol * tol
    return q[close], p[close]


def _signed_areas(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(m,) signed areas [m^2] of the triangles, positive for counter-clockwise ones."""
    p0 = nodes[triangles[:, 0]]
    e1 = nodes[triangles[:, 1]] - p0
    e2 = nodes[triangles[:, 2]] - p0
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def _validate_nodes(nodes) -> np.ndarray:
    array = np.asarray(nodes)
    if array.dtype == np.bool_ or not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ):
        raise ValueError(f"nodes must be real numbers, got dtype {array.dtype}")
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] == 0:
        raise ValueError(f"nodes must have shape (n_nodes, 2) with n_nodes >= 1, got {array.shape}")
    array = array.astype(np.float64)
    finite = np.isfinite(array).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        raise ValueError(f"node {bad} has non-finite coordinates {array[bad].tolist()}")
    return array


def _validate_triangles(triangles, n_nodes: int) -> np.ndarray:
    array = np.asarray(triangles)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] == 0:
        raise ValueError(
            f"triangles must have shape (n_triangles, 3) with n_triangles >= 1, got {array.shape}"
        )
    if array.dtype == np.bool_ or not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"triangles must be integer node indices, got dtype {array.dtype}")
    array = array.astype(np.int64)
    out_of_range = (array < 0) | (array >= n_nodes)
    if out_of_range.any():
        tri, corner = (int(k) for k in np.argwhere(out_of_range)[0])
        raise ValueError(
            f"triangle {tri} refers to node {int(array[tri, corner])}, "
            f"out of range for {n_nodes} nodes"
        )
    repeated = (
        (array[:, 0] == array[:, 1]) | (array[:, 1] == array[:, 2]) | (array[:, 2] == array[:, 0])
    )
    if repeated.any():
        tri = int(np.flatnonzero(repeated)[0])
        raise ValueError(f"triangle {tri} repeats a node: {array[tri].tolist()}")
    return array


def _validate_geometry(
    nodes: np.ndarray, triangles: np.ndarray, allowed_duplicates: frozenset[tuple[int, int]]
) -> None:
    """Raise ValueError on degenerate or clockwise triangles, coincident or unused nodes."""
    extent = nodes.max(axis=0) - nodes.min(axis=0)
    diagonal = float(np.hypot(extent[0], extent[1]))

    areas = _signed_areas(nodes, triangles)
    degenerate = np.abs(areas) <= DEGENERATE_REL * diagonal**2
    if degenerate.any():
        tri = int(np.flatnonzero(degenerate)[0])
        raise ValueError(
            f"triangle {tri} is degenerate (area {areas[tri]:.3e} m^2, "
            f"nodes {triangles[tri].tolist()}); "
            f"{int(degenerate.sum())} degenerate triangle(s) in total"
        )
    clockwise = areas < 0.0
    if clockwise.any():
        tri = int(np.flatnonzero(clockwise)[0])
        # Reordering silently would hide a sign error in the caller's connectivity.
        raise ValueError(
            f"triangle {tri} is clockwise (signed area {areas[tri]:.3e} m^2, nodes "
            f"{triangles[tri].tolist()}); {int(clockwise.sum())} clockwise triangle(s) in total, "
            "triangles must be counter-clockwise"
        )

    q, p = _close_pairs(nodes, nodes, DUPLICATE_REL * diagonal)
    first, second = np.minimum(q, p), np.maximum(q, p)
    distinct = first != second
    for a, b in zip(first[distinct].tolist(), second[distinct].tolist()):
        if (a, b) not in allowed_duplicates:
            raise ValueError(
                f"nodes {a} and {b} coincide (both at {nodes[a].tolist()}, "
                f"closer than {DUPLICATE_REL:g} x the bounding-box diagonal)"
            )

    used = np.bincount(triangles.ravel(), minlength=len(nodes)) > 0
    if not used.all():
        unused = np.flatnonzero(~used)
        raise ValueError(
            f"node {int(unused[0])} is not used by any triangle; "
            f"{len(unused)} unused node(s) in total"
        )


def _validate_node_set(name, indices, n_nodes: int) -> np.ndarray:
    if not isinstance(name, str) or not name:
        raise ValueError(f"node set names must be non-empty strings, got {name!r}")
    array = np.asarray(indices)
    if array.ndim > 1:
        raise ValueError(
            f"node set {name!r} must be a 1-D array of node indices, got shape {array.shape}"
        )
    array = array.reshape(-1)
    if array.size == 0:
        array = array.astype(np.int64)
    if array.dtype == np.bool_ or not np.issubdtype(array.dtype, np.integer):
        raise ValueError(
            f"node set {name!r} must hold integer node indices, got dtype {array.dtype}"
        )
    out_of_range = (array < 0) | (array >= n_nodes)
    if out_of_range.any():
        bad = int(array[np.flatnonzero(out_of_range)[0]])
        raise ValueError(f"node set {name!r} holds index {bad}, out of range for {n_nodes} nodes")
    return _readonly(np.unique(array.astype(np.int64)))


def _summarise_names(names) -> str:
    """Set names for messages, with numbered families folded: radial_line_{0..40} for 41 names."""
    families: dict[str, list[int]] = {}
    plain = []
    for name in names:
        stem, _, number = name.rpartition("_")
        if stem and number.isdigit():
            families.setdefault(stem, []).append(int(number))
        else:
            plain.append(name)
    parts = sorted(plain)
    for stem, numbers_ in sorted(families.items()):
        numbers_.sort()
        if len(numbers_) > 2 and numbers_ == list(range(numbers_[0], numbers_[-1] + 1)):
            parts.append(f"{stem}_{{{numbers_[0]}..{numbers_[-1]}}}")
        else:
            parts.extend(f"{stem}_{n}" for n in numbers_)
    return ", ".join(parts)


class Mesh:
    """Immutable flat triangle mesh in material coordinates (x, y) [m].

    Build meshes with `mesh_from_arrays` or the structured constructors, which validate them.

    Attributes:
        nodes: (n_nodes, 2) float64 material coordinates [m], read-only.
        triangles: (n_triangles, 3) int64 node indices, counter-clockwise, read-only.
        node_sets: read-only mapping name -> sorted unique (k,) int64 node indices (read-only).
    """

    __slots__ = ("_nodes", "_triangles", "_node_sets", "_allowed_duplicates")

    def __init__(self, nodes, triangles, node_sets=None, *, _allowed_duplicates=()):
        nodes = _validate_nodes(nodes)
        triangles = _validate_triangles(triangles, len(nodes))
        allowed = frozenset(
            (min(int(a), int(b)), max(int(a), int(b))) for a, b in _allowed_duplicates
        )
        _validate_geometry(nodes, triangles, allowed)
        if node_sets is not None and not isinstance(node_sets, Mapping):
            raise ValueError(
                f"node_sets must be a mapping name -> indices, got {type(node_sets).__name__}"
            )
        sets = {}
        for name, indices in (node_sets or {}).items():
            sets[name] = _validate_node_set(name, indices, len(nodes))
        self._init(_readonly(nodes), _readonly(triangles), sets, allowed)

    def _init(self, nodes, triangles, sets, allowed) -> None:
        object.__setattr__(self, "_nodes", nodes)
        object.__setattr__(self, "_triangles", triangles)
        object.__setattr__(self, "_node_sets", MappingProxyType(dict(sets)))
        object.__setattr__(self, "_allowed_duplicates", allowed)

    @classmethod
    def _trusted(cls, nodes, triangles, sets, allowed) -> Mesh:
        """A mesh from already validated read-only parts (skips the O(n log n) checks)."""
        mesh = object.__new__(cls)
        mesh._init(nodes, triangles, sets, allowed)
        return mesh

    def __reduce__(self):
        # The default slot-state protocol would go through the blocked __setattr__; meshes must
        # pickle for subprocess vector environments.
        sets = dict(self._node_sets)
        return (_restore_mesh, (self._nodes, self._triangles, sets, self._allowed_duplicates))

    def __setattr__(self, name, value):
        raise AttributeError(f"Mesh is immutable (cannot set {name!r}); build a new mesh instead")

    def __delattr__(self, name):
        raise AttributeError(f"Mesh is immutable (cannot delete {name!r})")

    def __repr__(self) -> str:
        return (
            f"Mesh(n_nodes={self.n_nodes}, n_triangles={self.n_triangles}, "
            f"node_sets=[{_summarise_names(self._node_sets)}])"
        )

    @property
    def nodes(self) -> np.ndarray:
        """(n_nodes, 2) float64 material coordinates [m], read-only."""
        return self._nodes

    @property
    def triangles(self) -> np.ndarray:
        """(n_triangles, 3) int64 node indices, counter-clockwise, read-only."""
        return self._triangles

    @property
    def node_sets(self) -> Mapping[str, np.ndarray]:
        """Read-only mapping name -> sorted unique int64 node indices."""
        return self._node_sets

    @property
    def n_nodes(self) -> int:
        return int(self._nodes.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self._triangles.shape[0])

    @property
    def total_area(self) -> float:
        """Sum of the triangle areas [m^2]."""
        return float(self.areas().sum())

    def node_set(self, name: str) -> np.ndarray:
        """The sorted (k,) int64 node indices of the set `name`; KeyError listing known names."""
        try:
            return self._node_sets[name]
        except KeyError:
            raise KeyError(
                f"unknown node set {name!r}; known node sets: {_summarise_names(self._node_sets)}"
            ) from None

    def select(self, predicate: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
        """Sorted (k,) int64 indices of the nodes where predicate(x, y) is True.

        Args:
            predicate: called once with x, y: (n_nodes,) float64 coordinate arrays [m]; must
                return an (n_nodes,) bool array.

        Raises:
            ValueError: the predicate returned a non-bool array or one of the wrong shape.
        """
        result = np.asarray(predicate(self._nodes[:, 0], self._nodes[:, 1]))
        if result.shape != (self.n_nodes,):
            raise ValueError(
                f"predicate must return an array of shape ({self.n_nodes},), "
                f"got shape {result.shape}"
            )
        if result.dtype != np.bool_:
            raise ValueError(f"predicate must return a bool array, got dtype {result.dtype}")
        return np.flatnonzero(result).astype(np.int64)

    def nodes_near(self, points, tol: float = 1e-9) -> np.ndarray:
        """Sorted unique int64 indices of all nodes within `tol` of any of the points.

        Both faces of a slit lie at the same place, so one point can yield several nodes.

        Args:
            points: (2,) or (k, 2) positions [m].
            tol: distance [m], >= 0.

        Raises:
            ValueError: some point has no node within tol (names the point), or bad input.
        """
        array = np.asarray(points, dtype=np.float64)
        if array.ndim == 1:
            array = array.reshape(1, -1)
        if array.ndim != 2 or array.shape[1] != 2:
            raise ValueError(f"points must have shape (2,) or (k, 2), got {np.shape(points)}")
        if not np.isfinite(array).all():
            bad = int(np.flatnonzero(~np.isfinite(array).all(axis=1))[0])
            raise ValueError(f"point {bad} has non-finite coordinates {array[bad].tolist()}")
        if not (math.isfinite(tol) and tol >= 0.0):
            raise ValueError(f"tol must be a finite non-negative distance, got {tol!r}")
        q, p = _close_pairs(array, self._nodes, float(tol))
        found = np.zeros(len(array), dtype=bool)
        found[q] = True
        if not found.all():
            bad = int(np.flatnonzero(~found)[0])
            raise ValueError(
                f"no node within tol={tol:g} m of point {bad} at {array[bad].tolist()}"
            )
        return np.unique(p)

    def with_node_set(self, name: str, indices) -> Mesh:
        """A new mesh equal to this one plus the node set `name` (which must be new).

        Args:
            name: the new set's name.
            indices: integer node indices (any order, repeats allowed; stored sorted unique).
        """
        if name in self._node_sets:
            raise ValueError(
                f"node set {name!r} already exists; "
                f"known node sets: {_summarise_names(self._node_sets)}"
            )
        sets = dict(self._node_sets)
        sets[name] = _validate_node_set(name, indices, self.n_nodes)
        return Mesh._trusted(self._nodes, self._triangles, sets, self._allowed_duplicates)

    def areas(self) -> np.ndarray:
        """(n_triangles,) float64 triangle areas [m^2], all positive."""
        return _signed_areas(self._nodes, self._triangles)

    def boundary_edges(self) -> np.ndarray:
        """(k, 2) int64 node pairs of the edges used by exactly one triangle.

        Each edge is oriented as in its triangle, so the boundary runs counter-clockwise around
        the material and clockwise around holes. Edges are listed by triangle, then local edge.
        """
        tri = self._triangles
        edges = np.stack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]], axis=1).reshape(-1, 2)
        key = np.minimum(edges[:, 0], edges[:, 1]) * self.n_nodes + np.maximum(
            edges[:, 0], edges[:, 1]
        )
        _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
        return edges[counts[inverse] == 1]

    def _edge_owners(self) -> dict:
        """{(a, b) with a < b: [(triangle, local vertex opposite the edge), ...]} in triangle order."""
        owners: dict = {}
        for e, t in enumerate(self._triangles.tolist()):
            for i in range(3):
                a, b = t[(i + 1) % 3], t[(i + 2) % 3]
                owners.setdefault((a, b) if a < b else (b, a), []).append((e, i))
        return owners

    def element_neighbours(self) -> np.ndarray:
        """(n_triangles, 3) int64: the triangle across the edge opposite each local vertex, -1 on
        the boundary (and where more than two triangles share an edge)."""
        nbr = np.full(self._triangles.shape, -1, dtype=np.int64)
        for pairs in self._edge_owners().values():
            if len(pairs) == 2:
                (e1, i1), (e2, i2) = pairs
                nbr[e1, i1], nbr[e2, i2] = e2, e1
        return nbr

    def edge_triangles(self, edges) -> np.ndarray:
        """(k,) int64: for each node pair of edges (k, 2), the first triangle that has it as an edge.

        Raises ValueError naming the first pair that is not an edge of the mesh.
        """
        owners = self._edge_owners()
        out = np.empty(len(edges), dtype=np.int64)
        for k, (a, b) in enumerate(np.asarray(edges, dtype=np.int64).tolist()):
            pairs = owners.get((a, b) if a < b else (b, a))
            if pairs is None:
                raise ValueError(f"edge ({a}, {b}) is not an edge of the mesh")
            out[k] = pairs[0][0]
        return out


def _restore_mesh(nodes, triangles, sets, allowed) -> Mesh:
    """Unpickling: unpickled arrays come back writeable, so freeze copies again."""
    frozen_sets = {name: _readonly(indices) for name, indices in sets.items()}
    return Mesh._trusted(_readonly(nodes), _readonly(triangles), frozen_sets, frozenset(allowed))


def mesh_from_arrays(
    nodes, triangles, node_sets: Mapping | None = None, *, _allowed_duplicates=()
) -> Mesh:
    """Validate and build a mesh.

    Args:
        nodes: (n_nodes, 2) finite material coordinates [m].
        triangles: (n_triangles, 3) integer node indices, counter-clockwise.
        node_sets: optional mapping name -> integer node indices.
        _allowed_duplicates: module-private: node pairs allowed to coincide (slit faces).

    Raises:
        ValueError: naming the offending node, triangle or node set.
    """
    return Mesh(nodes, triangles, node_sets, _allowed_duplicates=_allowed_duplicates)


def _check_positive(name: str, value) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def _check_divisions(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _check_pattern(pattern, allowed: tuple[str, ...]) -> str:
    if pattern not in allowed:
        raise ValueError(f"pattern must be one of {list(allowed)}, got {pattern!r}")
    return pattern


def _grid_triangles(n0: int, n1: int, pattern: str) -> np.ndarray:
    """Triangles over an (n0+1) x (n1+1) index grid, node = i + (n0+1) j, i fastest.

    Cells are numbered i fastest as well; each contributes its triangles consecutively:
    "right" splits along (i, j)-(i+1, j+1), "left" along (i+1, j)-(i, j+1), "alternating" uses
    "right" where i + j is even and "left" elsewhere. Counter-clockwise in (i, j).

    Returns:
        (2 n0 n1, 3) int64.
    """
    i, j = np.meshgrid(np.arange(n0, dtype=np.int64), np.arange(n1, dtype=np.int64), indexing="xy")
    i, j = i.ravel(), j.ravel()
    c00 = i + (n0 + 1) * j
    c10 = c00 + 1
    c01 = c00 + (n0 + 1)
    c11 = c01 + 1
    right = np.stack([np.stack([c00, c10, c11], 1), np.stack([c00, c11, c01], 1)], axis=1)
    left = np.stack([np.stack([c00, c10, c01], 1), np.stack([c10, c11, c01], 1)], axis=1)
    if pattern == "right":
        cells = right
    elif pattern == "left":
        cells = left
    else:
        cells = np.where(((i + j) % 2 == 0)[:, None, None], right, left)
    return cells.reshape(-1, 3)


def rectangle_mesh(length, width, nx, ny, pattern: str | None = None, origin=(0.0, 0.0)) -> Mesh:
    """Structured mesh of the rectangle [ox, ox+length] x [oy, oy+width] [m].

    Grid nodes (nx+1)(ny+1) are numbered x fastest: node = i + (nx+1) j at
    (ox + length i/nx, oy + width j/ny). Patterns: "right" (diagonal lower-left to upper-right),
    "left" (lower-right to upper-left), "alternating" (checkerboard of both, union-jack-like),
    each 2 nx ny triangles; "crossed" adds a node at each cell centre (numbered after the grid
    nodes, cell i + nx j) and gives 4 nx ny triangles. None: "right", with a MeshBiasWarning
    when the mesh is one cell across (see below).

    Which pattern for which problem (measured: docs/physics.md, "Mesh patterns"): "right" and
    "left" are not mirror symmetric, and a strip one cell across bends with a sideways drift and
    a twist (pure bending to a closed circle: 4 % and 3 % of the length at 24 cells, 0.7 % and
    0.5 % at 48); use them where several cells span the width or the load has no bending
    direction. "alternating" is symmetric on average (drift 5e-4 at 24 cells). "crossed" is
    mirror symmetric in both directions (drift and twist at round-off) at twice the elements
    and 1.5 times the nodes of one cell across: the choice for strips in bending.

    Node sets: "left", "right", "bottom", "top", "boundary" (grid boundary nodes) and the
    single-node "corner_lower_left", "corner_lower_right", "corner_upper_left",
    "corner_upper_right".
    """
    length = _check_positive("length", length)
    width = _check_positive("width", width)
    nx = _check_divisions("nx", nx)
    ny = _check_divisions("ny", ny)
    if pattern is None:
        if min(nx, ny) == 1:
            warnings.warn(
                f"rectangle_mesh({nx} x {ny}) is one cell across with the default 'right' diagonals: the "
                "pattern is not mirror symmetric, and such a strip drifts sideways and twists in bending; "
                "pass pattern='crossed' (symmetric) or pattern='right' explicitly",
                MeshBiasWarning,
                stacklevel=2,
            )
        pattern = "right"
    pattern = _check_pattern(pattern, RECTANGLE_PATTERNS)
    origin_array = np.asarray(origin, dtype=np.float64)
    if origin_array.shape != (2,) or not np.isfinite(origin_array).all():
        raise ValueError(f"origin must be two finite coordinates, got {origin!r}")
    ox, oy = float(origin_array[0]), float(origin_array[1])

    xs = ox + np.linspace(0.0, length, nx + 1)
    ys = oy + np.linspace(0.0, width, ny + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    nodes = np.column_stack([gx.ravel(), gy.ravel()])
    stride = nx + 1
    n_grid = stride * (ny + 1)

    if pattern == "crossed":
        cx, cy = np.meshgrid(0.5 * (xs[:-1] + xs[1:]), 0.5 * (ys[:-1] + ys[1:]), indexing="xy")
        nodes = np.vstack([nodes, np.column_stack([cx.ravel(), cy.ravel()])])
        i, j = np.meshgrid(
            np.arange(nx, dtype=np.int64), np.arange(ny, dtype=np.int64), indexing="xy"
        )
        c00 = (i + stride * j).ravel()
        c10, c01 = c00 + 1, c00 + stride
        c11 = c01 + 1
        centre = n_grid + np.arange(nx * ny, dtype=np.int64)
        triangles = np.stack(
            [
                np.stack([c00, c10, centre], 1),
                np.stack([c10, c11, centre], 1),
                np.stack([c11, c01, centre], 1),
                np.stack([c01, c00, centre], 1),
            ],
            axis=1,
        ).reshape(-1, 3)
    else:
        triangles = _grid_triangles(nx, ny, pattern)

    left = stride * np.arange(ny + 1)
    right = left + nx
    bottom = np.arange(stride)
    top = bottom + stride * ny
    node_sets = {
        "left": left,
        "right": right,
        "bottom": bottom,
        "top": top,
        "boundary": np.concatenate([left, right, bottom, top]),
        "corner_lower_left": [0],
        "corner_lower_right": [nx],
        "corner_upper_left": [stride * ny],
        "corner_upper_right": [stride * ny + nx],
    }
    return mesh_from_arrays(nodes, triangles, node_sets)


def _check_radii(inner_radius, outer_radius) -> tuple[float, float]:
    inner = _check_positive("inner_radius", inner_radius)
    outer = _check_positive("outer_radius", outer_radius)
    if inner >= outer:
        raise ValueError(f"inner_radius ({inner!r}) must be smaller than outer_radius ({outer!r})")
    return inner, outer


def _polar_mesh(
    inner: float,
    outer: float,
    angle: float,
    n_radial: int,
    n_angular: int,
    pattern: str,
    full: bool,
    radii: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], list[tuple[int, int]]]:
    """Nodes, triangles, the common node sets and the slit pairs of a polar grid.

    Node i_r + (n_radial+1) j_a sits at radius r_i (radii, default evenly spaced from inner to
    outer), angle a_j = angle j_a / n_angular [rad].
    With `full` (angle = 2 pi) the last radial line is a copy of the first, at bitwise the same
    coordinates, so that the slit faces coincide exactly rather than to within sin(2 pi) ~ 1e-16.
    """
    stride = n_radial + 1
    radii = np.linspace(inner, outer, stride) if radii is None else radii
    angles = angle * np.arange(n_angular + 1) / n_angular
    cos, sin = np.cos(angles), np.sin(angles)
    if full:
        cos[-1], sin[-1] = cos[0], sin[0]
    nodes = np.column_stack([np.outer(cos, radii).ravel(), np.outer(sin, radii).ravel()])
    # The map (r, a) -> (r cos a, r sin a) preserves orientation (Jacobian r > 0) and a
    # straight-sided cell spanning less than pi stays convex, so the index-grid triangles are CCW.
    triangles = _grid_triangles(n_radial, n_angular, pattern)

    line = np.arange(stride)
    inner_arc = stride * np.arange(n_angular + 1)
    outer_arc = inner_arc + n_radial
    start = line
    end = line + stride * n_angular
    sets = {
        "inner_arc": inner_arc,
        "outer_arc": outer_arc,
        "boundary": np.concatenate([inner_arc, outer_arc, start, end]),
    }
    for j in range(n_angular + 1):
        sets[f"radial_line_{j}"] = line + stride * j
    pairs = list(zip(start.tolist(), end.tolist())) if full else []
    return nodes, triangles, sets, pairs


def _check_angular_divisions(n_angular, angle: float) -> int:
    """n_angular as an int, rejecting counts that leave a cell spanning pi or more.

    A straight-sided cell spanning pi is flat and beyond pi it turns clockwise, which the
    triangle checks would report far from the cause.
    """
    n_angular = _check_divisions("n_angular", n_angular)
    minimum = math.floor(angle / math.pi) + 1
    if n_angular < minimum:
        raise ValueError(
            f"n_angular must be >= {minimum} for angle {angle!r} rad (each cell must span less "
            f"than pi), got {n_angular}"
        )
    return n_angular


def _graded(start: float, end: float, n: int, ratio: float) -> np.ndarray:
    """(n + 1,) radii from start to end whose successive cell widths grow by `ratio`."""
    widths = ratio ** np.arange(n, dtype=float)
    edges = start + (end - start) * np.concatenate([[0.0], np.cumsum(widths) / widths.sum()])
    edges[-1] = end
    return edges


def annular_sector_mesh(
    inner_radius, outer_radius, angle, n_radial, n_angular, pattern: str = "alternating", radial_break=None, radial_grading: float = 1.0, break_cells: int | None = None
) -> Mesh:
    """Structured mesh of the annular sector inner_radius <= r <= outer_radius, 0 <= a <= angle.

    Material point (r cos a, r sin a) [m]; n_radial divisions in r, n_angular in a [rad];
    radial_break: optional radius [m] strictly between the two at which a node line must lie
    (the fin's chuck end): the divisions are then shared between the two rings in proportion to
    their widths (at least one each) and spaced evenly within each; None spaces all evenly.
    break_cells: the radial divisions inside the break (1 .. n_radial - 1), instead of the
    proportional share.
    radial_grading: width ratio of each radial cell to the one inside it, in the ring outside the
    break (all rings without one): 1 spaces evenly, < 1 refines toward the outer edge (where the
    fin touches the ground) at the same node count.
    node = i_r + (n_radial+1) j_a, (n_radial+1)(n_angular+1) nodes, 2 n_radial n_angular
    straight-sided triangles (patterns as for `rectangle_mesh` in the (i_r, j_a) grid), so the
    mesh area is (n_angular/2) sin(angle/n_angular) (R^2 - r^2), short of the exact
    (angle/2)(R^2 - r^2) by O(1/n_angular^2).

    angle = 2 pi gives a ring whose start and end edges are distinct coincident nodes, like
    `slit_annulus_mesh`. Each angular cell must span less than pi.

    Node sets: "inner_arc", "outer_arc" (ordered by angle), "start_edge" (a = 0), "end_edge"
    (a = angle), "boundary", and "radial_line_{j}" for j = 0..n_angular (inner to outer).
    """
    inner, outer = _check_radii(inner_radius, outer_radius)
    if isinstance(angle, bool) or not isinstance(angle, numbers.Real) or not math.isfinite(angle):
        raise ValueError(f"angle must be a finite number in (0, 2*pi] rad, got {angle!r}")
    angle = float(angle)
    full = abs(angle - 2.0 * math.pi) <= 1e-12 * 2.0 * math.pi
    if full:
        angle = 2.0 * math.pi
    elif not 0.0 < angle < 2.0 * math.pi:
        raise ValueError(
            f"angle must be in (0, 2*pi] rad, got {angle!r}; "
            "for the full ring use slit_annulus_mesh"
        )
    n_radial = _check_divisions("n_radial", n_radial)
    n_angular = _check_angular_divisions(n_angular, angle)
    pattern = _check_pattern(pattern, SECTOR_PATTERNS)
    if isinstance(radial_grading, bool) or not isinstance(radial_grading, numbers.Real) or not 0.0 < radial_grading < math.inf:
        raise ValueError(f"radial_grading must be a finite number > 0, got {radial_grading!r}")
    radii = None
    r_b, n_in = inner, 0
    if radial_break is not None:
        r_b = float(radial_break)
        if not inner < r_b < outer:
            raise ValueError(f"radial_break must lie strictly between the radii {inner} and {outer}, got {radial_break!r}")
        if n_radial < 2:
            raise ValueError(f"a radial_break needs n_radial >= 2, got {n_radial}")
        if break_cells is None:
            n_in = min(max(int(round(n_radial * (r_b - inner) / (outer - inner))), 1), n_radial - 1)
        elif isinstance(break_cells, bool) or not isinstance(break_cells, numbers.Integral) or not 1 <= break_cells <= n_radial - 1:
            raise ValueError(f"break_cells must be an integer in [1, n_radial - 1 = {n_radial - 1}], got {break_cells!r}")
        else:
            n_in = int(break_cells)
        radii = np.concatenate([np.linspace(inner, r_b, n_in + 1), _graded(r_b, outer, n_radial - n_in, 1.0)[1:]])
    if radial_grading != 1.0:
        outer_ring = _graded(r_b, outer, n_radial - n_in, float(radial_grading))
        radii = outer_ring if radii is None else np.concatenate([radii[: n_in + 1], outer_ring[1:]])
    nodes, triangles, sets, pairs = _polar_mesh(
        inner, outer, angle, n_radial, n_angular, pattern, full, radii
    )
    sets["start_edge"] = sets["radial_line_0"]
    sets["end_edge"] = sets[f"radial_line_{n_angular}"]
    return mesh_from_arrays(nodes, triangles, sets, _allowed_duplicates=pairs)


def slit_annulus_mesh(inner_radius, outer_radius, n_radial, n_angular) -> Mesh:
    """Structured mesh of the full ring cut along the radius at angle 0.

    Same numbering as `annular_sector_mesh` with angle = 2 pi and the "alternating" pattern:
    (n_radial+1)(n_angular+1) nodes, 2 n_radial n_angular triangles, n_angular >= 3. The nodes
    at angle 0 ("slit_start") and at 2 pi ("slit_end") are distinct nodes at bitwise the same
    coordinates; no triangle joins them, so the faces can separate or be tied by an effect.

    Node sets: "inner_arc", "outer_arc", "slit_start", "slit_end" (each slit ordered inner to
    outer, same radii in the same order), "boundary" (arcs and both slit faces), and
    "radial_line_{j}" for j = 0..n_angular (radial_line_0 is slit_start, the last is slit_end).
    """
    inner, outer = _check_radii(inner_radius, outer_radius)
    n_radial = _check_divisions("n_radial", n_radial)
    n_angular = _check_angular_divisions(n_angular, 2.0 * math.pi)
    nodes, triangles, sets, pairs = _polar_mesh(
        inner, outer, 2.0 * math.pi, n_radial, n_angular, "alternating", True
    )
    sets["slit_start"] = sets["radial_line_0"]
    sets["slit_end"] = sets[f"radial_line_{n_angular}"]
    return mesh_from_arrays(nodes, triangles, sets, _allowed_duplicates=pairs)


def sector_radial_line(mesh: Mesh, angle_value, tol: float = 1e-9) -> np.ndarray:
    """Node indices on the radial grid line at polar angle `angle_value` [rad], inner to outer.

    Works on meshes with "radial_line_{j}" node sets (annular sectors, slit annuli). Angles are
    measured as in the constructor, from 0 to the sector angle (2 pi is the slit's end face).

    Raises:
        ValueError: no radial line within `tol` rad of angle_value (lists the existing angles),
            or the mesh has no radial lines.
    """
    lines = []
    j = 0
    while f"radial_line_{j}" in mesh.node_sets:
        lines.append(mesh.node_sets[f"radial_line_{j}"])
        j += 1
    if not lines:
        raise ValueError(
            f"mesh has no radial_line_* node sets (not an annular sector or slit annulus); "
            f"known node sets: {_summarise_names(mesh.node_sets)}"
        )
    outer = np.array([line[-1] for line in lines])
    # Angles from the coordinates, unwrapped along j: consecutive lines are less than pi apart,
    # so the end face of a ring reads 2 pi rather than 0.
    angles = np.unwrap(np.arctan2(mesh.nodes[outer, 1], mesh.nodes[outer, 0]))
    match = np.flatnonzero(np.abs(angles - float(angle_value)) <= tol)
    if match.size == 0:
        raise ValueError(
            f"no radial grid line at angle {angle_value!r} rad (tol {tol:g}); "
            f"grid lines lie at {[round(a, 12) for a in angles.tolist()]}"
        )
    line = lines[int(match[0])]
    radii = np.hypot(mesh.nodes[line, 0], mesh.nodes[line, 1])
    return line[np.argsort(radii, kind="stable")]
