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
pulls.

Coulomb stick-slip friction (optional, off at mu_s = 0) follows the rigid ground's return map
(physics.effects.friction.point_law, docs/formulation.md eqs. (7.1)-(7.5)) with the soil's force in
place of the penalty: per point, with f_N = (p + c_s z_dot) A >= 0 the normal force above, x_t the
point's horizontal position, a its stick anchor (from the last converged step) and A its area,

    t_tr = -k_T A (x_t - a) - c_T A x_t_dot            (the stick spring and its damper)
    stick if |t_tr| <= mu f_N  (mu = mu_k after a slipping step, else mu_s):  f_T = t_tr
    slip otherwise:                                      f_T = mu_k f_N t_tr / |t_tr|

with the consistent tangent (in slip f_T also depends on the sinkage and its rate through f_N).
After a converged step the anchors move as on the rigid ground (free: to the point, stick: kept,
slip: to where the spring alone carries f_T). The anchors, point states and forces live with the
deepest sinkages in the soil's history. docs/soil.md gives the parameters and what is not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from physics.effects.base import Effect, EvaluationContext
from physics.effects.friction import FREE, SLIP, STICK
from physics.effects.penalty import PenaltyFriction, point_measurements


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
class SoilFriction:
    """Coulomb friction between a body and the soil (the module docstring's law).

    Attributes:
        tangential_stiffness: k_T per unit area [N/m^3] > 0 of the stick spring.
        mu_s, mu_k: static and kinetic coefficients, 0 <= mu_k <= mu_s (mu_k None: mu_s); mu_s = 0
            turns friction off.
        tangential_damping: c_T per unit area [N s/m^3] >= 0 of its damper.
    """

    tangential_stiffness: float
    mu_s: float = 0.0
    mu_k: float | None = None
    tangential_damping: float = 0.0

    def __post_init__(self) -> None:
        # The rigid ground's settings check the same four numbers (and resolve mu_k None), with
        # the same messages; their normal penalty has no part here (nor their k_T None: k_N).
        if self.tangential_stiffness is None:
            raise ValueError("tangential_stiffness must be a finite number > 0, got None")
        checked = PenaltyFriction(tangential_stiffness=self.tangential_stiffness, mu_s=self.mu_s, mu_k=self.mu_k, tangential_damping=self.tangential_damping)
        for name in ("mu_s", "mu_k", "tangential_stiffness", "tangential_damping"):
            object.__setattr__(self, name, getattr(checked, name))

    @property
    def active(self) -> bool:
        """Whether there is any friction (mu_s > 0)."""
        return self.mu_s > 0.0


@dataclass(frozen=True)
class SoilHistory:
    """The soil's state under the points after a converged step; arrays are never modified in place.

    Attributes:
        max_sinkage: (P,) the deepest sinkage each point has reached [m].
        anchor: (P, 2) the stick anchors (x, y) on the soil surface [m].
        state: (P,) FREE / STICK / SLIP (0 / 1 / 2); without friction a loaded point slips (f_T = 0).
        normal_force, friction_force: (P, 3) the soil's forces on the points at that step [N].
    """

    max_sinkage: np.ndarray
    anchor: np.ndarray
    state: np.ndarray
    normal_force: np.ndarray
    friction_force: np.ndarray


class _FrictionLaw(NamedTuple):
    """The friction law evaluated at every point (SoftGroundContact._friction).

    Attributes:
        state: (P,) FREE / STICK / SLIP.
        force: (P, 2) horizontal friction force [N].
        positions: (P, 2) the points' horizontal positions [m].
        d_dxy, d_dvxy: (P, 2, 2) its derivatives by the point's horizontal position [N/m] and
            velocity [N s/m].
        d_dz, d_dvz: (P, 2) its derivatives by the point's height [N/m] and vertical velocity [N s/m].
    """

    state: np.ndarray
    force: np.ndarray
    positions: np.ndarray
    d_dxy: np.ndarray
    d_dvxy: np.ndarray
    d_dz: np.ndarray
    d_dvz: np.ndarray


