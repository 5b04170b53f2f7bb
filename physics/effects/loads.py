"""Applied loads: nodal forces, line loads along edges, uniform surface loads, gravity.

Loads are constant vectors in a body's coordinates, integrated once with the element's own shape
functions (consistent loads: a uniform line load on a cubic edge puts l/2 on each end position and
-/+ l^2/12 on the edge-wise slopes). They scale with the static load factor and, in dynamics, with
an optional time function.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from physics.effects.base import Effect, EvaluationContext
from physics.elements.ancf_triangle import shape_values
from physics.force_terms import ConstantForce


def _force_vector(value, name: str) -> np.ndarray:
    vec = np.asarray(value, dtype=float)
    if vec.shape != (3,) or not np.all(np.isfinite(vec)):
        raise ValueError(f"{name} must be a finite 3-vector, got {value!r}")
    return vec


def nodal_vectors(value, n: int, name: str) -> np.ndarray:
    """(n, 3) finite vectors from one 3-vector (every node) or an (n, 3) array; ValueError otherwise."""
    vectors = np.asarray(value, dtype=float)
    try:
        vectors = np.broadcast_to(vectors, (n, 3))
    except ValueError:
        raise ValueError(f"{name} must be a 3-vector or ({n}, 3), got shape {np.shape(value)}") from None
    if not np.all(np.isfinite(vectors)):
        raise ValueError(f"{name} must be finite")
    return vectors


def boundary_edges_joining(body, nodes) -> tuple[np.ndarray, np.ndarray]:
    """The boundary edges of a plate whose two nodes are both in `nodes`: (edges (k, 2) node
    pairs, lengths (k,) [m]). Raises ValueError if there are none."""
    nodes = body.check_nodes(nodes)
    mesh = body.mesh
    in_set = np.zeros(mesh.n_nodes, dtype=bool)
    in_set[nodes] = True
    edges = mesh.boundary_edges()
    edges = edges[in_set[edges[:, 0]] & in_set[edges[:, 1]]]
    if len(edges) == 0:
        raise ValueError(f"no boundary edge of {body.name!r} joins two nodes of the given set")
    return edges, np.linalg.norm(mesh.nodes[edges[:, 1]] - mesh.nodes[edges[:, 0]], axis=1)


class _ConstantLoad(Effect):
    """A constant generalised force on one body, times load factor and time function."""

    def __init__(self, body, local_indices: np.ndarray, local_values: np.ndarray, time_function: Callable[[float], float] | None):
        if time_function is not None and not callable(time_function):
            raise TypeError("time_function must be callable t -> factor or None")
        self.body = body
        self._indices = local_indices
        self._values = local_values
        self.time_function = time_function

    def generalised_force(self) -> np.ndarray:
        """(n_body,) generalised force at load factor 1 and time factor 1."""
        f = np.zeros(self.body.n_coordinates)
        np.add.at(f, self._indices, self._values)
        return f

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        factor = ctx.load_factor
        if self.time_function is not None:
            factor *= float(self.time_function(ctx.t))
        off = ctx.scene.offset(self.body)
        np.add.at(f, off + self._indices, factor * self._values)
        return [] if want_tangent else None

    def compiled_term(self, scene):
        """A ConstantForce (the same adds, in order) unless the load varies in time."""
        if self.time_function is not None:
            return None
        return ConstantForce((scene.offset(self.body) + self._indices).astype(np.int64), np.ascontiguousarray(self._values, dtype=float))


class NodalForce(_ConstantLoad):
    """Forces [N] on the positions of plate nodes.

    Args:
        body: the plate.
        nodes: node indices.
        force: (3,) force on every node, or (len(nodes), 3).
        time_function: optional t -> factor (dynamics).
    """

    name = "nodal-force"

    def __init__(self, body, nodes, force, time_function=None):
        nodes = body.check_nodes(nodes)
        forces = nodal_vectors(force, nodes.size, "force")
        idx = (9 * nodes[:, None] + np.arange(3)[None, :]).ravel()
        super().__init__(body, idx, forces.ravel().copy(), time_function)


class LineLoad(_ConstantLoad):
    """A uniform force per unit length [N/m] along the boundary edges joining a node set.

    Give either `force_per_length` or `total_force` (divided by the loaded length). The edges are
    the mesh boundary edges whose two nodes are both in `nodes`; ValueError if there are none.
    """

    name = "line-load"

    def __init__(self, body, nodes, force_per_length=None, total_force=None, time_function=None):
        if (force_per_length is None) == (total_force is None):
            raise ValueError("give exactly one of force_per_length and total_force")
        mesh = body.mesh
        edges, lengths = boundary_edges_joining(body, nodes)
        self.length = float(lengths.sum())
        if force_per_length is not None:
            q_line = _force_vector(force_per_length, "force_per_length")
        else:
            q_line = _force_vector(total_force, "total_force") / self.length
        tri = mesh.edge_triangles(edges)
        weights = self._edge_weights(mesh, edges, tri)  # (n_edges, 9) Int N_a ds
        slots = 3 * mesh.triangles[tri][:, :, None] + np.arange(3)[None, None, :]  # (n_edges, 3, 3) node slot
        slot_idx = slots.reshape(-1, 9)
        idx = (3 * slot_idx[:, :, None] + np.arange(3)[None, None, :]).ravel()
        vals = (weights[:, :, None] * q_line[None, None, :]).ravel()
        super().__init__(body, idx, vals, time_function)

    @staticmethod
    def _edge_weights(mesh, edges, tri):
        # Gauss-Legendre with 4 points is exact: the shape functions are cubic along an edge.
        s, ws = np.polynomial.legendre.leggauss(4)
        s, ws = 0.5 * (s + 1.0), 0.5 * ws
        out = np.empty((len(edges), 9))
        for n, (t, (u, v)) in enumerate(zip(tri, edges)):
            verts = mesh.triangles[t]
            iu = int(np.flatnonzero(verts == u)[0])
            iv = int(np.flatnonzero(verts == v)[0])
            L = np.zeros((len(s), 3))
            L[:, iu] = 1.0 - s
            L[:, iv] = s
            N = shape_values(mesh.nodes[verts][None], L).N[0]  # (4, 9)
            length = float(np.linalg.norm(mesh.nodes[v] - mesh.nodes[u]))
            out[n] = length * ws @ N
        return out


class SurfaceLoad(_ConstantLoad):
    """A uniform force per unit reference area [N/m^2] over the whole plate (dead load)."""

    name = "surface-load"

    def __init__(self, body, force_per_area, time_function=None):
        p = _force_vector(force_per_area, "force_per_area")
        w = body.uniform_load_weights()  # (n_nodes * 3,) per slot
        idx = (3 * np.arange(w.size)[:, None] + np.arange(3)[None, :]).ravel()
        super().__init__(body, idx, (w[:, None] * p[None, :]).ravel(), time_function)


class Gravity(Effect):
    """Gravity on every listed body: f = Int rho h S^T g dA for plates.

    Args:
        bodies: the bodies it acts on (a single body is accepted).
        acceleration: (3,) gravitational acceleration [m/s^2], default 9.81 along -Z.
    """

    name = "gravity"

    def __init__(self, bodies, acceleration=(0.0, 0.0, -9.81)):
        self.bodies = list(bodies) if isinstance(bodies, (list, tuple)) else [bodies]
        self.acceleration = _force_vector(acceleration, "acceleration")
        self._loads = [body.gravity_force(self.acceleration) for body in self.bodies]

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        for body, load in zip(self.bodies, self._loads):
            off = ctx.scene.offset(body)
            f[off : off + body.n_coordinates] += ctx.load_factor * load
        return [] if want_tangent else None

    def compiled_term(self, scene):
        """One ConstantForce over the bodies' coordinates, in body order (the same adds)."""
        index = np.concatenate([scene.offset(b) + np.arange(b.n_coordinates) for b in self.bodies]).astype(np.int64)
        return ConstantForce(index, np.concatenate(self._loads).astype(float))

    def potential_energy(self, ctx: EvaluationContext) -> float:
        """-sum f_g . q [J] (gravity forces are constant, so this is exact up to a constant)."""
        total = 0.0
        for body, load in zip(self.bodies, self._loads):
            off = ctx.scene.offset(body)
            total -= float(load @ ctx.q[off : off + body.n_coordinates])
        return total


