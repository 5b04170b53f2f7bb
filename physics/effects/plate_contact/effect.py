"""The PlateContact effect: slave points of one plate against the curved surface of a master plate
(see the package docstring for the formulation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.contact import SlavePoints, plate_nodes
from physics.effects.friction import FREE, SLIP, STICK
from physics.effects.penalty import PenaltyContact, PenaltyFriction, point_measurements
from physics.effects.plate_contact.kernel import ContactLaw, PointHistory, PointOutputs, SlaveSet, contact_kernel, scatter_local, slip_anchors
from physics.effects.plate_contact.projection import NOT_CONVERGED
from physics.effects.plate_contact.search_grid import SAMPLES, build_grid, element_boxes
from physics.effects.plate_contact.surface import MasterSurface, master_geometry
from physics.elements.ancf_triangle import shape_values
from physics.errors import ConvergenceError, NonFiniteStateError


@dataclass(frozen=True)
class PlateContactHistory:
    """Converged plate-contact data; arrays are never modified in place.

    Attributes:
        anchor_element: (P,) master element of each stick anchor (-1: none yet).
        anchor_coords: (P, 3) the anchor's area coordinates in that element (a master material point).
        state: (P,) FREE / STICK / SLIP.
        element: (P,) master element of the last projection (-1: none), the next warm start.
        coords: (P, 3) its area coordinates.
        normal_force, friction_force: (P, 3) forces on the slave points [N].
        gap: (P,) gaps [m] (inf without projection).
        t: time [s].
    """

    anchor_element: np.ndarray
    anchor_coords: np.ndarray
    state: np.ndarray
    element: np.ndarray
    coords: np.ndarray
    normal_force: np.ndarray
    friction_force: np.ndarray
    gap: np.ndarray
    t: float


class PlateContact(PenaltyContact):
    """Penalty contact with Coulomb stick-slip friction of slave points on a master plate's surface.

    Args:
        master: the master Plate.
        slaves: the slave Plate (its nodes on the face) or a SlavePoints set / list of them
            (physics.effects.contact); half the master's thickness is added to their offsets.
        normal_stiffness, tangential_stiffness, mu_s, mu_k, normal_damping, tangential_damping:
            the PenaltyFriction settings (k_T None: k_N; mu_k None: mu_s), kept as `penalty`.
        side: +1 slaves lie on the side of the master's normal r_x x r_y, -1 on the other side.
        max_penetration: a point deeper than this [m] is taken as passed through (free);
            default the point's offset (its mid-surface reached the master's mid-surface).
        search: "grid" (candidate grid, walking projection) or "brute" (every element, for tests).
        search_margin: extra padding of the element boxes [m]; default 0.1 x the mean master
            element diameter (covers the surface's bulge between the box samples).
        tangent_reach: None: tangent coupling blocks for every (slave point, master element)
            pair when the master has unknowns; a distance [m]: only pairs within it in the
            scene's reference configuration (see the module doc). Every pair makes the
            pattern grow as P x E (a 300-point set on a free 144-element master took 20 s to
            build on a loaded machine), so give a reach for large sets on a free master; a held
            master needs no pairs.
        name: label; the history lives in extras["contact/<name>"] (a HistoryEffect).
    """

    def __init__(self, master, slaves, normal_stiffness=1e7, tangential_stiffness=None, mu_s=0.6, mu_k=None, normal_damping=0.0, tangential_damping=0.0, side=1, max_penetration=None, search="grid", search_margin=None, tangent_reach=None, name="plate-contact"):
        if not isinstance(master, Plate):
            raise TypeError(f"master must be a Plate, got {type(master).__name__}")
        if isinstance(slaves, Plate):
            slaves = plate_nodes(slaves)
        slaves = [slaves] if isinstance(slaves, SlavePoints) else list(slaves)
        if not slaves or not all(isinstance(s, SlavePoints) for s in slaves):
            raise TypeError("slaves must be a Plate, a SlavePoints or a non-empty list of SlavePoints")
        if any(s.body is master for s in slaves):
            raise ValueError("a plate cannot be its own master (self-contact is not supported)")
        self.penalty = PenaltyFriction(normal_stiffness, tangential_stiffness, mu_s, mu_k, normal_damping, tangential_damping)
        if side not in (1, -1):
            raise ValueError(f"side must be +1 or -1, got {side!r}")
        if search not in ("grid", "brute"):
            raise ValueError(f"search must be 'grid' or 'brute', got {search!r}")
        self.master = master
        self.slaves = [SlavePoints(s.body, s.blocks, s.weights, s.offsets + 0.5 * master.thickness, s.areas, s.labels) for s in slaves]
        self.side = int(side)
        self.search = search
        self.name = name
        self.history_key = f"contact/{name}"
        self.bodies = list({id(s.body): s.body for s in self.slaves}.values()) + [master]
        self._starts = np.cumsum([0] + [s.n_points for s in self.slaves])
        self._areas = np.concatenate([s.areas for s in self.slaves])
        offsets = np.concatenate([s.offsets for s in self.slaves])
        if max_penetration is None:
            self._max_pen = offsets.copy()
        else:
            if not np.isfinite(max_penetration) or max_penetration <= 0.0:
                raise ValueError(f"max_penetration must be a finite number > 0, got {max_penetration!r}")
            self._max_pen = np.full(offsets.size, float(max_penetration))
        self.geometry = master_geometry(master)  # fixed (material frame)
        verts = master.mesh.nodes[master.mesh.triangles]
        self._N7 = np.ascontiguousarray(shape_values(verts, SAMPLES).N)  # (E, 7, 9)
        margin = 0.1 * float(self.geometry.size.mean()) if search_margin is None else float(search_margin)
        if not np.isfinite(margin) or margin < 0.0:
            raise ValueError(f"search_margin must be a finite number >= 0, got {search_margin!r}")
        # A point touches when 0 <= offset - max_penetration <= its signed distance < offset:
        # boxes padded by the larger distance plus the margin hold every such point.
        self._pad = float(max(offsets.max(), (self._max_pen - offsets).max()) + margin)
        if tangent_reach is not None and (not np.isfinite(tangent_reach) or tangent_reach <= 0.0):
            raise ValueError(f"tangent_reach must be None or a finite distance > 0, got {tangent_reach!r}")
        self.tangent_reach = tangent_reach
        self._layout = None

    @property
    def n_points(self) -> int:
        return int(self._starts[-1])

    # ---- layout ---------------------------------------------------------------------------
    def _build_layout(self, scene):
        moff = scene.offset(self.master)
        mdofs = np.ascontiguousarray(self.master.element_coordinates + moff)
        master_free = bool(np.any(scene.reduced_index[moff : moff + self.master.n_coordinates] >= 0))
        per = []
        pen = self.penalty
        for k, s in enumerate(self.slaves):
            base = scene.offset(s.body) + s.blocks
            sdofs = np.ascontiguousarray((base[:, :, None] + np.arange(3)[None, None, :]).reshape(s.n_points, -1).astype(np.int64))
            if master_free:
                pairs = self._pairs(scene, s, sdofs)
            else:
                pairs = [np.zeros(0, dtype=np.int64) for _ in range(s.n_points)]
            ptr = np.concatenate([[0], np.cumsum([len(x) for x in pairs])]).astype(np.int64)
            pelem = np.concatenate(pairs).astype(np.int64) if ptr[-1] else np.zeros(0, dtype=np.int64)
            owner = np.repeat(np.arange(s.n_points), np.diff(ptr))
            pdofs = np.hstack([sdofs[owner], mdofs[pelem]]) if ptr[-1] else np.zeros((0, sdofs.shape[1] + 27), dtype=np.int64)
            a = s.areas
            slave_set = SlaveSet(
                sdofs, s.weights, s.offsets, pen.normal_stiffness * a, pen.normal_damping * a, pen.tangential_stiffness * a, pen.tangential_damping * a,
                self._max_pen[self._starts[k] : self._starts[k + 1]],
            )
            per.append((slave_set, ptr, pelem, np.ascontiguousarray(pdofs)))
        coupling = []
        for slave_set, ptr, _, pdofs in per:
            coupling.append(slave_set.dofs)
            if ptr[-1]:
                coupling.append(pdofs)
        self._layout = (scene, mdofs, per, coupling)

    def _pairs(self, scene, s, sdofs):
        """Master elements each slave point's tangent couples with (all, or within tangent_reach)."""
        E = self.master.n_elements
        if self.tangent_reach is None:
            return [np.arange(E) for _ in range(s.n_points)]
        ref = scene.reference
        B = s.weights.shape[1]
        xs = np.stack([sum(s.weights[p, j] * ref[sdofs[p, 3 * j : 3 * j + 3]] for j in range(B)) for p in range(s.n_points)])
        moff = scene.offset(self.master)
        nodes = ref[moff : moff + self.master.n_coordinates].reshape(-1, 3, 3)[:, 0, :]
        cent = nodes[self.master.mesh.triangles].mean(axis=1)  # (E, 3)
        radius = np.linalg.norm(nodes[self.master.mesh.triangles] - cent[:, None, :], axis=2).max(axis=1)
        dist = np.linalg.norm(xs[:, None, :] - cent[None, :, :], axis=2) - radius[None, :]
        return [np.flatnonzero(dist[p] <= self.tangent_reach) for p in range(s.n_points)]

    def _get_layout(self, scene):
        if self._layout is None or self._layout[0] is not scene:
            self._build_layout(scene)
        return self._layout

    def coupling(self, scene):
        return list(self._get_layout(scene)[3])

    # ---- evaluation -----------------------------------------------------------------------
    def _master_state(self, ctx, mdofs):
        """(MasterSurface, SearchGrid) of the master at ctx."""
        E = mdofs.shape[0]
        em = np.ascontiguousarray(ctx.q[mdofs].reshape(E, 9, 3))
        v = ctx.v
        emd = np.zeros_like(em) if v is None else np.ascontiguousarray(v[mdofs].reshape(E, 9, 3))
        boxes = np.empty((E, 6))
        element_boxes(em, self._N7, self._pad, boxes)
        if not np.all(np.isfinite(boxes)):
            raise NonFiniteStateError(f"non-finite master coordinates in plate contact {self.name!r}")
        return MasterSurface(em, emd, self.geometry), build_grid(boxes)

    def _run(self, ctx: EvaluationContext, history: PlateContactHistory, want_tangent: bool, f, search: str | None = None, blocks: list | None = None) -> PointOutputs:
        """Every slave set through contact_kernel at ctx: the point outputs (all sets), the
        generalised forces added to f (if given) and, with want_tangent, each set's local blocks
        (K, D) appended to blocks."""
        scene, mdofs, per, _ = self._get_layout(ctx.scene)
        if not (np.all(np.isfinite(ctx.q)) and (ctx.v is None or np.all(np.isfinite(ctx.v)))):
            raise NonFiniteStateError(f"plate contact {self.name!r}: coordinates or velocities contain NaN or Inf")
        v = ctx.v if ctx.v is not None else np.zeros_like(ctx.q)
        surface, grid = self._master_state(ctx, mdofs)
        law = ContactLaw(self.penalty.mu_s, self.penalty.mu_k, float(self.side), 0 if (search or self.search) == "grid" else 1)
        P = self.n_points
        out = PointOutputs(np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)), np.full(P, np.inf), np.full(P, -1, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)), np.zeros(P, dtype=np.int64))
        f_target = f if f is not None else np.zeros_like(ctx.q)
        for k, (slave_set, _, _, _) in enumerate(per):
            sl = slice(self._starts[k], self._starts[k + 1])
            m, W = slave_set.dofs.shape[0], slave_set.dofs.shape[1] + 27
            K = np.empty((m, W, W)) if want_tangent else np.empty((0, 0, 0))
            D = np.empty((m, W, W)) if want_tangent else np.empty((0, 0, 0))
            points = PointOutputs(*(x[sl] for x in out))
            past = PointHistory(history.anchor_element[sl], history.anchor_coords[sl], history.state[sl], history.element[sl], history.coords[sl])
            contact_kernel(ctx.q, v, slave_set, law, mdofs, surface, grid, past, want_tangent, f_target, K, D, points)
            status = points.status
            if np.any(status == NOT_CONVERGED):
                p = int(np.flatnonzero(status == NOT_CONVERGED)[0])
                raise ConvergenceError(
                    f"plate contact {self.name!r}: the closest-point projection of slave point {p} of set {k} on "
                    f"{self.master.name!r} did not converge ({int((status == NOT_CONVERGED).sum())} points)",
                    time=float(ctx.t),
                )
            if blocks is not None:
                blocks.append((K, D))
        if not np.all(np.isfinite(out.forces)):
            raise NonFiniteStateError(f"non-finite contact force in plate contact {self.name!r}")
        return out

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """The contact forces into f and, with want_tangent, the blocks of `coupling` from the
        same search, projection and kernel pass: per slave set its slave block and, when the
        master has unknowns, its (point, master element) pair blocks (D None without dampers or
        velocities)."""
        local = []
        ev = self._run(ctx, self._history(ctx), want_tangent, f, blocks=local)
        if not want_tangent:
            return None
        _, _, per, _ = self._get_layout(ctx.scene)
        use_d = self.penalty.damped and ctx.v is not None
        blocks = []
        self._last_misses = 0
        for k, (slave_set, ptr, pelem, pdofs) in enumerate(per):
            sl = slice(self._starts[k], self._starts[k + 1])
            B3 = slave_set.dofs.shape[1]
            Ks = np.zeros((slave_set.dofs.shape[0], B3, B3))
            Ds = np.zeros_like(Ks)
            Kp = np.zeros((pdofs.shape[0], pdofs.shape[1], pdofs.shape[1]))
            Dp = np.zeros_like(Kp)
            self._last_misses += int(scatter_local(*local[k], ev.elements[sl], ptr, pelem, B3, Ks, Ds, Kp, Dp))
            blocks.append((Ks, Ds if use_d else None))
            if ptr[-1]:
                blocks.append((Kp, Dp if use_d else None))
        return blocks

    def local_tangent(self, ctx: EvaluationContext):
        """Per point local blocks for tests: list per slave set of (dofs (P, W), K (P, W, W), D)
        over [slave coordinates, contact element's 27] (rows of inactive points are zero; dofs of
        points without a contact element use element 0's coordinates)."""
        local = []
        ev = self._run(ctx, self._history(ctx), True, None, blocks=local)
        _, mdofs, per, _ = self._get_layout(ctx.scene)
        out = []
        for k, (slave_set, _, _, _) in enumerate(per):
            sl = slice(self._starts[k], self._starts[k + 1])
            e = np.maximum(ev.elements[sl], 0)
            out.append((np.hstack([slave_set.dofs, mdofs[e]]), *local[k]))
        return out

    # ---- history --------------------------------------------------------------------------
    def _empty_history(self, t) -> PlateContactHistory:
        P = self.n_points
        z3 = np.zeros((P, 3))
        none = np.full(P, -1, dtype=np.int64)
        return PlateContactHistory(none, z3, np.zeros(P, dtype=np.int64), none, z3, z3, z3, np.full(P, np.inf), float(t))

    def initial_history(self, ctx: EvaluationContext) -> dict:
        """Anchors at the current projections (no tangential preload), every point FREE."""
        start = self._empty_history(ctx.t)
        ev = self._run(ctx, start, False, None)
        start = PlateContactHistory(ev.elements.copy(), ev.coords.copy(), start.state, ev.elements.copy(), ev.coords.copy(), start.normal_force, start.friction_force, ev.gaps.copy(), float(ctx.t))
        return {self.history_key: self._converged(ctx, start)}

    def commit(self, ctx: EvaluationContext) -> dict:
        """The history after a converged step at ctx (anchors moved by the return map)."""
        return {self.history_key: self._converged(ctx, self._history(ctx))}

    def _converged(self, ctx, history: PlateContactHistory) -> PlateContactHistory:
        ev = self._run(ctx, history, False, None)
        normal = (ev.forces * ev.normals).sum(axis=1)[:, None] * ev.normals
        friction = ev.forces - normal
        anchor_e = history.anchor_element.copy()
        anchor_L = history.anchor_coords.copy()
        located = ev.elements >= 0
        # Free: anchor at the projection (or none); stick without an anchor yet: the projection.
        reset = (ev.states == FREE) | ((ev.states == STICK) & (anchor_e < 0))
        anchor_e[reset] = np.where(located[reset], ev.elements[reset], -1)
        anchor_L[reset] = np.where(located[reset][:, None], ev.coords[reset], 0.0)
        if np.any(ev.states == SLIP):
            _, mdofs, _, _ = self._get_layout(ctx.scene)
            surface, _ = self._master_state(ctx, mdofs)
            kt = self.penalty.tangential_stiffness * self._areas
            slip_anchors(ev.forces, ev.normals, ev.states, kt, ev.elements, ev.coords, surface, anchor_e, anchor_L)
        return PlateContactHistory(anchor_e, anchor_L, ev.states, ev.elements.copy(), ev.coords.copy(), normal, friction, ev.gaps, float(ctx.t))

    # ---- measurements ---------------------------------------------------------------------
    def anchor_positions(self, ctx: EvaluationContext) -> np.ndarray:
        """(P, 3) world positions of the stick anchors at ctx (NaN-free: points without an
        anchor get their own position)."""
        h = self._history(ctx)
        _, mdofs, _, _ = self._get_layout(ctx.scene)
        q = ctx.q
        out = np.zeros((self.n_points, 3))
        for k, s in enumerate(self.slaves):
            base = ctx.scene.offset(s.body) + s.blocks
            for p in range(s.n_points):
                out[self._starts[k] + p] = sum(s.weights[p, j] * q[base[p, j] : base[p, j] + 3] for j in range(s.weights.shape[1]))
        Lfull = h.anchor_coords
        for p in np.flatnonzero(h.anchor_element >= 0):
            e = int(h.anchor_element[p])
            N = shape_values(self.geometry.X[e][None], Lfull[p][None]).N[0, 0]
            out[p] = N @ q[mdofs[e]].reshape(9, 3)
        return out

    def measurements(self, ctx: EvaluationContext) -> dict:
        """Per point normal/friction force vectors [N], state, gap [m] and master element; totals
        (friction vector on the slaves, normal force magnitude sum), counts and contact area.
        Read from the converged history stored in the state."""
        h = self._history(ctx)
        forces, counts = point_measurements(h, self._areas)
        active = h.state != FREE
        out = {
            **forces,
            "gap": h.gap,
            "master_element": h.element,
            "total_friction": h.friction_force.sum(axis=0),
            "total_normal_vector": h.normal_force.sum(axis=0),
            "total_normal": float(np.linalg.norm(h.normal_force, axis=1).sum()),
            **counts,
            "max_penetration": float(max(0.0, -np.min(np.where(active, h.gap, 0.0), initial=0.0))),
            # Points whose projection lies deeper than max_penetration (taken as passed through,
            # free): many of them usually mean the wrong `side`.
            "n_passed_through": int(((h.element >= 0) & (h.gap < -self._max_pen)).sum()),
            "tangent_misses": int(getattr(self, "_last_misses", 0)),
        }
        return out
