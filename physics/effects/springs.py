"""Linear spring-dampers between a body point and a fixed anchor, or between two body points.

A body point is linear in its body's coordinates, x = S q_body (a plate node's position; a
reference node's point r + u1 r1 + u2 r2 (+ u3 r3); a point mass), so the spring's forces and
tangents need no second derivatives of the kinematics.
"""

from __future__ import annotations

import numpy as np

from physics.effects.base import Effect, EvaluationContext


def point_selector(body, point) -> tuple[np.ndarray, np.ndarray]:
    """(local coordinate indices (k,), S (3, k)) with x = S q[indices] for a point of `body`.

    point: a node index for a plate; body coordinates u (3,) for a reference node; ignored for a
    point mass.
    """
    if hasattr(body, "mesh"):
        node = int(body.check_nodes([point])[0])
        return 9 * node + np.arange(3), np.eye(3)
    if hasattr(body, "point_matrix") and hasattr(body, "n_axes"):
        return np.arange(body.n_coordinates), body.point_matrix(point)
    return np.arange(3), np.eye(3)


class SpringDamper(Effect):
    """f = -(k (L - L0) + c dL/dt) n on point a (and the opposite on point b).

    Args:
        body_a, point_a: the first body and its point (see point_selector).
        stiffness: k [N/m] >= 0; damping: c [N s/m] >= 0.
        body_b, point_b: the second body point, or None for a fixed anchor at `anchor` (3,) [m].
        rest_length: L0 [m]; None: the distance in the reference configuration. L0 = 0 makes it a
            linear (zero-length) spring f = -k d - c d_dot, well defined at d = 0.
        name: label for measurements.
    """

    def __init__(self, body_a, point_a, stiffness, damping=0.0, body_b=None, point_b=None, anchor=None, rest_length=None, name="spring"):
        for pname, value in (("stiffness", stiffness), ("damping", damping)):
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"{pname} must be a finite number >= 0, got {value!r}")
        if (body_b is None) == (anchor is None):
            raise ValueError("give either a second body point (body_b, point_b) or a fixed anchor")
        self.name = name
        self.k, self.c = float(stiffness), float(damping)
        self.body_a, self.point_a = body_a, point_a
        self.body_b, self.point_b = body_b, point_b
        self.bodies = [body_a] + ([body_b] if body_b is not None else [])
        self._ia, self._Sa = point_selector(body_a, point_a)
        if body_b is not None:
            self._ib, self._Sb = point_selector(body_b, point_b)
            self.anchor = None
        else:
            self.anchor = np.asarray(anchor, dtype=float)
            if self.anchor.shape != (3,) or not np.all(np.isfinite(self.anchor)):
                raise ValueError(f"anchor must be a finite 3-vector, got {anchor!r}")
        xa = self._Sa @ body_a.reference_coordinates()[self._ia]
        xb = self.anchor if body_b is None else self._Sb @ body_b.reference_coordinates()[self._ib]
        self.rest_length = float(np.linalg.norm(xa - xb)) if rest_length is None else float(rest_length)
        if not np.isfinite(self.rest_length) or self.rest_length < 0.0:
            raise ValueError(f"rest_length must be a finite number >= 0, got {rest_length!r}")

    def _dofs(self, scene):
        da = scene.offset(self.body_a) + self._ia
        if self.body_b is None:
            return da, self._Sa
        db = scene.offset(self.body_b) + self._ib
        return np.concatenate([da, db]), np.hstack([self._Sa, -self._Sb])

    def _kinematics(self, ctx):
        dofs, S = self._dofs(ctx.scene)
        d = S @ ctx.q[dofs]
        if self.anchor is not None:
            d = d - self.anchor
        dd = S @ ctx.v[dofs] if ctx.v is not None else np.zeros(3)
        return dofs, S, d, dd

    def _force_and_jacobians(self, d, dd):
        """Force on point a, F (3,), and dF/dd, dF/dd_dot (3, 3)."""
        k, c, L0 = self.k, self.c, self.rest_length
        if L0 == 0.0:
            return -k * d - c * dd, -k * np.eye(3), -c * np.eye(3)
        L = float(np.linalg.norm(d))
        if L < 1e-12 * max(1.0, L0):
            raise FloatingPointError("spring of non-zero rest length collapsed to a point")
        n = d / L
        P = np.eye(3) - np.outer(n, n)
        rate = float(n @ dd)
        fs = k * (L - L0) + c * rate
        F = -fs * n
        dF_dd = -(k * np.outer(n, n) + c * np.outer(n, P @ dd) / L + fs * P / L)
        dF_dv = -c * np.outer(n, n)
        return F, dF_dd, dF_dv

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        dofs, S, d, dd = self._kinematics(ctx)
        F, Jd, Jv = self._force_and_jacobians(d, dd)
        np.add.at(f, dofs, S.T @ F)
        if not want_tangent:
            return None
        K = -(S.T @ Jd @ S)[None]
        D = -(S.T @ Jv @ S)[None] if self.c > 0.0 else None
        return [(K, D)]

    def coupling(self, scene):
        return [self._dofs(scene)[0][None, :]]

    def measurements(self, ctx: EvaluationContext) -> dict:
        dofs, S, d, dd = self._kinematics(ctx)
        F, _, _ = self._force_and_jacobians(d, dd)
        L = float(np.linalg.norm(d))
        energy = 0.5 * self.k * (d @ d if self.rest_length == 0.0 else (L - self.rest_length) ** 2)
        power = self.c * float(dd @ dd if self.rest_length == 0.0 else (d @ dd / L) ** 2)
        return {"force": F, "energy": float(energy), "damping_power": power}