class SoftGroundContact(Effect):
    """A horizontal soft ground z = level under slave points (physics.effects.contact.SlavePoints,
    e.g. plate_nodes(plate)) with the BekkerSoil pressure-sinkage law and optional Coulomb friction
    (module docstring). The history (deepest sinkages, stick anchors, point states and forces)
    lives in extras["soil/<name>"].

    Args:
        slaves: the SlavePoints on the soil.
        soil: the BekkerSoil.
        level: height of the undisturbed surface [m].
        name: label of the effect and of its history.
        mu_s, mu_k: friction coefficients (default 0: no friction; mu_k None: mu_s).
        tangential_stiffness: k_T per unit area [N/m^3] of the stick spring; None: the soil's
            unloading stiffness k_u, its elastic stiffness (docs/soil.md says why).
        tangential_damping: c_T per unit area [N s/m^3] of the stick spring's damper.
    """

    def __init__(self, slaves, soil: BekkerSoil, level: float = 0.0, name: str = "soil", mu_s: float = 0.0, mu_k: float | None = None, tangential_stiffness: float | None = None, tangential_damping: float = 0.0):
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
        stiffness = soil.unloading_stiffness if tangential_stiffness is None else tangential_stiffness
        self.friction = SoilFriction(stiffness, mu_s, mu_k, tangential_damping)

    mu_s = property(lambda self: self.friction.mu_s)
    mu_k = property(lambda self: self.friction.mu_k)
    tangential_stiffness = property(lambda self: self.friction.tangential_stiffness)
    tangential_damping = property(lambda self: self.friction.tangential_damping)

    def with_friction(self, mu_s: float, mu_k: float | None = None) -> None:
        """Change the friction coefficients in place (per episode); the stick spring is unchanged."""
        self.friction = replace(self.friction, mu_s=mu_s, mu_k=mu_s if mu_k is None else mu_k)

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

    def _forces(self, ctx: EvaluationContext, history: SoilHistory):
        """(dofs, vertical force per point (P,) [N], d f/d z (P,) [N/m], d f/d z_dot (P,) [N s/m])."""
        dofs, z, zdot = self._sinkage(ctx)
        p, slope = self.soil.pressure(z, history.max_sinkage)
        area = self.slaves.areas
        damped = np.where(p > 0.0, self.soil.damping * zdot, 0.0)
        total = p + damped
        pulls = total < 0.0  # the damper never pulls the body into the soil
        force = np.where(pulls, 0.0, total) * area
        return dofs, force, np.where(pulls, 0.0, slope) * area, np.where(pulls | (p <= 0.0), 0.0, self.soil.damping) * area

    def _friction(self, ctx: EvaluationContext, history: SoilHistory, dofs, normal, dn_dz, dn_dzdot) -> _FrictionLaw:
        """The return map of every point (module docstring) from its normal force `normal` (P,)
        [N] and that force's derivatives by the sinkage (P,) [N/m] and its rate (P,) [N s/m]."""
        s = self.slaves
        P, B = s.weights.shape
        blocks = dofs.reshape(P, B, 3)
        x = np.einsum("pb,pbc->pc", s.weights, ctx.q[blocks[:, :, :2]])
        xdot = np.einsum("pb,pbc->pc", s.weights, ctx.v[blocks[:, :, :2]]) if ctx.v is not None else np.zeros((P, 2))
        fr = self.friction
        k_t = fr.tangential_stiffness * s.areas
        c_t = fr.tangential_damping * s.areas
        trial = -k_t[:, None] * (x - history.anchor) - c_t[:, None] * xdot
        size = np.sqrt(np.einsum("pc,pc->p", trial, trial))
        threshold = np.where(history.state == SLIP, fr.mu_k, fr.mu_s) * normal
        loaded = normal > 0.0
        stick = loaded & (size <= threshold)
        slip = loaded & ~stick
        state = np.where(stick, STICK, np.where(slip, SLIP, FREE)).astype(np.int64)
        # Sliding: f_T = mu_k f_N t_hat; its derivative by the trial force is (mu_k f_N / |t|)(I - t_hat t_hat^T).
        direction = np.where(slip[:, None], trial / np.where(slip, size, 1.0)[:, None], 0.0)
        ratio = np.where(slip, fr.mu_k * normal / np.where(slip, size, 1.0), 0.0)
        force = np.where(stick[:, None], trial, 0.0) + (fr.mu_k * normal)[:, None] * direction
        eye = np.eye(2)
        gain = np.where(stick, 1.0, ratio)[:, None, None] * (eye - direction[:, :, None] * direction[:, None, :])
        # The sinkage falls as the point rises (z = level - height), so d f_N / d height = -d f_N / d z.
        return _FrictionLaw(
            state, force, x,
            -k_t[:, None, None] * gain, -c_t[:, None, None] * gain,
            -(fr.mu_k * dn_dz)[:, None] * direction, -(fr.mu_k * dn_dzdot)[:, None] * direction,
        )

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """Add the soil's upward forces (and with friction the horizontal ones) to f; with
        want_tangent return [(K, D)], (P, 3B, 3B) blocks of -df/dq and -df/dv."""
        history = self._history(ctx.extras)
        dofs, force, df_dz, df_dzdot = self._forces(ctx, history)
        w = self.slaves.weights  # (P, B)
        P, B = w.shape
        zcols = dofs.reshape(P, B, 3)[:, :, 2]
        np.add.at(f, zcols, w * force[:, None])
        law = self._friction(ctx, history, dofs, force, df_dz, df_dzdot) if self.friction.active else None
        if law is not None:
            xycols = dofs.reshape(P, B, 3)[:, :, :2]
            np.add.at(f, xycols, w[:, :, None] * law.force[:, None, :])
        if not want_tangent:
            return None
        K = np.zeros((P, 3 * B, 3 * B))
        D = np.zeros((P, 3 * B, 3 * B))
        ww = w[:, :, None] * w[:, None, :]  # (P, B, B)
        # f_z(point) = F(z), z = level - sum_j w_j q_zj + offset: d f_zi / d q_zj = -w_i w_j F'(z),
        # so the blocks of -df/dq are +w_i w_j F'(z) (and of -df/dv, w_i w_j F'(z_dot)).
        K[:, 2::3, 2::3] = ww * df_dz[:, None, None]
        D[:, 2::3, 2::3] = ww * df_dzdot[:, None, None]
        if law is not None:
            # The friction force on the point's horizontal components, F_a = f_T,a(x, y, height),
            # gives the blocks -w_i w_j dF_a / dx_b (b = x, y, height).
            for a in range(2):
                for b in range(2):
                    K[:, a::3, b::3] -= ww * law.d_dxy[:, a, b, None, None]
                    D[:, a::3, b::3] -= ww * law.d_dvxy[:, a, b, None, None]
                K[:, a::3, 2::3] -= ww * law.d_dz[:, a, None, None]
                D[:, a::3, 2::3] -= ww * law.d_dvz[:, a, None, None]
        return [(K, D)]

    # ---- history (a HistoryEffect) -----------------------------------------------------------
    def initial_history(self, ctx: EvaluationContext) -> dict:
        """The soil as it is under the start state: each point's deepest sinkage is its current one
        (0 where it is above the surface): a body laid on the soil has pressed it that far; the
        anchors at the points (no horizontal preload)."""
        dofs, z, _ = self._sinkage(ctx)
        P, B = self.slaves.weights.shape
        anchor = np.einsum("pb,pbc->pc", self.slaves.weights, ctx.q[dofs.reshape(P, B, 3)[:, :, :2]])
        start = SoilHistory(np.maximum(z, 0.0), anchor, np.full(P, FREE, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)))
        return {self.history_key: self._converged(ctx, start)}

    def commit(self, ctx: EvaluationContext) -> dict:
        """The history after a converged step: the deepest sinkage so far, the anchors moved by
        the return map, the points' states and forces."""
        return {self.history_key: self._converged(ctx, self._history(ctx.extras))}

    def _converged(self, ctx: EvaluationContext, history: SoilHistory) -> SoilHistory:
        """The history after a step that converged at ctx from `history` (the step's own)."""
        dofs, force, df_dz, df_dzdot = self._forces(ctx, history)
        _, z, _ = self._sinkage(ctx)
        # Without friction the law still runs (at mu = 0 a loaded point slips with f_T = 0 unless
        # its spring is exactly unstretched), so a later with_friction starts from anchors at the points.
        law = self._friction(ctx, history, dofs, force, df_dz, df_dzdot)
        k_t = self.friction.tangential_stiffness * self.slaves.areas
        anchor = np.where((law.state == STICK)[:, None], history.anchor, law.positions)
        anchor = np.where((law.state == SLIP)[:, None], law.positions + law.force / k_t[:, None], anchor)  # as slip_anchor
        P = force.size
        normal_force = np.zeros((P, 3))
        normal_force[:, 2] = force
        friction_force = np.zeros((P, 3))
        friction_force[:, :2] = law.force
        return SoilHistory(np.maximum(history.max_sinkage, z), anchor, law.state, normal_force, friction_force)

    def measurements(self, ctx: EvaluationContext) -> dict:
        """sinkage (P,) [m], max_sinkage (P,) [m], pressure (P,) [Pa], total_force [N] (upward) at
        ctx; from the converged history: normal_force, friction_force (P, 3) [N], state (P,),
        total_friction (3,) [N], n_contact, n_stick, n_slip, contact_area [m^2], contact_fraction."""
        _, z, _ = self._sinkage(ctx)
        h = self._history(ctx.extras)
        p, _ = self.soil.pressure(z, h.max_sinkage)
        forces, counts = point_measurements(h, self.slaves.areas)
        return {
            "sinkage": z, "max_sinkage": h.max_sinkage, "pressure": p, "total_force": float(np.sum(p * self.slaves.areas)),
            **forces, "total_friction": h.friction_force.sum(axis=0), **counts,
        }
