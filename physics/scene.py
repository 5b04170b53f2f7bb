"""A scene: bodies, the effects acting on them, supports, ties, and the constraints they imply.

The scene owns the global coordinate layout (bodies in order, each a contiguous slice), the split
into unknowns and prescribed coordinates (supports, driven reference nodes and the plate
coordinates tied to them), the holonomic constraints carried with multipliers (rigidity of free
reference nodes, ties to free nodes), the constant mass matrix and the sparse pattern of the
Newton matrix over [unknowns, multipliers], all built once here. It evaluates the elastic forces
of its bodies plus exactly the effects it lists: nothing else is evaluated, allocated or
parameterised. When every body and listed effect offers a compiled force term
(physics.force_terms), the scene's forces and weighted tangents are evaluated by one compiled
pass over those terms, the same one the Newton core calls; otherwise by the Python loop over
bodies and effects, in the same order of the sums.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from physics.bodies.reference_node import GroupPose
from physics.boundary import Support
from physics.constraints import LinearConstraint
from physics.compiled_call import CompiledCall
from physics.effects.base import Effect, EvaluationContext, HistoryEffect
from physics.errors import NonFiniteStateError, PhysicsError
from physics.force_terms import ConstantForce, scene_pass
from physics.solvers.assembly import SparsePattern, scatter_blocks, scatter_vectors
from physics.ties import Tie, tied_motion


class ConstraintConflictError(PhysicsError, ValueError):
    """Two supports or drivers prescribe the same coordinate differently."""


def check_finite_coordinates(q: np.ndarray) -> None:
    """Raise NonFiniteStateError naming the first NaN or Inf in q."""
    # q . q is finite when every q is (one pass); only if not, look closer (it may overflow).
    if not math.isfinite(q.dot(q)) and not np.all(np.isfinite(q)):
        raise NonFiniteStateError(f"coordinates contain NaN or Inf (first at index {int(np.flatnonzero(~np.isfinite(q))[0])})")


@dataclass
class ForceEvaluation:
    """Forces of a scene at one state.

    Attributes:
        residual: (n_global,) internal minus applied generalised forces, Q_int - f [N, N m].
        stiffness: CSR value array (pattern.nnz,) of d(Q_int - f)/dq over the unknowns, or None.
        damping: CSR value array of -df/dv over the unknowns, or None (no velocity-dependent effect).
        strain_energy: elastic energy of all bodies [J].
        combined: CSR value array of a K + b D (+ c M) for the tangent_weights (a, b[, c])
            Scene.evaluate was given (stiffness and damping are then None), else None.
    """

    residual: np.ndarray
    stiffness: np.ndarray | None
    damping: np.ndarray | None
    strain_energy: float
    combined: np.ndarray | None = None

    @property
    def tangent(self) -> np.ndarray | None:
        return self.stiffness


class Scene:
    """Bodies + effects + supports + ties.

    Args:
        bodies: Plate, ReferenceNode and PointMass instances, each appearing once.
        effects: Effect instances; only these are ever evaluated.
        supports: Support instances (Clamp, Pin, Fix, Prescribe) on plates.
        ties: Tie instances (plate node sets to reference nodes).
    """

    def __init__(self, bodies, effects=(), supports=(), ties=()):
        self.bodies = list(bodies)
        if not self.bodies:
            raise ValueError("a scene needs at least one body")
        if len({id(b) for b in self.bodies}) != len(self.bodies):
            raise ValueError("a body appears twice in the scene")
        self.effects = list(effects)
        for eff in self.effects:
            if not isinstance(eff, Effect):
                raise TypeError(f"effects must be Effect instances, got {type(eff).__name__}")
        self.supports = list(supports)
        self.ties = list(ties)
        self._offsets: dict[int, int] = {}
        offset = 0
        for body in self.bodies:
            self._offsets[id(body)] = offset
            offset += body.n_coordinates
        self.n_coordinates = offset
        for eff in self.effects:
            for body in getattr(eff, "bodies", [getattr(eff, "body", None)]):
                if body is not None and id(body) not in self._offsets:
                    raise ValueError(f"effect {eff.name!r} acts on a body that is not in the scene")
        self.reference = np.concatenate([b.reference_coordinates() for b in self.bodies])

        self._build_prescriptions()
        free = np.ones(self.n_coordinates, dtype=bool)
        free[self.prescribed] = False
        self.unknowns = np.flatnonzero(free)
        self.constraints = self._build_constraints()
        self.n_multipliers = int(sum(c.n_equations for c in self.constraints))
        n_u = self.unknowns.size
        # Extended index: global coordinates, then one slot per constraint equation (multipliers).
        self.reduced_index = np.full(self.n_coordinates + self.n_multipliers, -1, dtype=np.int64)
        self.reduced_index[self.unknowns] = np.arange(n_u)
        self.reduced_index[self.n_coordinates :] = n_u + np.arange(self.n_multipliers)

        self._internal = [(b, b.element_coordinates + self.offset(b)) for b in self.bodies if getattr(b, "has_internal_forces", True)]
        # An effect's coupling is a list of (m, k) block arrays (point sets of different widths);
        # its evaluate then returns one (K, D) pair per array.
        self._effect_couplings = []
        for eff in self.effects:
            c = eff.coupling(self)
            if c is not None:
                self._effect_couplings.extend((eff, k, arr) for k, arr in enumerate(c))
        self.history_effects = [eff for eff in self.effects if isinstance(eff, HistoryEffect)]
        # Plate damping that a plate's own kernels take over (Effect.body_damping_moduli): its force
        # joins the elastic force pass, and in a weighted tangent its velocity tangent joins the
        # elastic tangent pass. body id -> summed moduli, and the ids of the effects so folded.
        self._body_damping: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._folded_effects: set[int] = set()
        internal_ids = {id(b) for b, _ in self._internal}
        for eff in self.effects:
            folded = eff.body_damping_moduli()
            if folded is not None and id(folded[0]) in internal_ids:
                body, Dm, Db = folded
                if id(body) in self._body_damping:
                    Dm0, Db0 = self._body_damping[id(body)]
                    Dm, Db = Dm0 + Dm, Db0 + Db
                self._body_damping[id(body)] = (Dm, Db)
                self._folded_effects.add(id(eff))
        mass_blocks = []
        for b in self.bodies:
            idx, vals = b.mass_blocks()
            mass_blocks.append((idx + self.offset(b), vals))
        row = self.n_coordinates
        constraint_blocks = []
        for c in self.constraints:
            constraint_blocks.append(np.concatenate([c.dofs, row + np.arange(c.n_equations)])[None, :])
            row += c.n_equations
        blocks = (
            [d for _, d in self._internal]
            + [i for i, _ in mass_blocks]
            + [c for _, _, c in self._effect_couplings]
            + constraint_blocks
        )
        self.pattern = SparsePattern(self.reduced_index, blocks)
        pos = iter(self.pattern.positions)
        self._internal_positions = [next(pos) for _ in self._internal]
        mass_positions = [next(pos) for _ in mass_blocks]
        self._effect_positions = [(eff, k, next(pos)) for eff, k, _ in self._effect_couplings]
        self._constraint_positions = [next(pos) for _ in self.constraints]
        # Per constraint: are its coordinates distinct (then C_q^T lam adds by plain indexing), and
        # the constant Newton-matrix block of a linear one (its Hessian is zero).
        self._constraint_unique_dofs = [np.unique(c.dofs).size == c.dofs.size for c in self.constraints]
        self._constraint_blocks = []
        for c in self.constraints:
            blk = None
            if type(c) is LinearConstraint:
                k, n = c.dofs.size, c.n_equations
                blk = np.zeros((1, k + n, k + n))
                blk[0, :k, k:] = c.A.T
                blk[0, k:, :k] = c.A
            self._constraint_blocks.append(blk)

        # Constant mass: global CSR (inertial forces on every coordinate, reactions included) and
        # its values on the unknowns' pattern (the Newton matrix).
        self.mass_data = self.pattern.new_data()
        rows, cols, vals = [], [], []
        for (idx, v), p in zip(mass_blocks, mass_positions):
            scatter_blocks(v, p, self.mass_data)
            rows.append(np.broadcast_to(idx[:, :, None], v.shape).ravel())
            cols.append(np.broadcast_to(idx[:, None, :], v.shape).ravel())
            vals.append(v.ravel())
        self.mass_matrix = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(self.n_coordinates,) * 2
        )
        # A plate's mass blocks are full 27 x 27 but couple only equal components (M = M_s x I_3):
        # two thirds of their entries are exact zeros, which every M v would multiply through.
        self.mass_matrix.eliminate_zeros()
        # Effects that add inertia (a fluid's added mass): the bodies' constant mass is kept apart
        # and the effects' blocks are added to it at the start of each step (refresh_mass).
        self.mass_effects = [eff for eff in self.effects if eff.adds_mass]
        self._body_mass = (self.mass_data.copy(), self.mass_matrix.copy()) if self.mass_effects else None
        self._build_force_terms()

    def _build_force_terms(self) -> None:
        """The compiled force terms of the bodies and the listed (not folded) effects, in the
        scene's order of the sums, or None if one of them has none (then the Python loop)."""
        self._terms = None
        terms, owners, bindings = [], [], []
        for (body, dofs), pos in zip(self._internal, self._internal_positions):
            make = getattr(body, "force_term", None)
            if make is None:
                return
            terms.append(make(dofs, pos, self._body_damping.get(id(body))))
            owners.append(body)
        self._body_terms = len(terms)
        for eff in self.effects:
            if id(eff) in self._folded_effects:
                continue
            term = eff.compiled_term(self)
            if term is None:
                return
            group = term if isinstance(term, list) else [term]
            if type(eff).bind_term is not Effect.bind_term:  # the others' terms never change
                bindings.append((eff, term, len(terms), len(terms) + len(group)))
            terms.extend(group)
            owners.extend([eff] * len(group))
        if not terms:  # nothing to evaluate (numba unrolls no empty tuple): one term that adds nothing
            terms, owners = [ConstantForce(np.zeros(0, dtype=np.int64), np.zeros(0))], [None]
        self._terms, self._term_owners, self._term_bindings = tuple(terms), owners, bindings
        self._applied = np.zeros(self.n_coordinates)
        self._zero_velocities = np.zeros(self.n_coordinates)
        self._no_values = np.zeros(0)
        self._scene_pass = CompiledCall(scene_pass)

    @property
    def compiled(self) -> bool:
        """Whether the scene's forces are evaluated by the compiled pass over its force terms."""
        return self._terms is not None

    def force_terms(self, extras: dict | None) -> tuple:
        """The compiled force terms bound to the state's extras (Effect.bind_term), in the order
        of the sums; only for a compiled scene."""
        terms = self._terms
        for eff, term, start, stop in self._term_bindings:
            bound = eff.bind_term(term, extras)
            if bound is not term:
                group = tuple(bound) if isinstance(bound, list) else (bound,)
                terms = terms[:start] + group + terms[stop:]
        return terms

    def raise_term_failure(self, index: int, terms: tuple) -> None:
        """Raise the typed error of the force term that failed in a compiled pass (its owner's
        term_failure), e.g. the plate element that folded."""
        self._term_owners[index].term_failure(terms[index])
        raise PhysicsError(f"the compiled force term {index} of {self._term_owners[index]!r} failed without an error of its own")

    # ---- layout ---------------------------------------------------------------------------
    def offset(self, body) -> int:
        try:
            return self._offsets[id(body)]
        except KeyError:
            raise ValueError(f"body {getattr(body, 'name', body)!r} is not in this scene") from None

    def body_slice(self, body) -> slice:
        off = self.offset(body)
        return slice(off, off + body.n_coordinates)

    @property
    def n_unknowns(self) -> int:
        return int(self.unknowns.size)

    # ---- prescribed coordinates -------------------------------------------------------------
    def _build_prescriptions(self) -> None:
        """Collect supports (constant), driven nodes (pose) and ties to driven nodes (T e_R)."""
        const_idx, const_val = [], []
        for sup in self.supports:
            if not isinstance(sup, Support):
                raise TypeError(f"supports must be Support instances, got {type(sup).__name__}")
            off = self.offset(sup.body)
            const_idx.append(off + sup.local_coordinates)
            const_val.append(sup.target(self.reference[off : off + sup.body.n_coordinates]))
        self._driven_nodes = [b for b in self.bodies if getattr(b, "driven", False)]
        self._driven_ties = []
        self._free_ties = []
        for tie in self.ties:
            if not isinstance(tie, Tie):
                raise TypeError(f"ties must be Tie instances, got {type(tie).__name__}")
            (self._driven_ties if tie.node.driven else self._free_ties).append(tie)
        if const_idx:
            idx = np.concatenate(const_idx)
            val = np.concatenate(const_val)
            order = np.argsort(idx, kind="stable")
            idx, val = idx[order], val[order]
            same = np.flatnonzero(idx[1:] == idx[:-1])
            clash = same[np.abs(val[same + 1] - val[same]) > 1e-12 * (1.0 + np.abs(val[same]))]
            if clash.size:
                g = int(idx[clash[0]])
                raise ConstraintConflictError(
                    f"conflicting supports: global coordinate {g} is prescribed both {val[clash[0]]:.6g} and {val[clash[0] + 1]:.6g}"
                )
            keep = np.ones(idx.size, dtype=bool)
            keep[same + 1] = False
            idx, val = idx[keep], val[keep]
        else:
            idx, val = np.zeros(0, dtype=np.int64), np.zeros(0)
        self._support_indices, self._support_values = idx, val
        driven_parts = [self.offset(b) + np.arange(b.n_coordinates) for b in self._driven_nodes]
        driven_parts += [self.offset(t.plate) + t.local_plate_coordinates.ravel() for t in self._driven_ties]
        driven = np.concatenate(driven_parts) if driven_parts else np.zeros(0, dtype=np.int64)
        if np.unique(driven).size != driven.size or np.intersect1d(driven, idx).size:
            dup = np.intersect1d(driven, idx)
            first = int(dup[0]) if dup.size else int(driven[np.flatnonzero(np.diff(np.sort(driven)) == 0)[0]])
            raise ConstraintConflictError(f"global coordinate {first} is prescribed twice (a support or two ties on a driven coordinate)")
        self._driven_indices = driven
        all_idx = np.concatenate([idx, driven])
        self._prescribed_order = np.argsort(all_idx, kind="stable")
        self.prescribed = all_idx[self._prescribed_order]
        # Layout of prescribed_motion's (3, n) rows [q; v; a] before the reordering: supports
        # (constant), then each driven node's pose, then the driven ties' T e, one compiled pass
        # (ties.tied_motion) per group of ties with the same T shape.
        n_sup = idx.size
        self._support_motion = np.zeros((3, n_sup))
        self._support_motion[0] = val
        col = n_sup
        node_index = {id(b): k for k, b in enumerate(self._driven_nodes)}
        self._driven_node_columns = []
        for b in self._driven_nodes:
            self._driven_node_columns.append(slice(col, col + b.n_coordinates))
            col += b.n_coordinates
        # Driven nodes whose poses are members of one PoseGroup are asked together, once per time:
        # per group (group, its driven nodes, their member indices, block), block the slice of
        # columns its members fill in node order when they are consecutive and of one width (the
        # fin's rays: one assignment), else None. _pose_source[k]: (group number, member index)
        # of driven node k, or (-1, -1) for a node with its own pose callable.
        pose_groups: dict = {}
        self._single_pose_nodes = []
        for k, b in enumerate(self._driven_nodes):
            if isinstance(b.pose, GroupPose):
                pose_groups.setdefault(id(b.pose.group), (b.pose.group, [], []))
                pose_groups[id(b.pose.group)][1].append(k)
                pose_groups[id(b.pose.group)][2].append(b.pose.index)
            else:
                self._single_pose_nodes.append(k)
        self._pose_groups = []
        self._pose_source = [(-1, -1)] * len(self._driven_nodes)
        for number, (group, nodes, members) in enumerate(pose_groups.values()):
            spans = [self._driven_node_columns[k] for k in nodes]
            consecutive = all(a.stop == b.start for a, b in zip(spans, spans[1:])) and len({sp.stop - sp.start for sp in spans}) == 1
            block = slice(spans[0].start, spans[-1].stop) if consecutive else None
            self._pose_groups.append((group, nodes, np.array(members), block))
            for k, i in zip(nodes, members):
                self._pose_source[k] = (number, i)
        groups: dict = {}
        for tie in self._driven_ties:
            n_rows = tie.T.shape[0] * tie.T.shape[1]
            g = groups.setdefault(tie.T.shape[1:], ([], [], []))
            g[0].append(tie.T)
            g[1].append(np.full(tie.T.shape[0], node_index[id(tie.node)]))
            g[2].append(np.arange(col, col + n_rows))
            col += n_rows
        self._driven_tie_groups = []
        for T, nodes, cols in groups.values():
            nodes, cols = np.concatenate(nodes), np.concatenate(cols)
            used, rows = np.unique(nodes, return_inverse=True)
            contiguous = bool(np.all(np.diff(cols) == 1))
            # The reference nodes' poses come from one group's array when they all belong to it.
            sources = {self._pose_source[k][0] for k in used}
            source = None
            if len(sources) == 1 and -1 not in sources:
                source = (sources.pop(), np.array([self._pose_source[k][1] for k in used]))
            self._driven_tie_groups.append((np.concatenate(T), used, rows, slice(cols[0], cols[-1] + 1) if contiguous else cols, source))

    def prescribed_motion(self, t: float, extras: dict | None):
        """(q, v, a) of the prescribed coordinates (ordered as `self.prescribed`) at time t."""
        if not self._driven_nodes:
            motion = self._support_motion[:, self._prescribed_order]  # constant: supports only
            return motion[0], motion[1], motion[2]
        extras = extras or {}
        motion = np.empty((3, self._prescribed_order.size))
        motion[:, : self._support_motion.shape[1]] = self._support_motion
        group_poses = []  # (members, 3, n) [e; e_dot; e_ddot] of each group's nodes
        for group, nodes, members, block in self._pose_groups:
            P = group.poses(t, extras)
            group_poses.append(P)
            if block is not None:
                motion[:, block] = P[members].transpose(1, 0, 2).reshape(3, -1)
            else:
                for k, i in zip(nodes, members):
                    motion[:, self._driven_node_columns[k]] = P[i]
        single = {}
        for k in self._single_pose_nodes:
            node = self._driven_nodes[k]
            pose = np.empty((3, node.n_coordinates))
            pose[0], pose[1], pose[2] = node.pose(t, extras)
            single[k] = pose
            motion[:, self._driven_node_columns[k]] = pose

        def pose_of(k):
            number, i = self._pose_source[k]
            return single[k] if number < 0 else group_poses[number][i]

        for T, nodes, rows, cols, source in self._driven_tie_groups:
            # q_k = T_k e_R for every tied coordinate, q, v and a at once: (rows, 3, slots) -> (3, cols).
            E = group_poses[source[0]][source[1]] if source is not None else np.stack([pose_of(k) for k in nodes])
            if isinstance(cols, slice):
                tied_motion(T, E, rows, motion[:, cols])
            else:
                out = np.empty((3, cols.size))
                tied_motion(T, E, rows, out)
                motion[:, cols] = out
        motion = motion[:, self._prescribed_order]
        return motion[0], motion[1], motion[2]

    def static_targets(self, t: float = 0.0, extras: dict | None = None) -> np.ndarray:
        return self.prescribed_motion(t, extras)[0]

    def _support_positions(self):
        """(support, positions of its coordinates in `prescribed`) for every support."""
        return [(sup, np.searchsorted(self.prescribed, self.offset(sup.body) + sup.local_coordinates)) for sup in self.supports]

    def static_prescribed(self, load_factor: float, start: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Values of the prescribed coordinates (ordered as `prescribed`) at a static load factor:
        linear from `start` to `targets`, each support's own path for its coordinates
        (Support.static_values: great circles for whole slopes, rotations for PrescribeRotation)."""
        values = start + load_factor * (targets - start)
        for sup, pos in self._support_positions():
            values[pos] = sup.static_values(load_factor, start[pos], targets[pos])
        return values

    def max_static_step(self, start: np.ndarray, targets: np.ndarray) -> float:
        """The largest static load-factor step the supports allow (Support.max_static_step)."""
        return min((sup.max_static_step(start[pos], targets[pos]) for sup, pos in self._support_positions()), default=np.inf)

    def _build_constraints(self) -> list:
        cons = []
        for b in self.bodies:
            if hasattr(b, "constraints"):
                cons.extend(b.constraints(self.offset(b)))
        for tie in self._free_ties:
            p_off, n_off = self.offset(tie.plate), self.offset(tie.node)
            for i in range(tie.nodes.size):
                plate_dofs = p_off + tie.local_plate_coordinates[i]
                dofs = np.concatenate([plate_dofs, n_off + np.arange(tie.node.n_coordinates)])
                A = np.hstack([np.eye(plate_dofs.size), -tie.T[i]])
                cons.append(LinearConstraint(dofs, A))
        for c in cons:
            if np.intersect1d(c.dofs, self.prescribed).size and not isinstance(c, LinearConstraint):
                raise ConstraintConflictError("a rigidity constraint acts on prescribed coordinates")
        return cons

    # ---- evaluation -----------------------------------------------------------------------
    def refresh_mass(self, ctx: EvaluationContext) -> bool:
        """The mass at ctx: the bodies' constant mass plus every mass effect's blocks
        (Effect.mass_blocks) into mass_data (in place: compiled calls hold it) and mass_matrix.
        Returns whether the scene has mass effects (False: nothing to do, the mass is constant)."""
        if not self.mass_effects:
            return False
        data, matrix = self._body_mass
        self.mass_data[:] = data
        rows, cols, vals = [], [], []
        for eff in self.mass_effects:
            blocks = eff.mass_blocks(ctx)
            if blocks is None:
                continue
            for dofs, block, positions in zip(eff.coupling(self), blocks, self.effect_positions(eff)):
                scatter_blocks(block, positions, self.mass_data)
                rows.append(np.broadcast_to(dofs[:, :, None], block.shape).ravel())
                cols.append(np.broadcast_to(dofs[:, None, :], block.shape).ravel())
                vals.append(block.ravel())
        added = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=matrix.shape) if vals else None
        self.mass_matrix = matrix if added is None else (matrix + added).tocsr()
        return True

    def effect_positions(self, effect) -> list:
        """The pattern positions of each of the effect's tangent block arrays (its couplings)."""
        return [pos for eff, _, pos in self._effect_positions if eff is effect]

    def evaluate(self, ctx: EvaluationContext, want_tangent: bool, tangent_weights: tuple[float, float] | None = None) -> ForceEvaluation:
        """Elastic forces of the bodies plus the listed effects at ctx (see ForceEvaluation).

        tangent_weights: (a > 0, b) or (a > 0, b, c): with want_tangent, form the weighted
        tangent a K + b D (+ c M, M the scene's mass matrix) as ForceEvaluation.combined instead
        of K and D apart, what an integrator's iteration matrix needs; a plate's Kelvin-Voigt
        damping then joins its elastic tangent kernel (one pass).

        Forces and weighted tangents of a compiled scene come from the compiled pass over its
        force terms; unweighted tangents (K and D apart) and the other scenes from the Python loop.
        Both sum in the same order: bodies, then the effects as listed, each effect's force and
        tangent from one evaluation.
        """
        check_finite_coordinates(ctx.q)
        weighted = want_tangent and tangent_weights is not None
        if self._terms is not None and (weighted or not want_tangent):
            return self._evaluate_terms(ctx, want_tangent, tangent_weights)
        return self._evaluate_loop(ctx, want_tangent, tangent_weights)

    def _evaluate_terms(self, ctx: EvaluationContext, want_tangent: bool, tangent_weights) -> ForceEvaluation:
        """Scene.evaluate by the compiled pass (force_terms.scene_pass)."""
        a, b, c = (tuple(tangent_weights) + (0.0,))[:3] if want_tangent else (1.0, 0.0, 0.0)
        if not a > 0.0:  # as Plate.elastic_forces: the kernels read a = 0 as "no stiffness term"
            raise ValueError(f"tangent_weights: the stiffness weight must be > 0, got {a!r}")
        terms = self.force_terms(ctx.extras)
        residual = np.empty(self.n_coordinates)
        combined = np.empty(self.pattern.nnz) if want_tangent else self._no_values
        q = np.ascontiguousarray(ctx.q, dtype=float)
        v = self._zero_velocities if ctx.v is None else np.ascontiguousarray(ctx.v, dtype=float)
        failed = self._scene_pass(
            terms, q, v, float(ctx.t), float(ctx.load_factor), ctx.v is not None, bool(want_tangent), float(a), float(b), float(c),
            self.mass_data, residual, self._applied, combined,
        )
        if failed >= 0:
            self.raise_term_failure(failed, terms)
        energy = 0.0
        for term in terms[: self._body_terms]:
            energy += float(term.energy.sum())
        return ForceEvaluation(residual, None, None, energy, combined if want_tangent else None)

    def _evaluate_loop(self, ctx: EvaluationContext, want_tangent: bool, tangent_weights) -> ForceEvaluation:
        """Scene.evaluate by the Python loop over bodies and effects."""
        weighted = want_tangent and tangent_weights is not None
        a, b, c = (tuple(tangent_weights) + (0.0,))[:3] if weighted else (1.0, 0.0, 0.0)
        residual = np.zeros(self.n_coordinates)
        stiffness = self.pattern.new_data() if want_tangent and not weighted else None
        combined = (c * self.mass_data if c != 0.0 else self.pattern.new_data()) if weighted else None
        damping = None
        energy = 0.0
        for (body, dofs), pos in zip(self._internal, self._internal_positions):
            moduli = self._body_damping.get(id(body)) if ctx.v is not None else None
            viscous = None if moduli is None else (ctx.v, moduli[0], moduli[1])
            if weighted:
                fe, Ke, en = body.elastic_forces(ctx.q, dofs, True, a, None if moduli is None else (b * moduli[0], b * moduli[1]), viscous)
                scatter_blocks(Ke, pos, combined)
            else:
                fe, Ke, en = body.elastic_forces(ctx.q, dofs, want_tangent, viscous=viscous)
                if want_tangent:
                    scatter_blocks(Ke, pos, stiffness)
            scatter_vectors(fe, dofs, residual)
            energy += float(en.sum())
        blocks = {}
        if self.effects:
            applied = np.zeros(self.n_coordinates)
            for eff in self.effects:
                if id(eff) not in self._folded_effects:
                    blocks[id(eff)] = eff.evaluate(ctx, applied, want_tangent)
                elif want_tangent and not weighted:
                    # Folded: its force is in the body's force pass above; its tangent is asked
                    # for alone (the force it adds goes to a discarded vector).
                    blocks[id(eff)] = eff.evaluate(ctx, np.zeros(self.n_coordinates), True)
            residual -= applied
        if want_tangent:
            for eff, k, pos in self._effect_positions:
                if id(eff) not in blocks:
                    continue  # a folded effect in a weighted tangent: in the body's tangent pass
                K, D = blocks[id(eff)][k]
                if weighted:
                    if K is not None:
                        scatter_blocks(K, pos, combined, a)
                    if D is not None:
                        scatter_blocks(D, pos, combined, b)
                    continue
                if K is not None:
                    scatter_blocks(K, pos, stiffness)
                if D is not None:
                    if damping is None:
                        damping = self.pattern.new_data()
                    scatter_blocks(D, pos, damping)
        return ForceEvaluation(residual, stiffness, damping, energy, combined)

    def constraint_terms(self, q: np.ndarray, lam: np.ndarray, t: float, data: np.ndarray | None, hessian_multipliers: np.ndarray | None = None):
        """Constraint values and forces; adds C_q, C_q^T and the multiplier Hessian to `data`.

        Args:
            q: (n_global,) coordinates; lam: (n_multipliers,) multipliers (for C_q^T lam).
            data: Newton-matrix values to add into (pattern.nnz,), or None.
            hessian_multipliers: the multipliers that weigh d(C_q^T lam)/dq in `data` (default lam;
                the integrator passes its scaled multipliers).
        Returns:
            g: (n_multipliers,) C(q); force: (n_global,) C_q^T lam.
        """
        g = np.zeros(self.n_multipliers)
        force = np.zeros(self.n_coordinates)
        row = 0
        for c, unique in zip(self.constraints, self._constraint_unique_dofs):
            n = c.n_equations
            sl = slice(row, row + n)
            g[sl] = c.evaluate(q, t)
            J = c.jacobian(q)
            if unique:
                force[c.dofs] += J.T @ lam[sl]
            else:
                np.add.at(force, c.dofs, J.T @ lam[sl])
            row += n
        if data is not None:
            self.constraint_matrix(q, lam if hessian_multipliers is None else hessian_multipliers, data)
        return g, force

    def constraint_matrix(self, q: np.ndarray, multipliers: np.ndarray, data: np.ndarray) -> None:
        """Add the constraints' Newton-matrix blocks [H C_q^T; C_q 0] to `data` (pattern.nnz,), H the
        multiplier Hessian d(C_q^T multipliers)/dq (what constraint_terms adds when given data)."""
        row = 0
        for c, pos, const in zip(self.constraints, self._constraint_positions, self._constraint_blocks):
            n = c.n_equations
            if const is not None:  # linear: constant C_q, zero Hessian
                scatter_blocks(const, pos, data)
            else:
                k = c.dofs.size
                J = c.jacobian(q)
                blk = np.zeros((1, k + n, k + n))
                blk[0, :k, :k] = c.multiplier_hessian(q, multipliers[row : row + n])
                blk[0, :k, k:] = J.T
                blk[0, k:, :k] = J
                scatter_blocks(blk, pos, data)
            row += n

    def constraint_gamma(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(n_multipliers,) (C_q v)_q v, for consistent initial accelerations."""
        return np.concatenate([c.gamma(q, v) for c in self.constraints]) if self.constraints else np.zeros(0)

    def kinetic_energy(self, v: np.ndarray) -> float:
        """1/2 v^T M v over every coordinate [J]."""
        return 0.5 * float(v @ (self.mass_matrix @ v))

    def with_history(self, ctx: EvaluationContext) -> dict:
        """ctx.extras completed with the initial history of every effect that keeps one (contact
        anchors) and is missing from it; a new dict, the input is not modified."""
        extras = dict(ctx.extras or {})
        for eff in self.history_effects:
            if eff.history_key not in extras:
                extras.update(eff.initial_history(EvaluationContext(self, ctx.q, ctx.v, ctx.t, ctx.load_factor, extras)))
        return extras

    def commit_history(self, ctx: EvaluationContext) -> dict:
        """The extras after a converged step at ctx: each history effect's updated entries."""
        if not self.history_effects:
            return ctx.extras
        extras = dict(ctx.extras or {})
        for eff in self.history_effects:
            extras.update(eff.commit(ctx))
        return extras

    def measurements(self, ctx: EvaluationContext) -> dict:
        """Every listed effect's named measurements, keyed '<effect name>/<quantity>'."""
        out = {}
        for eff in self.effects:
            for key, value in eff.measurements(ctx).items():
                out[f"{eff.name}/{key}"] = value
        return out