class MassDamping(Effect):
    """Mass-proportional (Rayleigh) damping f = -alpha M v on the listed bodies.

    Args:
        bodies: bodies it acts on; alpha: [1/s] >= 0. It damps rigid motion too (like drag).
    """

    name = "mass-damping"

    def __init__(self, bodies, alpha: float):
        self.bodies = list(bodies) if isinstance(bodies, (list, tuple)) else [bodies]
        if not np.isfinite(alpha) or alpha < 0.0:
            raise ValueError(f"alpha must be a finite number >= 0, got {alpha!r}")
        self.alpha = float(alpha)
        self._blocks = [(b, *b.mass_blocks()) for b in self.bodies]

    def _forces(self, ctx):
        for b, idx, vals in self._blocks:
            dofs = ctx.scene.offset(b) + idx
            yield dofs, -self.alpha * np.einsum("eij,ej->ei", vals, ctx.v[dofs])

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        if ctx.v is not None:
            for dofs, fe in self._forces(ctx):
                np.add.at(f, dofs, fe)
        if not want_tangent:
            return None
        return [(None, self.velocity_tangent())]

    def coupling(self, scene):
        blocks = [scene.offset(b) + idx for b, idx, _ in self._blocks]
        width = max(b.shape[1] for b in blocks)
        # Pad to one width with repeats of the first index is not allowed (it would double count);
        # bodies of different block widths get one coupling array per width instead.
        if any(b.shape[1] != width for b in blocks):
            raise ValueError("MassDamping: give bodies of one kind per effect (plates, or rigid bodies)")
        return [np.vstack(blocks)]

    def velocity_tangent(self) -> np.ndarray:
        """(m, k, k) the blocks of alpha M matching `coupling` (constant)."""
        return self.alpha * np.concatenate([vals for _, _, vals in self._blocks])

    def measurements(self, ctx: EvaluationContext) -> dict:
        if ctx.v is None:
            return {"power": 0.0}
        power = 0.0
        for dofs, fe in self._forces(ctx):
            power -= float(np.sum(fe * ctx.v[dofs]))
        return {"power": power}
