"""Ties of plate node sets to reference nodes (rigid bodies): linear, constant coefficients.

For plate node k tied to node R (docs/formulation.md, eqs. (5.5)-(5.6)):
    position / pinned:  r_k = r_R + u_k1 r_R1 + u_k2 r_R2 (+ u_k3 r_R3)
    clamped, plus:      r_k,x = sum_a ax_a r_Ra,   r_k,y = sum_a ay_a r_Ra
"position" rides the node at the plate node's own body point u_k; "pinned" puts it at the node's
origin (u = 0, a spherical joint there; the plate node must start there); "clamped" holds position
and both slopes (a plate held in a chuck). The body points and slope directions default to what
the reference configurations of both bodies imply; give them explicitly when the tie is made in a
mounted configuration (the fin's rays).

A tie to a driven node makes the tied plate coordinates prescribed (eliminated: q_k = T e_R(t));
a tie to a free node is carried as linear constraints with multipliers.
"""

from __future__ import annotations

import numpy as np
from numba import njit

KINDS = ("position", "pinned", "clamped")


@njit(cache=True)
def tied_motion(T, E, rows, out):
    """q_k = T_k e_R for q, v and a of every tied plate node k at once.

    T: (K, I, J) each tied node's T; E: (R, 3, J) [e; e_dot; e_ddot] of the reference nodes, rows
    (K,) the reference node of each tied node; out: (3, K * I), out[m, I k + i] = (T_k E[rows[k], m])_i.
    """
    K, I, J = T.shape
    for m in range(3):
        for k in range(K):
            r = rows[k]
            for i in range(I):
                acc = 0.0
                for j in range(J):
                    acc += T[k, i, j] * E[r, m, j]
                out[m, I * k + i] = acc


@njit(cache=True)
def tied_reactions(T, R, rows, out):
    """The generalised forces T_k^T R_k that tied plate nodes exert on their reference nodes.

    T: (K, I, J) each tied node's T; R: (K * I,) the residual on the tied coordinates, node by
    node [N, N m]; rows (K,) the reference node (row of out) of each tied node; out: (N, J),
    overwritten: out[r] = sum over k with rows[k] = r of T_k^T R_k.
    """
    K, I, J = T.shape
    out[:] = 0.0
    for k in range(K):
        r = rows[k]
        for j in range(J):
            acc = 0.0
            for i in range(I):
                acc += T[k, i, j] * R[I * k + i]
            out[r, j] += acc


class Tie:
    """Tie `nodes` of `plate` to the reference node `node`.

    Args:
        plate, nodes: the plate and its node indices.
        node: the ReferenceNode.
        kind: "position", "pinned" or "clamped".
        body_points: optional (n, 3) body coordinates u of each plate node [m].
        slope_x, slope_y: optional (n, 3) components (in the node's axes) of each plate node's
            r_x and r_y (clamped ties only).
    """

    def __init__(self, plate, nodes, node, kind: str = "clamped", body_points=None, slope_x=None, slope_y=None):
        if kind not in KINDS:
            raise ValueError(f"tie kind must be one of {', '.join(KINDS)}, got {kind!r}")
        self.plate = plate
        self.nodes = plate.check_nodes(nodes)
        if self.nodes.size == 0:
            raise ValueError("a tie needs at least one plate node")
        self.node = node
        self.kind = kind
        n = self.nodes.size
        ref_plate = plate.reference_coordinates().reshape(-1, 3, 3)[self.nodes]  # (n, slot, 3)
        axes = node.axes
        if body_points is None:
            u = (ref_plate[:, 0, :] - node.position) @ axes
            if kind == "pinned":
                far = np.flatnonzero(np.linalg.norm(u, axis=1) > 1e-9)
                if far.size:
                    raise ValueError(f"pinned tie: plate node {int(self.nodes[far[0]])} does not start at the node's origin")
                u = np.zeros((n, 3))
        else:
            u = np.broadcast_to(np.asarray(body_points, dtype=float), (n, 3)).copy()
        ax = ref_plate[:, 1, :] @ axes if slope_x is None else np.broadcast_to(np.asarray(slope_x, float), (n, 3))
        ay = ref_plate[:, 2, :] @ axes if slope_y is None else np.broadcast_to(np.asarray(slope_y, float), (n, 3))
        k = node.n_axes
        if k == 2:
            bad = np.flatnonzero((np.abs(u[:, 2]) > 1e-12) | ((np.abs(ax[:, 2]) > 1e-12) | (np.abs(ay[:, 2]) > 1e-12)) & (kind == "clamped"))
            if bad.size:
                raise ValueError(
                    f"plate node {int(self.nodes[bad[0]])} leaves the plane of gradient-deficient node {node.name!r} (needs u3 = 0)"
                )
        slots = 3 if kind == "clamped" else 1
        # T: (n, 3*slots, n_R) with plate coordinates [r (, r_x, r_y)] = T e_R.
        T = np.zeros((n, 3 * slots, node.n_coordinates))
        eye = np.eye(3)
        for i in range(n):
            T[i, 0:3, 0:3] = eye
            for a in range(k):
                T[i, 0:3, 3 + 3 * a : 6 + 3 * a] = u[i, a] * eye
                if slots == 3:
                    T[i, 3:6, 3 + 3 * a : 6 + 3 * a] = ax[i, a] * eye
                    T[i, 6:9, 3 + 3 * a : 6 + 3 * a] = ay[i, a] * eye
        self.T = T
        self.local_plate_coordinates = plate.node_coordinates(self.nodes, slots=range(slots))  # (n, 3*slots)
