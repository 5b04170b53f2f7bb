"""Master-slave frictional contact with a rigid ground (docs/formulation.md, eqs. (7.1)-(7.5);
docs/contact.md).

Master: a plane (any height and normal, so inclines) that may move tangentially at a constant
velocity (a treadmill). Slaves: points linear in one body's coordinates, x = sum_j w_j q[b_j:b_j+3]
(plate nodes, points inside plate elements such as free-edge midpoints, points of reference
nodes, point masses), each with a gap offset (half the plate thickness: the contact is on the
plate's face) and a tributary area that turns the per-area penalties into point stiffnesses.

The face offset is taken along the ground normal: a plate point touches when its mid-surface
comes within h/2 of the ground. That is exact for a plate lying flat and overestimates the gap of
a face tilted by an angle beta by h/2 (1 - cos beta) (0.13 mm at 30 degrees for h = 2 mm), and it
keeps every slave point linear in the coordinates (no second derivatives of the kinematics).

Stick-slip: the return map with the consistent tangent runs inside every Newton iteration, with
the anchors and last states of the last converged step; a step whose Newton solve does not settle
(stick/slip cycling) fails and the adaptive stepper cuts it. After convergence `commit` moves the
anchors (free: to the point; stick: kept; slip: to the return-map position) and stores them with
the forces in the state's extras, so resets and snapshots restore the contact history exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from physics.effects.base import EvaluationContext
from physics.effects.friction import FREE, SLIP, STICK, point_law, slip_anchor
from physics.effects.penalty import PenaltyContact, PenaltyFriction, point_measurements
from physics.effects.terrain import FrictionField
from physics.elements.ancf_triangle import shape_values
from physics.force_terms import BlockTangent, scatter_tangent, term_kernel


# ---- masters ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Plane:
    """A rigid plane through `point` with unit `normal` (the side slaves stay on), optionally
    moving tangentially at `velocity` [m/s] (a treadmill belt).

    Attributes: point (3,) [m], normal (3,) unit, velocity (3,) [m/s] with normal . velocity = 0.
    """

    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)
    velocity: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        p, n, u = (np.asarray(x, dtype=float) for x in (self.point, self.normal, self.velocity))
        for name, x in (("point", p), ("normal", n), ("velocity", u)):
            if x.shape != (3,) or not np.all(np.isfinite(x)):
                raise ValueError(f"plane {name} must be a finite 3-vector, got {getattr(self, name)!r}")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise ValueError("plane normal must be non-zero")
        n = n / norm
        if abs(float(n @ u)) > 1e-12 * max(1.0, float(np.linalg.norm(u))):
            raise ValueError(f"a moving plane may only move tangentially: normal . velocity = {float(n @ u):.3g} m/s")
        object.__setattr__(self, "point", tuple(p))
        object.__setattr__(self, "normal", tuple(n))
        object.__setattr__(self, "velocity", tuple(u))

    @classmethod
    def incline(cls, angle_deg: float, height: float = 0.0) -> Plane:
        """A slope rising along +X by angle_deg through (0, 0, height)."""
        a = np.deg2rad(float(angle_deg))
        if not abs(a) < np.pi / 2:
            raise ValueError(f"incline angle must lie in (-90, 90) degrees, got {angle_deg!r}")
        return cls((0.0, 0.0, float(height)), (-np.sin(a), 0.0, np.cos(a)))


# ---- slave point sets ---------------------------------------------------------------------------
@dataclass(frozen=True)
class SlavePoints:
    """Points of one body: x_p = sum_j weights[p, j] q_body[blocks[p, j] : blocks[p, j] + 3].

    Attributes:
        body: the body the points belong to.
        blocks: (P, B) local coordinate index of the first component of each 3-vector.
        weights: (P, B) weights [-, m].
        offsets: (P,) gap offset (the point touches at gap = offset) [m].
        areas: (P,) tributary area [m^2].
        labels: (P,) what each point is (a plate node index, or -1 for other points).
    """

    body: object
    blocks: np.ndarray
    weights: np.ndarray
    offsets: np.ndarray
    areas: np.ndarray
    labels: np.ndarray

    @property
    def n_points(self) -> int:
        return int(self.blocks.shape[0])


def nodal_areas(mesh) -> np.ndarray:
    """(n_nodes,) tributary area of each node: a third of each adjacent triangle [m^2]."""
    area = np.zeros(mesh.n_nodes)
    np.add.at(area, mesh.triangles.ravel(), np.repeat(mesh.areas() / 3.0, 3))
    return area


def plate_nodes(plate, nodes=None) -> SlavePoints:
    """The plate's nodes (default all) on its face: offset h/2, tributary areas."""
    nodes = np.arange(plate.mesh.n_nodes) if nodes is None else plate.check_nodes(nodes)
    area = nodal_areas(plate.mesh)[nodes]
    n = nodes.size
    return SlavePoints(plate, (9 * nodes)[:, None].astype(np.int64), np.ones((n, 1)), np.full(n, 0.5 * plate.thickness), area, nodes.copy())


