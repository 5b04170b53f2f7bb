"""Soft soil under a body: a nonlinear pressure-sinkage ground that keeps a permanent sinkage.

Bekker's pressure-sinkage law for the loading of soft soil, p = k z^n (z the sinkage below the
undisturbed surface [m], k [Pa/m^n], n >= 1), with an elastic unloading branch that is stiffer,
as measured on soils (Wong, Theory of Ground Vehicles, 4th ed., 2008, ch. 2: unloading and
reloading follow a nearly linear line of slope k_u):

    z >= z_max (loading):            p = k z^n,                        dp/dz = n k z^(n-1)
    z <  z_max (unloading/reloading): p = max(0, k z_max^n - k_u (z_max - z)),  dp/dz = k_u or 0

z_max is the deepest sinkage each point has reached: the soil's state, kept in the state's extras
(a HistoryEffect), so snapshots restore it exactly. Unloaded completely, a point leaves a rut of
depth z_max - k z_max^n / k_u. The pressure acts upward on each slave point over its tributary
area (the surface is horizontal, z = level), with an optional damping c_s (-z_dot) that never
pulls. There is no friction: this is the normal law of a soft ground; a crawling fin on soil would
need it combined with the friction law, which is left for later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from physics.effects.base import Effect, EvaluationContext


@dataclass(frozen=True)
class BekkerSoil:
    """modulus k [Pa/m^n] > 0, exponent n >= 1, unloading_stiffness k_u [Pa/m] > 0 (the elastic
    unloading slope; stiffer than the loading law's slope where it is used), damping c_s
    [Pa s/m] >= 0 (per unit area, on the sinkage rate)."""

    modulus: float
    exponent: float = 1.0
    unloading_stiffness: float = 1e7
    damping: float = 0.0

    def __post_init__(self) -> None:
        for name, low, strict in (("modulus", 0.0, True), ("exponent", 1.0, False), ("unloading_stiffness", 0.0, True), ("damping", 0.0, False)):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < low or (strict and value == low):
                raise ValueError(f"{name} must be a finite number {'>' if strict else '>='} {low:g}, got {value!r}")

    def pressure(self, z: np.ndarray, z_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p, dp/dz) [Pa, Pa/m] at sinkages z (P,) for deepest sinkages z_max (P,) [m]."""
        z = np.asarray(z, dtype=float)
        loading = z >= z_max
        zl = np.maximum(z, 0.0)
        p_load = self.modulus * zl**self.exponent
        slope_load = self.exponent * self.modulus * zl ** (self.exponent - 1.0) * (z > 0.0)
        p_el = self.modulus * np.maximum(z_max, 0.0) ** self.exponent - self.unloading_stiffness * (z_max - z)
        p = np.where(loading, p_load, np.maximum(p_el, 0.0))
        slope = np.where(loading, slope_load, np.where(p_el > 0.0, self.unloading_stiffness, 0.0))
        return np.where(z > 0.0, p, 0.0), np.where(z > 0.0, slope, 0.0)

    def rut_depth(self, z_max: float) -> float:
        """The permanent sinkage [m] a point keeps once unloaded after reaching z_max."""
        return max(0.0, z_max - self.modulus * z_max**self.exponent / self.unloading_stiffness)


@dataclass(frozen=True)
class SoilHistory:
    """The soil's state under the points: max_sinkage (P,) [m], the deepest each has reached."""

    max_sinkage: np.ndarray


class SoftGroundContact(Effect):
    """A horizontal soft ground z = level under slave points (physics.effects.contact.SlavePoints,
    e.g. plate_nodes(plate)) with the BekkerSoil pressure-sinkage law (module docstring). The
    history (deepest sinkage per point) lives in extras["soil/<name>"]."""

    def __init__(self, slaves, soil: BekkerSoil, level: float = 0.0, name: str = "soil"):
        if not isinstance(soil, BekkerSoil):
            raise TypeError(f"soil must be a BekkerSoil, got {type(soil).__name__}")
        if not math.isfinite(level):
            raise ValueError(f"level must be finite, got {level!r}")
        self.slaves = slaves
        self.soil = soil
        self.level = float(level)
        self.name = name
        self.history_key = f"soil/{name}"
        self.bodies = [slaves.body]

    def _dofs(self, scene) -> np.ndarray:
        """(P, 3B) global coordinate indices of each point's blocks."""
        s = self.slaves
        base = scene.offset(s.body) + s.blocks
        return (base[:, :, None] + np.arange(3)[None, None, :]).reshape(s.n_points, -1).astype(np.int64)

    def coupling(self, scene):
        return [self._dofs(scene)]

    def _sinkage(self, ctx: EvaluationContext):
        """(dofs (P, 3B), sinkage z (P,) [m], its rate (P,) [m/s]) at ctx."""
        dofs = self._dofs(ctx.scene)
        s = self.slaves
        B = s.weights.shape[1]
        zc = dofs.reshape(s.n_points, B, 3)[:, :, 2]  # the z coordinate of each block
        height = np.sum(s.weights * ctx.q[zc], axis=1) - s.offsets
        rate = np.sum(s.weights * ctx.v[zc], axis=1) if ctx.v is not None else np.zeros(s.n_points)
        return dofs, self.level - height, -rate

    def _history(self, extras) -> SoilHistory:
        h = (extras or {}).get(self.history_key)
        if h is None:
            raise KeyError(f"the state has no soil history {self.history_key!r}: build states with the scene's integrator or Scene.with_history")
        return h

    def _forces(self, ctx: EvaluationContext):
        """(dofs, vertical force per point (P,) [N], d f/d z (P,) [N/m], d f/d z_dot (P,) [N s/m])."""
        dofs, z, zdot = self._sinkage(ctx)
        p, slope = self.soil.pressure(z, self._history(ctx.extras).max_sinkage)
        area = self.slaves.areas
        damped = np.where(p > 0.0, self.soil.damping * zdot, 0.0)
        total = p + damped
        pulls = total < 0.0  # the damper never pulls the body into the soil
        force = np.where(pulls, 0.0, total) * area
        return dofs, force, np.where(pulls, 0.0, slope) * area, np.where(pulls | (p <= 0.0), 0.0, self.soil.damping) * area

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """Add the soil's upward forces to f; with want_tangent return [(K, D)], (P, 3B, 3B)
        blocks of -df/dq and -df/dv (f_z depends on the point's height only)."""
        dofs, force, df_dz, df_dzdot = self._forces(ctx)
        w = self.slaves.weights  # (P, B)
        B = w.shape[1]
        zcols = dofs.reshape(len(force), B, 3)[:, :, 2]
        np.add.at(f, zcols, w * force[:, None])
        if not want_tangent:
            return None
        P = len(force)
        K = np.zeros((P, 3 * B, 3 * B))
        D = np.zeros((P, 3 * B, 3 * B))
        ww = w[:, :, None] * w[:, None, :]  # (P, B, B)
        # f_z(point) = F(z), z = level - sum_j w_j q_zj + offset: d f_zi / d q_zj = -w_i w_j F'(z),
        # so the blocks of -df/dq are +w_i w_j F'(z) (and of -df/dv, w_i w_j F'(z_dot)).
        K[:, 2::3, 2::3] = ww * df_dz[:, None, None]
        D[:, 2::3, 2::3] = ww * df_dzdot[:, None, None]
        return [(K, D)]

    # ---- history (a HistoryEffect) -----------------------------------------------------------
    def initial_history(self, ctx: EvaluationContext) -> dict:
        """The soil as it is under the start state: each point's deepest sinkage is its current one
        (0 where it is above the surface): a body laid on the soil has pressed it that far."""
        _, z, _ = self._sinkage(ctx)
        return {self.history_key: SoilHistory(np.maximum(z, 0.0))}

    def commit(self, ctx: EvaluationContext) -> dict:
        """The history after a converged step: the deepest sinkage so far."""
        _, z, _ = self._sinkage(ctx)
        h = self._history(ctx.extras)
        return {self.history_key: replace(h, max_sinkage=np.maximum(h.max_sinkage, z))}

    def measurements(self, ctx: EvaluationContext) -> dict:
        """sinkage (P,) [m], max_sinkage (P,) [m], pressure (P,) [Pa], total_force [N] (upward)."""
        _, z, _ = self._sinkage(ctx)
        h = self._history(ctx.extras)
        p, _ = self.soil.pressure(z, h.max_sinkage)
        return {"sinkage": z, "max_sinkage": h.max_sinkage, "pressure": p, "total_force": float(np.sum(p * self.slaves.areas))}
