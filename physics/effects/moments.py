"""Applied moments on plate nodes and edges, as the forces conjugate to the slope coordinates.

A plate node has no rotation coordinates: its orientation is carried by the slopes r_x, r_y. A
moment M [N m] acts through generalised forces Q_x, Q_y on them whose virtual work equals
M . delta_theta for every rigid rotation delta_theta of the node (delta r_s = delta_theta x r_s):

    Q_s = (M' x r_s) / |r_s|^2,   M' = M - 1/2 (M . n^) n^,   s = x, y,   n^ = r_x x r_y / |r_x x r_y|.

Check, for orthonormal slopes: r_x x Q_x + r_y x Q_y = 2 M' - (M' . r_x) r_x - (M' . r_y) r_y = M.
The moment about the normal (drilling) is shared equally by both slopes; the moments about
in-plane axes tilt the slopes out of the plane. The forces depend on the state, so the effect has
a tangent, computed by complex-step differentiation of Q in the node's six slope coordinates
(exact to round-off: no subtraction, Squire & Trapp, SIAM Rev. 40 (1998) 110).

Two variants, which differ once the node rotates about more than one fixed axis:
  - fixed direction (`follower=False`): M is a constant vector in global axes. Its work is not
    path independent in general (a fixed-axis moment is not conservative under finite 3D
    rotations), so its tangent is not symmetric.
  - follower (`follower=True`): M has constant components in the node's current frame
    (e1^ = r_x / |r_x|, e2^ = n^ x e1^, n^), the reference axes X, Y, Z at the flat reference.
For a rotation about one fixed axis (planar bending) the two coincide and are conservative: an
end moment M bends a strip into a circular arc of radius EI / M (validation case `moment-load`).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from physics.effects.base import Effect, EvaluationContext
from physics.effects.loads import boundary_edges_joining, nodal_vectors

_COMPLEX_STEP = 1e-30  # the imaginary step: any tiny value works, nothing is subtracted


def _cross(a, b):
    return np.stack(
        [a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2], a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]],
        axis=-1,
    )


def _dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def slope_forces(rx: np.ndarray, ry: np.ndarray, moments: np.ndarray, follower: bool) -> tuple[np.ndarray, np.ndarray]:
    """The forces (Q_x, Q_y), each (n, 3) [N m], conjugate to the slopes of n nodes under moments.

    Args:
        rx, ry: (n, 3) slopes r_x, r_y [-] (real or complex: the tangent differentiates this).
        moments: (n, 3) moments [N m]: global components, or with `follower` the components in
            the node frame (e1^, e2^, n^).
    """
    n = _cross(rx, ry)
    nh = n / np.sqrt(_dot(n, n))
    if follower:
        e1 = rx / np.sqrt(_dot(rx, rx))
        e2 = _cross(nh, e1)
        M = moments[:, 0:1] * e1 + moments[:, 1:2] * e2 + moments[:, 2:3] * nh
    else:
        M = moments
    Mp = M - 0.5 * _dot(M, nh) * nh
    return _cross(Mp, rx) / _dot(rx, rx), _cross(Mp, ry) / _dot(ry, ry)


class NodalMoment(Effect):
    """Moments [N m] on plate nodes (see the module docstring for how they act).

    Args:
        body: the plate.
        nodes: node indices.
        moment: (3,) moment on every node, or (len(nodes), 3): global components, or with
            `follower` the components in the node's frame (X, Y, Z of the flat reference).
        follower: False: fixed direction in space; True: turns with the node.
        time_function: optional t -> factor (dynamics); the static load factor scales it too.
    """

    name = "nodal-moment"

    def __init__(self, body, nodes, moment, follower: bool = False, time_function: Callable[[float], float] | None = None):
        nodes = body.check_nodes(nodes)
        self._init(body, nodes, nodal_vectors(moment, nodes.size, "moment"), follower, time_function)

    def _init(self, body, nodes, moments, follower, time_function):
        if time_function is not None and not callable(time_function):
            raise TypeError("time_function must be callable t -> factor or None")
        self.body = body
        self.bodies = [body]
        self.nodes = nodes
        self.moments = np.array(moments, dtype=float)  # (n, 3)
        self.follower = bool(follower)
        self.time_function = time_function
        # Local indices of the six slope coordinates of each node: r_x then r_y.
        self._slopes = 9 * nodes[:, None] + np.arange(3, 9)[None, :]

    def _factor(self, ctx: EvaluationContext) -> float:
        factor = ctx.load_factor
        if self.time_function is not None:
            factor *= float(self.time_function(ctx.t))
        return factor

    def _global_slopes(self, scene) -> np.ndarray:
        return scene.offset(self.body) + self._slopes

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """Add Q_x, Q_y to f; with want_tangent return [(K (n, 6, 6) = -dQ/de on each node's
        slopes, None)] from the same evaluation (complex steps in the six slopes)."""
        dofs = self._global_slopes(ctx.scene)
        e = ctx.q[dofs]
        moments = self._factor(ctx) * self.moments
        Qx, Qy = slope_forces(e[:, :3], e[:, 3:], moments, self.follower)
        np.add.at(f, dofs, np.hstack([Qx, Qy]))
        if not want_tangent:
            return None
        ec = e.astype(complex)
        K = np.empty((len(dofs), 6, 6))
        for k in range(6):
            ek = ec.copy()
            ek[:, k] += 1j * _COMPLEX_STEP
            Qx, Qy = slope_forces(ek[:, :3], ek[:, 3:], moments, self.follower)
            K[:, :, k] = -np.hstack([Qx, Qy]).imag / _COMPLEX_STEP
        return [(K, None)]

    def coupling(self, scene):
        return [self._global_slopes(scene)]

    def measurements(self, ctx: EvaluationContext) -> dict:
        """"moment": the applied moment vectors (n, 3) [N m] in global axes at this state."""
        M = self._factor(ctx) * self.moments
        if self.follower:
            dofs = self._global_slopes(ctx.scene)
            e = ctx.q[dofs]
            rx, ry = e[:, :3], e[:, 3:]
            nh = _cross(rx, ry)
            nh = nh / np.linalg.norm(nh, axis=1, keepdims=True)
            e1 = rx / np.linalg.norm(rx, axis=1, keepdims=True)
            M = M[:, 0:1] * e1 + M[:, 1:2] * _cross(nh, e1) + M[:, 2:3] * nh
        return {"moment": M}


class EdgeMoment(NodalMoment):
    """A uniform moment per unit length [N m/m] along the boundary edges joining a node set.

    Give either `moment_per_length` or `total_moment` (divided by the loaded length). Each edge
    of length l puts m l / 2 on each of its end nodes (lumped: the rotation is not interpolated
    along the edge), acting as a NodalMoment there. The edges are the mesh boundary edges whose
    two nodes are both in `nodes`; ValueError if there are none.

    Args as NodalMoment; the moment vector is global (fixed) or in the node frames (follower).
    """

    name = "edge-moment"

    def __init__(self, body, nodes, moment_per_length=None, total_moment=None, follower: bool = False, time_function=None):
        if (moment_per_length is None) == (total_moment is None):
            raise ValueError("give exactly one of moment_per_length and total_moment")
        edges, lengths = boundary_edges_joining(body, nodes)
        self.length = float(lengths.sum())
        value = moment_per_length if moment_per_length is not None else total_moment
        if np.shape(value) != (3,):
            raise ValueError(f"the moment must be a finite 3-vector, got {value!r}")
        m = nodal_vectors(value, 1, "the moment")[0]
        if total_moment is not None:
            m = m / self.length
        loaded = np.unique(edges)
        share = np.zeros(body.mesh.n_nodes)
        np.add.at(share, edges.ravel(), np.repeat(0.5 * lengths, 2))
        self._init(body, loaded, share[loaded, None] * m[None, :], follower, time_function)
