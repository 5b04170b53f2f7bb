"""A scene: bodies, the effects acting on them, and the supports that hold some coordinates.

The scene owns the global coordinate layout (bodies in order, each a contiguous slice), the split
into unknowns and prescribed coordinates, and the sparse pattern of the Newton matrix, all built
once here. It evaluates the elastic forces of its bodies plus exactly the effects it lists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physics.boundary import Support
from physics.effects.base import Effect, EvaluationContext
from physics.errors import NonFiniteStateError, PhysicsError
from physics.solvers.sparse import SparsePattern, scatter_blocks, scatter_vectors


class ConstraintConflictError(PhysicsError, ValueError):
    """Two supports prescribe different values for the same coordinate."""


@dataclass
class ForceEvaluation:
    """Residual forces of a scene at one state.

    Attributes:
        residual: (n_global,) internal minus applied generalised forces, Q_int - f [N, N m].
        tangent: CSR value array (pattern.nnz,) of d(Q_int - f)/dq over the unknowns, or None.
        strain_energy: elastic energy of all bodies [J].
    """

    residual: np.ndarray
    tangent: np.ndarray | None
    strain_energy: float


class Scene:
    """Bodies + effects + supports.

    Args:
        bodies: plates (later: reference nodes), each appearing once.
        effects: Effect instances; only these are ever evaluated.
        supports: Support instances (Clamp, Pin, Fix, Prescribe) on the bodies.
    """

    def __init__(self, bodies, effects=(), supports=()):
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
        self.prescribed, self.prescribed_target = self._collect_supports()
        free = np.ones(self.n_coordinates, dtype=bool)
        free[self.prescribed] = False
        self.unknowns = np.flatnonzero(free)
        self.reduced_index = np.full(self.n_coordinates, -1, dtype=np.int64)
        self.reduced_index[self.unknowns] = np.arange(self.unknowns.size)

        self._element_dofs = [b.element_coordinates + self.offset(b) for b in self.bodies]
        self._effect_couplings = [(eff, eff.coupling(self)) for eff in self.effects]
        blocks = list(self._element_dofs) + [c for _, c in self._effect_couplings if c is not None]
        self.pattern = SparsePattern(self.reduced_index, blocks)
        self._element_positions = self.pattern.positions[: len(self.bodies)]
        self._effect_positions = iter(self.pattern.positions[len(self.bodies) :])
        self._effect_positions = [
            (eff, next(self._effect_positions)) for eff, c in self._effect_couplings if c is not None
        ]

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

    def _collect_supports(self):
        idx_parts, val_parts = [], []
        for sup in self.supports:
            if not isinstance(sup, Support):
                raise TypeError(f"supports must be Support instances, got {type(sup).__name__}")
            off = self.offset(sup.body)
            ref_local = self.reference[off : off + sup.body.n_coordinates]
            idx_parts.append(off + sup.local_coordinates)
            val_parts.append(sup.target(ref_local))
        if not idx_parts:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        idx = np.concatenate(idx_parts)
        val = np.concatenate(val_parts)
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
        return idx[keep], val[keep]

    # ---- evaluation -----------------------------------------------------------------------
    def evaluate(self, ctx: EvaluationContext, want_tangent: bool) -> ForceEvaluation:
        """Elastic forces of the bodies plus the listed effects at ctx.q (see ForceEvaluation)."""
        if not np.all(np.isfinite(ctx.q)):
            raise NonFiniteStateError(f"coordinates contain NaN or Inf (first at index {int(np.flatnonzero(~np.isfinite(ctx.q))[0])})")
        residual = np.zeros(self.n_coordinates)
        data = self.pattern.new_data() if want_tangent else None
        energy = 0.0
        for body, dofs, pos in zip(self.bodies, self._element_dofs, self._element_positions):
            fe, Ke, en = body.elastic_forces(ctx.q, dofs, want_tangent)
            scatter_vectors(fe, dofs, residual)
            if want_tangent:
                scatter_blocks(Ke, pos, data)
            energy += float(en.sum())
        applied = np.zeros(self.n_coordinates)
        for eff in self.effects:
            eff.add_force(ctx, applied)
        residual -= applied
        if want_tangent:
            for eff, pos in self._effect_positions:
                scatter_blocks(eff.tangent_blocks(ctx), pos, data)
        return ForceEvaluation(residual, data, energy)