def plate_edge_midpoints(plate, edges=None) -> SlavePoints:
    """Midpoints of boundary edges (default all free edges of the mesh), interpolated with the
    element's shape functions (27 coordinates each). Tributary area: a quarter of each end node's
    nodal area, so combining these with `plate_nodes(..., edge_share=True)` keeps the total."""
    mesh = plate.mesh
    edges = mesh.boundary_edges() if edges is None else np.asarray(edges, dtype=np.int64)
    if edges.ndim != 2 or edges.shape[1] != 2:
        raise ValueError(f"edges must be (m, 2) node pairs, got shape {edges.shape}")
    tri = mesh.triangles
    blocks = np.zeros((len(edges), 9), dtype=np.int64)
    weights = np.zeros((len(edges), 9))
    for k, ((i, j), e) in enumerate(zip(edges, mesh.edge_triangles(edges))):
        L = np.zeros((1, 3))
        L[0, list(tri[e]).index(i)] = 0.5
        L[0, list(tri[e]).index(j)] = 0.5
        N = shape_values(mesh.nodes[tri[e]][None], L).N[0, 0]  # (9,) a = 3 vertex + slot
        for a in range(9):
            blocks[k, a] = 9 * tri[e, a // 3] + 3 * (a % 3)
            weights[k, a] = N[a]
    area = 0.25 * nodal_areas(mesh)[edges].sum(axis=1)
    m = len(edges)
    return SlavePoints(plate, blocks, weights, np.full(m, 0.5 * plate.thickness), area, np.full(m, -1))


def body_points(body, points, area, offset: float = 0.0) -> SlavePoints:
    """Points of a reference node (body coordinates u, (P, 3) [m]) or of a point mass (P = 1,
    points ignored), each with tributary `area` [m^2] (scalar or (P,)) and gap `offset` [m]."""
    if hasattr(body, "n_axes"):
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ValueError(f"points must be finite (P, 3) body coordinates, got {points!r}")
        nb = 1 + body.n_axes
        blocks = np.tile(3 * np.arange(nb), (len(pts), 1)).astype(np.int64)
        weights = np.hstack([np.ones((len(pts), 1)), pts[:, : body.n_axes]])
        for p in pts:
            body.point_matrix(p)  # validates u3 = 0 on gradient-deficient nodes
    else:
        blocks = np.zeros((1, 1), dtype=np.int64)
        weights = np.ones((1, 1))
    P = blocks.shape[0]
    areas = np.broadcast_to(np.asarray(area, dtype=float), (P,)).copy()
    if np.any(~np.isfinite(areas)) or np.any(areas <= 0.0):
        raise ValueError(f"area must be finite and positive, got {area!r}")
    if not np.isfinite(offset) or offset < 0.0:
        raise ValueError(f"offset must be a finite number >= 0, got {offset!r}")
    return SlavePoints(body, blocks, weights, np.full(P, float(offset)), areas, np.full(P, -1))


# ---- contact history (lives in the state's extras) ------------------------------------------------
@dataclass(frozen=True)
class ContactHistory:
    """Converged contact data of one GroundContact; arrays are never modified in place.

    Attributes:
        anchor: (P, 3) stick anchors in the master's frame (world minus belt velocity * t) [m].
        state: (P,) FREE / STICK / SLIP (0 / 1 / 2).
        normal_force, friction_force: (P, 3) forces on the points at that step [N].
        t: time of the step [s].
        stick_point, stick_fixed, reversal, reversed, position, velocity: with stick recovery only
            (else None; GroundContact._recover_stick): (P, 3) where each sticking point stopped and
            (P,) whether it has; (P, 3) where each point's velocity reversed in this step and (P,)
            whether it did; (P, 3) the points' positions in the master's frame [m] and velocities
            relative to the master [m/s] at the step.
    """

    anchor: np.ndarray
    state: np.ndarray
    normal_force: np.ndarray
    friction_force: np.ndarray
    t: float
    stick_point: np.ndarray | None = None
    stick_fixed: np.ndarray | None = None
    reversal: np.ndarray | None = None
    reversed: np.ndarray | None = None
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None


# ---- the kernel -----------------------------------------------------------------------------------
@njit(inline="always", cache=True)
def slave_point(q, v, dofs, weights, p, x, xd):
    """x, xd (3,) = position and velocity of slave point p: sum_j weights[p, j] q (and v) at
    dofs[p, 3 j : 3 j + 3] (dofs (P, 3B), weights (P, B))."""
    for c in range(3):
        x[c] = 0.0
        xd[c] = 0.0
    for j in range(weights.shape[1]):
        w = weights[p, j]
        for c in range(3):
            x[c] += w * q[dofs[p, 3 * j + c]]
            xd[c] += w * v[dofs[p, 3 * j + c]]


@njit(inline="always", cache=True)
def point_blocks(weights, p, dF_dx, dF_dv, K, D):
    """Point p's tangent blocks K[p], D[p] (3B, 3B) = -w_i w_j dF/dx, -w_i w_j dF/dx_dot (the
    point's force Jacobians (3, 3) spread over its B blocks of weights (P, B))."""
    B = weights.shape[1]
    for i in range(B):
        for j in range(B):
            ww = weights[p, i] * weights[p, j]
            for a in range(3):
                for b in range(3):
                    K[p, 3 * i + a, 3 * j + b] = -ww * dF_dx[a, b]
                    D[p, 3 * i + a, 3 * j + b] = -ww * dF_dv[a, b]


@njit(cache=True)
def _ground_kernel(q, v, t, dofs, weights, points, friction, plane, anchors, prev, want_tangent, f, K, D, states, F_out, x_out):
    """Forces of every slave point on a plane; adds generalised forces to f (n_global,).

    dofs: (P, 3B) global coordinate indices of each point's blocks; weights (P, B).
    points: (5, P) each point's gap offset [m], k_N [N/m], c_N [N s/m], k_T [N/m], c_T [N s/m].
    friction: (2, P) each point's mu_s and mu_k.
    plane: (3, 3) rows normal, origin [m], belt velocity [m/s].
    K, D: (P, 3B, 3B) outputs of -df/dq, -df/dv (written when want_tangent).
    states (P,), F_out (P, 3), x_out (P, 3): point states, forces and positions (outputs).
    """
    P, B = weights.shape
    normal, origin, belt = plane[0], plane[1], plane[2]
    offsets, k_n, c_n, k_t, c_t = points[0], points[1], points[2], points[3], points[4]
    x = np.zeros(3)
    xd = np.zeros(3)
    rel = np.zeros(3)
    vrel = np.zeros(3)
    F = np.zeros(3)
    dFx = np.zeros((3, 3))
    dFv = np.zeros((3, 3))
    for p in range(P):
        slave_point(q, v, dofs, weights, p, x, xd)
        gap = -offsets[p]
        rate = 0.0
        for c in range(3):
            gap += normal[c] * (x[c] - origin[c])
            rate += normal[c] * xd[c]
            rel[c] = x[c] - (anchors[p, c] + belt[c] * t)
            vrel[c] = xd[c] - belt[c]
            x_out[p, c] = x[c]
        s = point_law(normal, gap, rate, rel, vrel, k_n[p], c_n[p], k_t[p], c_t[p], friction[0, p], friction[1, p], prev[p], F, dFx, dFv)
        states[p] = s
        for c in range(3):
            F_out[p, c] = F[c]
        if s == FREE:
            if want_tangent:
                for a in range(3 * B):
                    for b in range(3 * B):
                        K[p, a, b] = 0.0
                        D[p, a, b] = 0.0
            continue
        for j in range(B):
            w = weights[p, j]
            for c in range(3):
                f[dofs[p, 3 * j + c]] += w * F[c]
        if want_tangent:
            point_blocks(weights, p, dFx, dFv, K, D)


@njit(cache=True)
def _commit_points(states, forces, positions, anchor_prev, normal, belt, t, kt, anchor, normal_force, friction_force):
    """The converged history of every point: the force split into its normal part (f . n) n and
    its friction part, and the new anchors in the master's frame (world minus belt t): a free
    point's at the point, a sticking point's kept, a slipping point's moved by the return map
    (slip_anchor, k_T = kt (P,) [N/m]). Outputs: anchor, normal_force, friction_force (P, 3)."""
    for p in range(states.size):
        fn = forces[p, 0] * normal[0] + forces[p, 1] * normal[1] + forces[p, 2] * normal[2]
        for c in range(3):
            normal_force[p, c] = fn * normal[c]
            friction_force[p, c] = forces[p, c] - normal_force[p, c]
        s = states[p]
        if s == SLIP:
            slip_anchor(positions[p], friction_force[p], kt[p], anchor[p])
        for c in range(3):
            if s == FREE:
                anchor[p, c] = positions[p, c] - belt[c] * t
            elif s == SLIP:
                anchor[p, c] -= belt[c] * t
            else:  # kept; through the world frame and back, as the anchor was always computed
                anchor[p, c] = (anchor_prev[p, c] + belt[c] * t) - belt[c] * t


# Ground contact's default stick-recovery gain kappa: beta = kappa c_T h / m at a quarter of the
# bound c_T h / m (measured on the incline slider, h = 1 ms, critical damping: stable up to
# about half of it at 1, 10 and 100 kg; docs/contact.md).
STICK_RECOVERY = 0.25

_NO_BLOCKS = np.empty((0, 0, 0))  # the kernel's K and D when no tangent is asked for (never written)


class GroundContactTerm(NamedTuple):
    """One slave set of a GroundContact as a compiled force term (physics.force_terms).

    Attributes:
        dofs, weights, points, plane: _ground_kernel's layout of the set (dofs (P, 3B), weights
            (P, B), points (5, P), plane (3, 3)).
        friction: (2, P) each point's mu_s, mu_k for the step; anchors (P, 3), previous (P,): the
            last converged history; these three are the state's, copied in by GroundContact.bind_term.
        states (P,), forces (P, 3), positions (P, 3): the kernel's point outputs.
        blocks: the set's tangent blocks and their pattern positions.
    """

    dofs: np.ndarray
    weights: np.ndarray
    points: np.ndarray
    plane: np.ndarray
    friction: np.ndarray
    anchors: np.ndarray
    previous: np.ndarray
    states: np.ndarray
    forces: np.ndarray
    positions: np.ndarray
    blocks: BlockTangent


@term_kernel(GroundContactTerm)
@njit(cache=True)
def ground_contact_term(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
    """The set's contact forces into applied (and a K + b D into combined), as GroundContact.evaluate."""
    blocks = term.blocks
    _ground_kernel(
        q, v, t, term.dofs, term.weights, term.points, term.friction, term.plane, term.anchors, term.previous, tangent,
        applied, blocks.K, blocks.D, term.states, term.forces, term.positions,
    )
    if tangent:
        scatter_tangent(blocks, a, b, velocities, combined)
    return 0


# ---- the effect -----------------------------------------------------------------------------------
class GroundContact(PenaltyContact):
    """Penalty contact with Coulomb stick-slip friction between a plane and slave point sets.

    Args:
        plane: the master Plane.
        slaves: a SlavePoints or a list of them (e.g. plate nodes and edge midpoints).
        normal_stiffness, tangential_stiffness, mu_s, mu_k, normal_damping, tangential_damping:
            the PenaltyFriction settings (k_T None: k_N; mu_k None: mu_s), kept as `penalty`.
        named_points: {name: (slave set index, point index)} whose contact flags are published.
        name: label; the history lives in extras["contact/<name>"] (a HistoryEffect).
        friction_field: a FrictionField (physics.effects.terrain): mu per point from its anchor's
            ground coordinates (x, y), evaluated once per step; its default replaces mu_s, mu_k.
            None: mu_s, mu_k everywhere.
        stick_recovery: PenaltyFriction.stick_recovery, the gain kappa (0: off; without a
            tangential damper there is none): a body that stops stays where it stopped, its stop
            located inside the step (_recover_stick).
    """

    def __init__(self, plane: Plane, slaves, normal_stiffness=1e7, tangential_stiffness=None, mu_s=0.6, mu_k=None, normal_damping=0.0, tangential_damping=0.0, named_points=None, name="ground", friction_field: FrictionField | None = None, stick_recovery=STICK_RECOVERY):
        if not isinstance(plane, Plane):
            raise TypeError(f"plane must be a Plane, got {type(plane).__name__}")
        if friction_field is not None and not isinstance(friction_field, FrictionField):
            raise TypeError(f"friction_field must be a FrictionField or None, got {type(friction_field).__name__}")
        self.friction_field = friction_field
        if friction_field is not None:
            mu_s, mu_k = friction_field.default
        self.plane = plane
        self.slaves = [slaves] if isinstance(slaves, SlavePoints) else list(slaves)
        if not self.slaves or not all(isinstance(s, SlavePoints) for s in self.slaves):
            raise TypeError("slaves must be a SlavePoints or a non-empty list of them")
        self.penalty = PenaltyFriction(normal_stiffness, tangential_stiffness, mu_s, mu_k, normal_damping, tangential_damping, stick_recovery)
        self.name = name
        self.history_key = f"contact/{name}"
        self.bodies = list({id(s.body): s.body for s in self.slaves}.values())
        self.named_points = {}
        starts = np.cumsum([0] + [s.n_points for s in self.slaves])
        for label, (k, p) in (named_points or {}).items():
            if not (0 <= k < len(self.slaves)) or not (0 <= p < self.slaves[k].n_points):
                raise IndexError(f"named point {label!r} = ({k}, {p}) does not exist")
            self.named_points[label] = int(starts[k] + p)
        self._starts = starts
        self._set_points = [slice(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:])]  # each set's points
        self._normal = np.asarray(plane.normal)
        self._origin = np.asarray(plane.point)
        self._belt = np.asarray(plane.velocity)
        self._areas = np.concatenate([s.areas for s in self.slaves])
        pen = self.penalty
        self._kt_areas = pen.tangential_stiffness * self._areas  # each point's tangential stiffness [N/m]
        self._plane = np.array([self._normal, self._origin, self._belt])
        self._per_set = [
            (s.weights, np.array([s.offsets, pen.normal_stiffness * s.areas, pen.normal_damping * s.areas, pen.tangential_stiffness * s.areas, pen.tangential_damping * s.areas]))
            for s in self.slaves
        ]
        self._scratch = None  # evaluate's point outputs (states, forces, positions), never returned
        self._constant_friction = None  # ((mu_s, mu_k), (2, P) values, per set) without a field
        self._dofs_cache = None
        self._masses = None  # (scene, (P,) each point's mass [kg]) for stick recovery

    @property
    def n_points(self) -> int:
        return int(self._starts[-1])

    # ---- layout ---------------------------------------------------------------------------
    def _dofs(self, scene):
        if self._dofs_cache is None or self._dofs_cache[0] is not scene:
            per = []
            for s in self.slaves:
                base = scene.offset(s.body) + s.blocks  # (P, B)
                per.append((base[:, :, None] + np.arange(3)[None, None, :]).reshape(s.n_points, -1).astype(np.int64))
            self._dofs_cache = (scene, per)
        return self._dofs_cache[1]

    def coupling(self, scene):
        return self._dofs(scene)

    def compiled_term(self, scene):
        """One compiled term per slave set (bind_term fills in the state's inputs)."""
        damped = self.penalty.damped
        terms = []
        for dofs, (w, points), positions in zip(self._dofs(scene), self._per_set, scene.effect_positions(self)):
            P, width = dofs.shape
            blocks = BlockTangent(np.ascontiguousarray(positions, dtype=np.int64), np.zeros((P, width, width)), np.zeros((P, width, width)), damped)
            terms.append(self._set_term(np.ascontiguousarray(dofs), np.ascontiguousarray(w, dtype=float), np.ascontiguousarray(points), blocks))
        return terms

    def _set_term(self, dofs, weights, points, blocks):
        """The GroundContactTerm of one slave set (dofs (P, 3B), weights (P, B), points (5, P))."""
        P = dofs.shape[0]
        return GroundContactTerm(dofs, weights, points, self._plane, np.zeros((2, P)), np.zeros((P, 3)), np.zeros(P, dtype=np.int64), np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)), blocks)

    def bind_term(self, term, extras):
        """The terms with the friction coefficients and the converged history of the state."""
        history = self._history_in(extras)
        friction = self.point_friction(history)
        for set_term, points in zip(term, self._set_points):
            set_term.friction[...] = friction[:, points]
            np.copyto(set_term.anchors, history.anchor[points])
            np.copyto(set_term.previous, history.state[points])
        return term

    def with_friction(self, mu_s: float, mu_k: float | None = None) -> None:
        """Change the friction coefficients in place (per episode): everywhere, or with a friction
        field its default (the patches and modes stay)."""
        super().with_friction(mu_s, mu_k)
        if self.friction_field is not None:
            self.friction_field = self.friction_field.with_default(self.penalty.mu_s, self.penalty.mu_k)

    def point_friction(self, history) -> np.ndarray:
        """(2, P) each point's mu_s and mu_k for the step after `history` (a ContactHistory): the
        friction field at the anchors' ground coordinates, or the constants."""
        if self.friction_field is not None:
            return np.array(self.friction_field.coefficients(history.anchor[:, :2]))
        key = (self.penalty.mu_s, self.penalty.mu_k)
        if self._constant_friction is None or self._constant_friction[0] != key:  # kept while mu is unchanged
            values = np.array([[key[0]], [key[1]]]) * np.ones(self.n_points)
            values.setflags(write=False)
            self._constant_friction = (key, values, [np.ascontiguousarray(values[:, sl]) for sl in self._set_points])
        return self._constant_friction[1]

    # ---- evaluation -----------------------------------------------------------------------
    def _run(self, ctx: EvaluationContext, history, want_tangent: bool, f, scratch: bool = False):
        """(states (P,), forces (P, 3), positions (P, 3), tangent blocks per slave set) at ctx, the
        generalised forces added to f (if given). scratch: the point outputs go to buffers reused
        by the next scratch call (for callers that only want f and the blocks)."""
        v = ctx.v if ctx.v is not None else np.zeros_like(ctx.q)
        per_dofs = self._dofs(ctx.scene)
        P = self.n_points
        if scratch:
            if self._scratch is None:
                self._scratch = (np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)))
            states, forces, positions = self._scratch
        else:
            states, forces, positions = np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3))
        blocks = []
        f_target = f if f is not None else np.zeros_like(ctx.q)
        damped = self.penalty.damped
        t = float(ctx.t)
        friction = self.point_friction(history)
        per_set = self._constant_friction[2] if self.friction_field is None else [np.ascontiguousarray(friction[:, sl]) for sl in self._set_points]
        for k, (dofs, (w, points)) in enumerate(zip(per_dofs, self._per_set)):
            a, b = self._starts[k], self._starts[k + 1]
            m, width = dofs.shape
            K = np.empty((m, width, width)) if want_tangent else _NO_BLOCKS
            D = np.empty((m, width, width)) if want_tangent else _NO_BLOCKS
            _ground_kernel(
                ctx.q, v, t, dofs, w, points, per_set[k], self._plane, history.anchor[a:b], history.state[a:b], want_tangent,
                f_target, K, D, states[a:b], forces[a:b], positions[a:b],
            )
            blocks.append((K, D if damped else None))
        return states, forces, positions, blocks

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """The contact forces into f, and with want_tangent one (K, D) per slave set from the same
        kernel pass (D None without dampers or velocities)."""
        _, _, _, blocks = self._run(ctx, self._history(ctx), want_tangent, f, scratch=True)
        if not want_tangent:
            return None
        return [(K, None) for K, _ in blocks] if ctx.v is None else blocks

    # ---- history --------------------------------------------------------------------------
    def initial_history(self, ctx: EvaluationContext) -> dict:
        """Anchors at the current points (no tangential preload), every point FREE."""
        P = self.n_points
        empty = ContactHistory(np.zeros((P, 3)), np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)), float(ctx.t))
        _, _, positions, _ = self._run(ctx, empty, False, None)
        anchor = positions - self._belt[None, :] * ctx.t
        start = ContactHistory(anchor, np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)), float(ctx.t))
        return {self.history_key: self._converged(ctx, start)}

    def commit(self, ctx: EvaluationContext) -> dict:
        """The history after a converged step at ctx (anchors moved by the return map)."""
        return {self.history_key: self._converged(ctx, self._history(ctx))}

    def _converged(self, ctx, history) -> ContactHistory:
        states, forces, positions, _ = self._run(ctx, history, False, None)
        P = states.size
        anchor, normal, friction = np.empty((P, 3)), np.empty((P, 3)), np.empty((P, 3))
        _commit_points(states, forces, positions, history.anchor, self._normal, self._belt, float(ctx.t), self._kt_areas, anchor, normal, friction)
        if self.penalty.stick_recovery == 0.0 or self.penalty.tangential_damping == 0.0:
            return ContactHistory(anchor, states, normal, friction, float(ctx.t))
        return self._recover_stick(ctx, history, states, positions, anchor, normal, friction)

    def _point_masses(self, scene) -> np.ndarray:
        """(P,) each slave point's mass [kg]: the lumped masses of its blocks (the mass matrix's
        rows of their X coordinates summed over the X coordinates of every slave block, the
        momentum of a translation of the contact's points) weighted by the point's weights."""
        if self._masses is None or self._masses[0] is not scene:
            per = self._dofs(scene)
            x_dofs = np.unique(np.concatenate([d[:, 0::3].ravel() for d in per]))
            translation = np.zeros(scene.mass_matrix.shape[0])
            translation[x_dofs] = 1.0
            lumped = scene.mass_matrix @ translation
            masses = np.concatenate([np.einsum("pb,pb->p", w, lumped[d[:, 0::3]]) for d, (w, _) in zip(per, self._per_set)])
            self._masses = (scene, masses)
        return self._masses[1]

    def _point_velocities(self, ctx) -> np.ndarray:
        """(P, 3) the slave points' velocities relative to the master [m/s] (zero without ctx.v)."""
        out = np.zeros((self.n_points, 3))
        if ctx.v is not None:
            for dofs, (w, _), sl in zip(self._dofs(ctx.scene), self._per_set, self._set_points):
                out[sl] = np.einsum("pb,pbc->pc", w, ctx.v[dofs].reshape(dofs.shape[0], -1, 3))
        return out - self._belt[None, :]

    def _recover_stick(self, ctx, history, states, positions, anchor, normal, friction) -> ContactHistory:
        """The history with stick recovery (PenaltyFriction.stick_recovery = kappa).

        A point stops where its tangential velocity relative to the master reverses while it
        slips, or, for a point that began to stick while still creeping forward (the damper's
        share of the trial force fades before the velocity does), where it first reverses after
        that. The reversal is located inside its step where the velocity along the step's
        starting direction, interpolated linearly, is zero, at the position interpolated alike;
        that is the point's stop s. A slipping point that stops gets its anchor at s: its spring
        restarts from no force at the stop instead of pulling with the kinetic friction it carried
        (which would drag the body on). While it then sticks, the anchor moves by beta (s - x)
        after each step: the spring's force -k_T (x - a) is what it was, now centred at the stop,
        so a body at rest creeps back to s instead of resting where its stick spring balances the
        load (an augmented-Lagrangian update of the stick force per step). beta = min(1, kappa
        c_T h / m) per point keeps that integral action below its stability bound c_T h / m (the
        Routh-Hurwitz condition of m e'' + c_T e' + k_T e + (beta k_T / h) integral(e) = 0). A point that slips
        again or leaves the ground has no stop until the next one.
        """
        t = float(ctx.t)
        x = positions - self._belt[None, :] * t  # master frame
        u = self._point_velocities(ctx)
        n = self._normal
        P = states.size
        stick = states == STICK
        s, fixed = x.copy(), np.zeros(P, dtype=bool)
        reversal, reversed_ = x.copy(), np.zeros(P, dtype=bool)
        anchor = anchor.copy()
        if history.stick_point is not None:
            h = t - history.t
            u0t = history.velocity - np.outer(history.velocity @ n, n)
            speed0 = np.linalg.norm(u0t, axis=1)
            r1 = np.einsum("pc,pc->p", u, u0t) / np.where(speed0 > 0.0, speed0, 1.0)
            reversed_ = (states != FREE) & (history.state != FREE) & (speed0 > 0.0) & (r1 < 0.0) & (h > 0.0)
            if np.any(reversed_):
                w = (speed0[reversed_] / (speed0[reversed_] - r1[reversed_]))[:, None]
                reversal[reversed_] = history.position[reversed_] + w * (x[reversed_] - history.position[reversed_])
            kept = stick & history.stick_fixed
            s[kept], fixed[kept] = history.stick_point[kept], True
            stops = reversed_ & (history.state == SLIP)
            s[stops], fixed[stops] = reversal[stops], True
            anchor[stops] = s[stops]
            creeping = reversed_ & stick & (history.state == STICK) & ~history.stick_fixed
            s[creeping], fixed[creeping] = reversal[creeping], True
            recover = fixed & ~stops
            if np.any(recover) and h > 0.0:
                beta = np.minimum(1.0, self.penalty.stick_recovery * self.penalty.tangential_damping * self._areas * h / self._point_masses(ctx.scene))
                anchor[recover] += beta[recover, None] * (s[recover] - x[recover])
        return ContactHistory(anchor, states, normal, friction, t, s, fixed, reversal, reversed_, x, u)

    def potential_energy(self, ctx: EvaluationContext) -> float:
        """Elastic energy stored in the penalty springs [J]: 1/2 k_N g^2 for penetrating points
        plus 1/2 |f_T|^2 / k_T of the tangential springs (their elastic part at the return map's
        force; the dampers store nothing). For energy balances of contact scenes."""
        history = self._history(ctx)
        states, forces, positions, _ = self._run(ctx, history, False, None)
        n = self._normal
        energy = 0.0
        start = 0
        for s, (w, points) in zip(self.slaves, self._per_set):
            off, kn, kt = points[0], points[1], points[3]
            sl = slice(start, start + s.n_points)
            gap = (positions[sl] - self._origin) @ n - off
            pen = np.where((states[sl] != FREE) & (gap < 0.0), -gap, 0.0)
            ft = forces[sl] - np.outer(forces[sl] @ n, n)
            energy += float(0.5 * np.sum(kn * pen**2) + 0.5 * np.sum(np.einsum("pc,pc->p", ft, ft) / kt))
            start += s.n_points
        return energy

    # ---- measurements ---------------------------------------------------------------------
    def measurements(self, ctx: EvaluationContext) -> dict:
        """Per point normal/friction force vectors [N] and state; totals; contact flags of the
        named points; with a friction field each point's mu_s and mu_k for the next step. Read
        from the converged history stored in the state."""
        h = self._history(ctx)
        forces, counts = point_measurements(h, self._areas)
        out = {**forces, "total_friction": h.friction_force.sum(axis=0), "total_normal": float(h.normal_force.sum(axis=0) @ self._normal), **counts}
        if self.friction_field is not None:
            out["mu_s"], out["mu_k"] = self.point_friction(h)
        active = h.state != FREE
        for label, p in self.named_points.items():
            out[f"in_contact/{label}"] = bool(active[p])
        return out
