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
deepest sinkages in the soil's history.

Where the soil lies. Without patches the soil covers the whole plane at `level`. With SoilPatch
rectangles it lies only there, each patch at its own level, of its own soil and friction (a later
patch covers an earlier one); outside them the soil adds nothing. Which patch a point is over is
decided from its position at the last converged step and held through the step's Newton
iterations (as the friction field of the rigid ground: no derivative across a patch boundary; a
point that crosses one takes the new patch from the next step on).

Where the sinkage is kept. By default each point keeps its own deepest sinkage (it moves with the
body's points: right for a body that presses in place). With a RutGrid the deepest sinkage lives
in the ground instead, on a grid of cells over the patches: after each converged step every loaded
point presses its footprint (a square of its tributary area, side sqrt(A), centred on it) to its
sinkage, and each point's z_max for the next step is the depth of the cell under it. A rut then
stays where it was pressed: a point that slides onto fresh soil loads it along k z^n, one that
slides into a rut meets the unloading branch (or nothing) until it reaches the rut's depth.

The law runs in one compiled kernel (_soil_kernel) that both the Python evaluation and the compiled
force term (SoilTerm) call. docs/soil.md gives the parameters and what is not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numba import njit

from physics.effects.base import Effect, EvaluationContext
from physics.effects.friction import FREE, SLIP, STICK
from physics.effects.penalty import PenaltyFriction, point_measurements
from physics.force_terms import BlockTangent, scatter_tangent, term_kernel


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
        patch: (P,) the patch each point is over for the next step (-1: none; 0 for every point
            of a soil without patches).
        ruts: (nx, ny) the deepest sinkage of the ground's cells [m] (with a RutGrid), or None:
            max_sinkage is then each point's own.
        sinkage: (P,) each point's sinkage at that step [m] (0 off the soil).

    max_sinkage is what each point's law uses in the next step: its own deepest sinkage, or with
    ruts the depth of the cell it lies over.
    """

    max_sinkage: np.ndarray
    anchor: np.ndarray
    state: np.ndarray
    normal_force: np.ndarray
    friction_force: np.ndarray
    patch: np.ndarray | None = None
    ruts: np.ndarray | None = None
    sinkage: np.ndarray | None = None


@dataclass(frozen=True)
class SoilPatch:
    """Soft soil on the rectangle x_min <= x < x_max, y_min <= y < y_max [m] (a bound may be
    infinite: a strip), its undisturbed surface at height `level` [m]. soil None: the effect's
    BekkerSoil; mu_s None: the effect's friction coefficients (mu_k None: mu_s)."""

    x_min: float = -math.inf
    x_max: float = math.inf
    y_min: float = -math.inf
    y_max: float = math.inf
    level: float = 0.0
    soil: BekkerSoil | None = None
    mu_s: float | None = None
    mu_k: float | None = None

    def __post_init__(self) -> None:
        for name in ("x_min", "x_max", "y_min", "y_max", "level"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or math.isnan(value) or (name == "level" and math.isinf(value)):
                raise ValueError(f"soil patch {name} must be a {'finite ' if name == 'level' else ''}number, got {value!r}")
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError(f"soil patch bounds must satisfy x_min < x_max and y_min < y_max, got x [{self.x_min}, {self.x_max}), y [{self.y_min}, {self.y_max})")
        if self.soil is not None and not isinstance(self.soil, BekkerSoil):
            raise TypeError(f"soil patch soil must be a BekkerSoil or None, got {type(self.soil).__name__}")
        if self.mu_s is None and self.mu_k is not None:
            raise ValueError("a soil patch with mu_k needs mu_s")
        if self.mu_s is not None:  # checked as the soil's own coefficients are
            checked = PenaltyFriction(tangential_stiffness=1.0, mu_s=self.mu_s, mu_k=self.mu_k)
            object.__setattr__(self, "mu_s", checked.mu_s)
            object.__setattr__(self, "mu_k", checked.mu_k)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(P,) bool: which of the points xy (P, 2) [m] lie over the patch."""
        return (xy[:, 0] >= self.x_min) & (xy[:, 0] < self.x_max) & (xy[:, 1] >= self.y_min) & (xy[:, 1] < self.y_max)


@dataclass(frozen=True)
class RutGrid:
    """The cells that keep the soil's deepest sinkage in the ground: squares of side `cell` [m]
    over x_min <= x < x_max, y_min <= y < y_max [m] (finite). A point beyond the grid in y uses
    the nearest row of cells; one beyond it in x has no rut (z_max 0) and leaves none."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    cell: float = 0.002

    def __post_init__(self) -> None:
        for name in ("x_min", "x_max", "y_min", "y_max", "cell"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"rut grid {name} must be a finite number, got {value!r}")
        if not self.cell > 0.0:
            raise ValueError(f"rut grid cell must be > 0, got {self.cell!r}")
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError(f"rut grid bounds must satisfy x_min < x_max and y_min < y_max, got x [{self.x_min}, {self.x_max}), y [{self.y_min}, {self.y_max})")
        if self.shape[0] * self.shape[1] > 10_000_000:
            raise ValueError(f"a rut grid of {self.shape[0]} x {self.shape[1]} cells is too fine (at most 1e7 cells): take a larger cell")

    @property
    def shape(self) -> tuple[int, int]:
        """(nx, ny) the number of cells along x and y."""
        return (max(1, math.ceil((self.x_max - self.x_min) / self.cell)), max(1, math.ceil((self.y_max - self.y_min) / self.cell)))

    def empty(self) -> np.ndarray:
        """(nx, ny) the undisturbed ground: no rut anywhere."""
        return np.zeros(self.shape)

    def _index(self, coordinate: np.ndarray, low: float, n: int) -> np.ndarray:
        return np.floor((coordinate - low) / self.cell).astype(np.int64)

    def depth(self, ruts: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """(P,) the rut depth [m] of `ruts` (nx, ny) under the points xy (P, 2) [m]."""
        nx, ny = self.shape
        ix = self._index(xy[:, 0], self.x_min, nx)
        iy = np.clip(self._index(xy[:, 1], self.y_min, ny), 0, ny - 1)
        inside = (ix >= 0) & (ix < nx)
        return np.where(inside, ruts[np.clip(ix, 0, nx - 1), iy], 0.0)

    def pressed(self, ruts: np.ndarray, xy: np.ndarray, sinkage: np.ndarray, half_side: np.ndarray) -> np.ndarray:
        """A copy of `ruts` (nx, ny) in which each point xy (P, 2) [m] has pressed the cells of its
        footprint (the square of half side half_side (P,) [m] around it, at least its own cell) to
        its sinkage (P,) [m] (deeper cells keep their depth); points with sinkage <= 0 press none."""
        out = ruts.copy()
        nx, ny = self.shape
        pressing = np.flatnonzero(sinkage > 0.0)
        for (x, y), z, r in zip(xy[pressing].tolist(), sinkage[pressing].tolist(), half_side[pressing].tolist()):
            x0, x1 = max(int(math.floor((x - r - self.x_min) / self.cell)), 0), min(int(math.floor((x + r - self.x_min) / self.cell)), nx - 1)
            if x0 > x1:
                continue
            y0 = min(max(int(math.floor((y - r - self.y_min) / self.cell)), 0), ny - 1)
            y1 = min(max(int(math.floor((y + r - self.y_min) / self.cell)), 0), ny - 1)
            block = out[x0 : x1 + 1, y0 : y1 + 1]
            np.maximum(block, z, out=block)
        return out


# Rows of the per-point soil inputs of the kernel (SoftGroundContact._point_soil).
LEVEL, MODULUS, EXPONENT, UNLOADING, DAMPING, MU_S, MU_K = range(7)
SOIL_ROWS = 7
# Rows of the constant per-point inputs: face offset [m], area [m^2], k_T A [N/m], c_T A [N s/m].
OFFSET, AREA, KT_AREA, CT_AREA = range(4)


@njit(cache=True)
def _soil_kernel(q, v, velocities, dofs, weights, points, soil, max_sinkage, anchors, previous, tangent, f, K, D, states, normal, friction, positions, sinkage):
    """The soil's forces on P points (the module docstring's law), added to f (n_global,).

    dofs (P, 3B) global coordinates of each point's B blocks, weights (P, B); points (4, P) the
    constant inputs (OFFSET, AREA, KT_AREA, CT_AREA); soil (SOIL_ROWS, P) each point's soil for
    this step (modulus 0: the point is off the soil); max_sinkage (P,) [m], anchors (P, 2) [m],
    previous (P,) the last converged step's z_max, stick anchors and states. velocities False: v
    is not read (statics). With tangent, K and D (P, 3B, 3B) get the blocks of -df/dq and -df/dv.
    Outputs per point: states (P,), normal (P,) [N] (upward), friction (P, 2) [N], positions (P, 2)
    [m] (horizontal), sinkage (P,) [m] (0 off the soil).
    """
    P, B = weights.shape
    for p in range(P):
        height = -points[OFFSET, p]
        rate = 0.0
        x0 = 0.0
        x1 = 0.0
        xd0 = 0.0
        xd1 = 0.0
        for j in range(B):
            w = weights[p, j]
            base = dofs[p, 3 * j]
            height += w * q[base + 2]
            x0 += w * q[base]
            x1 += w * q[base + 1]
            if velocities:
                rate += w * v[base + 2]
                xd0 += w * v[base]
                xd1 += w * v[base + 1]
        positions[p, 0] = x0
        positions[p, 1] = x1
        if tangent:
            for r in range(3 * B):
                for c in range(3 * B):
                    K[p, r, c] = 0.0
                    D[p, r, c] = 0.0
        k = soil[MODULUS, p]
        states[p] = FREE
        normal[p] = 0.0
        friction[p, 0] = 0.0
        friction[p, 1] = 0.0
        sinkage[p] = 0.0
        if k == 0.0:
            continue
        z = soil[LEVEL, p] - height
        zdot = -rate
        sinkage[p] = z
        if z <= 0.0:
            continue
        # The pressure-sinkage law: loading along k z^n, below the deepest sinkage the elastic line.
        n, ku, zmax = soil[EXPONENT, p], soil[UNLOADING, p], max_sinkage[p]
        if z >= zmax:
            pressure = k * z**n
            slope = n * k * z ** (n - 1.0)
        else:
            elastic = k * max(zmax, 0.0) ** n - ku * (zmax - z)
            pressure = max(elastic, 0.0)
            slope = ku if elastic > 0.0 else 0.0
        area = points[AREA, p]
        c_s = soil[DAMPING, p]
        total = pressure + (c_s * zdot if pressure > 0.0 else 0.0)
        if total < 0.0:  # the damper never pulls the body into the soil
            continue
        f_n = total * area
        dn_dz = slope * area
        dn_dzdot = c_s * area if pressure > 0.0 else 0.0
        normal[p] = f_n
        for j in range(B):
            f[dofs[p, 3 * j] + 2] += weights[p, j] * f_n
        if tangent:
            # f_z = F(z), z = level - sum_j w_j q_zj + offset: the blocks of -df/dq are +w_i w_j F'(z).
            for i in range(B):
                for j in range(B):
                    ww = weights[p, i] * weights[p, j]
                    K[p, 3 * i + 2, 3 * j + 2] = ww * dn_dz
                    D[p, 3 * i + 2, 3 * j + 2] = ww * dn_dzdot
        if f_n <= 0.0:  # touching, not pressed (in a rut shallower than its depth): free
            continue
        states[p] = SLIP  # loaded; without friction f_T = 0 (the return map below decides otherwise)
        mu_s, mu_k = soil[MU_S, p], soil[MU_K, p]
        kt, ct = points[KT_AREA, p], points[CT_AREA, p]
        t0 = -kt * (x0 - anchors[p, 0]) - ct * xd0
        t1 = -kt * (x1 - anchors[p, 1]) - ct * xd1
        size = math.sqrt(t0 * t0 + t1 * t1)
        threshold = (mu_k if previous[p] == SLIP else mu_s) * f_n
        stick = size <= threshold
        if stick:
            states[p] = STICK
        if mu_s == 0.0:  # no friction: no horizontal force or tangent (the state still moves the anchors)
            continue
        # gain G: stick I; slip (mu_k f_N / |t|)(I - d d^T), d = t / |t|; d f_T / d f_N = mu_k d in slip.
        if stick:
            friction[p, 0] = t0
            friction[p, 1] = t1
            d0 = 0.0
            d1 = 0.0
            g00 = 1.0
            g01 = 0.0
            g11 = 1.0
        else:
            d0 = t0 / size
            d1 = t1 / size
            friction[p, 0] = mu_k * f_n * d0
            friction[p, 1] = mu_k * f_n * d1
            ratio = mu_k * f_n / size
            g00 = ratio * (1.0 - d0 * d0)
            g01 = -ratio * d0 * d1
            g11 = ratio * (1.0 - d1 * d1)
        for j in range(B):
            base = dofs[p, 3 * j]
            f[base] += weights[p, j] * friction[p, 0]
            f[base + 1] += weights[p, j] * friction[p, 1]
        if tangent:
            # F_a = f_T,a(x, y, height): the blocks -w_i w_j dF_a / dx_b, with dF/dx = -k_T G,
            # dF/dx_dot = -c_T G and dF_a/dheight = -mu_k (dF_N/dz) d_a (the sinkage falls as the point rises).
            for i in range(B):
                for j in range(B):
                    ww = weights[p, i] * weights[p, j]
                    K[p, 3 * i, 3 * j] += ww * kt * g00
                    K[p, 3 * i, 3 * j + 1] += ww * kt * g01
                    K[p, 3 * i + 1, 3 * j] += ww * kt * g01
                    K[p, 3 * i + 1, 3 * j + 1] += ww * kt * g11
                    D[p, 3 * i, 3 * j] += ww * ct * g00
                    D[p, 3 * i, 3 * j + 1] += ww * ct * g01
                    D[p, 3 * i + 1, 3 * j] += ww * ct * g01
                    D[p, 3 * i + 1, 3 * j + 1] += ww * ct * g11
                    K[p, 3 * i, 3 * j + 2] += ww * mu_k * dn_dz * d0
                    K[p, 3 * i + 1, 3 * j + 2] += ww * mu_k * dn_dz * d1
                    D[p, 3 * i, 3 * j + 2] += ww * mu_k * dn_dzdot * d0
                    D[p, 3 * i + 1, 3 * j + 2] += ww * mu_k * dn_dzdot * d1
    return 0


class SoilTerm(NamedTuple):
    """A SoftGroundContact as a compiled force term (physics.force_terms).

    Attributes:
        dofs (P, 3B), weights (P, B), points (4, P): the layout and constants of _soil_kernel.
        soil (SOIL_ROWS, P), max_sinkage (P,), anchors (P, 2), previous (P,): the state's, copied
            in by bind_term.
        states, normal, friction, positions, sinkage: point outputs (scratch).
        blocks: the tangent blocks and their pattern positions.
    """

    dofs: np.ndarray
    weights: np.ndarray
    points: np.ndarray
    soil: np.ndarray
    max_sinkage: np.ndarray
    anchors: np.ndarray
    previous: np.ndarray
    states: np.ndarray
    normal: np.ndarray
    friction: np.ndarray
    positions: np.ndarray
    sinkage: np.ndarray
    blocks: BlockTangent


@term_kernel(SoilTerm)
@njit(cache=True)
def soil_term(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
    """The soil's forces into applied (and a K + b D into combined), as SoftGroundContact.evaluate."""
    blocks = term.blocks
    _soil_kernel(
        q, v, velocities, term.dofs, term.weights, term.points, term.soil, term.max_sinkage, term.anchors, term.previous, tangent,
        applied, blocks.K, blocks.D, term.states, term.normal, term.friction, term.positions, term.sinkage,
    )
    if tangent:
        scatter_tangent(blocks, a, b, velocities, combined)
    return 0


class _PointOutputs(NamedTuple):
    """One kernel pass's point outputs (SoftGroundContact._run)."""

    states: np.ndarray
    normal: np.ndarray
    friction: np.ndarray
    positions: np.ndarray
    sinkage: np.ndarray
    K: np.ndarray
    D: np.ndarray


_NO_BLOCKS = np.zeros((0, 0, 0))


class SoftGroundContact(Effect):
    """Soft ground under slave points (physics.effects.contact.SlavePoints, e.g.
    plate_nodes(plate)) with the BekkerSoil pressure-sinkage law and optional Coulomb friction
    (module docstring): a horizontal surface z = level everywhere, or only over SoilPatches. The
    history (deepest sinkages or ruts, stick anchors, point states and forces, the patch of each
    point) lives in extras["soil/<name>"].

    Args:
        slaves: the SlavePoints on the soil.
        soil: the BekkerSoil (of every patch that names none).
        level: height of the undisturbed surface [m] without patches.
        name: label of the effect and of its history.
        mu_s, mu_k: friction coefficients (default 0: no friction; mu_k None: mu_s), of every
            patch that names none.
        tangential_stiffness: k_T per unit area [N/m^3] of the stick spring; None: the soil's
            unloading stiffness k_u, its elastic stiffness (docs/soil.md says why).
        tangential_damping: c_T per unit area [N s/m^3] of the stick spring's damper.
        patches: None (the soil covers the plane at `level`) or a sequence of SoilPatch (the soil
            lies there only; empty: nowhere). set_patches changes them (per episode).
        ruts: None (each point keeps its deepest sinkage) or a RutGrid (the ground keeps it).
    """

    def __init__(self, slaves, soil: BekkerSoil, level: float = 0.0, name: str = "soil", mu_s: float = 0.0, mu_k: float | None = None, tangential_stiffness: float | None = None, tangential_damping: float = 0.0, patches=None, ruts: RutGrid | None = None):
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
        self.set_patches(patches, ruts)
        self._dofs_cache = None

    mu_s = property(lambda self: self.friction.mu_s)
    mu_k = property(lambda self: self.friction.mu_k)
    tangential_stiffness = property(lambda self: self.friction.tangential_stiffness)
    tangential_damping = property(lambda self: self.friction.tangential_damping)

    def with_friction(self, mu_s: float, mu_k: float | None = None) -> None:
        """Change the friction coefficients in place (per episode; of the patches that name
        none); the stick spring is unchanged."""
        self.friction = replace(self.friction, mu_s=mu_s, mu_k=mu_s if mu_k is None else mu_k)

    def set_patches(self, patches, ruts: RutGrid | None = None) -> None:
        """Lay the soil over `patches` (None: the whole plane at self.level; a sequence of
        SoilPatch, empty: no soil) with `ruts` (a RutGrid or None). For the next initial history
        (an episode's start): a state's history holds the patch of each point and its ruts."""
        if patches is not None:
            patches = tuple(patches)
            for p in patches:
                if not isinstance(p, SoilPatch):
                    raise TypeError(f"patches must be SoilPatch objects, got {type(p).__name__}")
        if ruts is not None and not isinstance(ruts, RutGrid):
            raise TypeError(f"ruts must be a RutGrid or None, got {type(ruts).__name__}")
        self.patches = patches
        self.ruts = ruts

    @property
    def has_soil(self) -> bool:
        """Whether any soil lies anywhere (False for an empty list of patches)."""
        return self.patches is None or len(self.patches) > 0

    # ---- layout ---------------------------------------------------------------------------
    def _dofs(self, scene) -> np.ndarray:
        """(P, 3B) global coordinate indices of each point's blocks."""
        if self._dofs_cache is None or self._dofs_cache[0] is not scene:
            s = self.slaves
            base = scene.offset(s.body) + s.blocks
            dofs = np.ascontiguousarray((base[:, :, None] + np.arange(3)[None, None, :]).reshape(s.n_points, -1).astype(np.int64))
            self._dofs_cache = (scene, dofs)
        return self._dofs_cache[1]

    def coupling(self, scene):
        return [self._dofs(scene)]

    def _points(self) -> np.ndarray:
        """(4, P) the kernel's constant inputs (OFFSET, AREA, KT_AREA, CT_AREA)."""
        s, fr = self.slaves, self.friction
        return np.ascontiguousarray(np.array([s.offsets, s.areas, fr.tangential_stiffness * s.areas, fr.tangential_damping * s.areas], dtype=float))

    def _patch_table(self) -> np.ndarray:
        """(SOIL_ROWS, patches + 1) each patch's soil inputs (the whole plane's without patches);
        the last column, modulus 0, is no soil."""
        patches = (SoilPatch(level=self.level),) if self.patches is None else self.patches
        table = np.zeros((SOIL_ROWS, len(patches) + 1))
        for j, patch in enumerate(patches):
            soil = patch.soil or self.soil
            mu_s, mu_k = (self.mu_s, self.mu_k) if patch.mu_s is None else (patch.mu_s, patch.mu_k)
            table[:, j] = (patch.level, soil.modulus, soil.exponent, soil.unloading_stiffness, soil.damping, mu_s, mu_k)
        return table

    def _patch_of(self, xy: np.ndarray) -> np.ndarray:
        """(P,) the patch over which each point xy (P, 2) lies (later patches on top; -1: none)."""
        if self.patches is None:
            return np.zeros(xy.shape[0], dtype=np.int64)
        patch = np.full(xy.shape[0], -1, dtype=np.int64)
        for j, p in enumerate(self.patches):
            patch[p.contains(xy)] = j
        return patch

    def _point_soil(self, history: SoilHistory) -> np.ndarray:
        """(SOIL_ROWS, P) each point's soil for the step after `history` (its patch's column)."""
        return np.ascontiguousarray(self._patch_table()[:, history.patch])

    # ---- evaluation -----------------------------------------------------------------------
    def _run(self, ctx: EvaluationContext, history: SoilHistory, want_tangent: bool, f) -> _PointOutputs:
        """One kernel pass at ctx from `history`, the forces added to f (if given)."""
        dofs = self._dofs(ctx.scene)
        P, width = dofs.shape
        velocities = ctx.v is not None
        v = ctx.v if velocities else ctx.q
        K = np.empty((P, width, width)) if want_tangent else _NO_BLOCKS
        D = np.empty((P, width, width)) if want_tangent else _NO_BLOCKS
        out = _PointOutputs(np.zeros(P, dtype=np.int64), np.zeros(P), np.zeros((P, 2)), np.zeros((P, 2)), np.zeros(P), K, D)
        _soil_kernel(
            ctx.q, v, velocities, dofs, np.ascontiguousarray(self.slaves.weights, dtype=float), self._points(), self._point_soil(history),
            np.ascontiguousarray(history.max_sinkage, dtype=float), np.ascontiguousarray(history.anchor, dtype=float), np.ascontiguousarray(history.state),
            want_tangent, f if f is not None else np.zeros_like(ctx.q), K, D, out.states, out.normal, out.friction, out.positions, out.sinkage,
        )
        return out

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """Add the soil's upward forces (and with friction the horizontal ones) to f; with
        want_tangent return [(K, D)], (P, 3B, 3B) blocks of -df/dq and -df/dv (D None in statics)."""
        history = self._history(ctx.extras)
        if not self.has_soil:
            return [(None, None)] if want_tangent else None
        out = self._run(ctx, history, want_tangent, f)
        if not want_tangent:
            return None
        return [(out.K, out.D if ctx.v is not None else None)]

    def compiled_term(self, scene):
        """The compiled term (bind_term fills in the state's inputs)."""
        dofs = self._dofs(scene)
        P, width = dofs.shape
        [positions] = scene.effect_positions(self)
        blocks = BlockTangent(np.ascontiguousarray(positions, dtype=np.int64), np.zeros((P, width, width)), np.zeros((P, width, width)), True)
        return SoilTerm(
            dofs, np.ascontiguousarray(self.slaves.weights, dtype=float), self._points(), np.zeros((SOIL_ROWS, P)), np.zeros(P), np.zeros((P, 2)), np.zeros(P, dtype=np.int64),
            np.zeros(P, dtype=np.int64), np.zeros(P), np.zeros((P, 2)), np.zeros((P, 2)), np.zeros(P), blocks,
        )

    def bind_term(self, term, extras):
        """The term with the soil, deepest sinkages, anchors and states of the state's history
        (and the friction's constants, which with_friction may have changed)."""
        history = self._history(extras)
        term.points[...] = self._points()
        term.soil[...] = self._point_soil(history)
        np.copyto(term.max_sinkage, history.max_sinkage)
        np.copyto(term.anchors, history.anchor)
        np.copyto(term.previous, history.state)
        return term

    def _history(self, extras) -> SoilHistory:
        h = (extras or {}).get(self.history_key)
        if h is None:
            raise KeyError(f"the state has no soil history {self.history_key!r}: build states with the scene's integrator or Scene.with_history")
        return h

    # ---- history (a HistoryEffect) -----------------------------------------------------------
    def initial_history(self, ctx: EvaluationContext) -> dict:
        """The soil as it is under the start state: each point over the patch under it, its
        deepest sinkage its current one (0 where it is above the surface; with ruts, its footprint
        pressed that far in undisturbed ground): a body laid on the soil has pressed it that far;
        the anchors at the points (no horizontal preload)."""
        P = self.slaves.n_points
        blank = SoilHistory(np.zeros(P), np.zeros((P, 2)), np.full(P, FREE, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)), np.zeros(P, dtype=np.int64), None, np.zeros(P))
        xy = self._run(ctx, blank, False, None).positions
        blank = replace(blank, patch=self._patch_of(xy), ruts=None if self.ruts is None else self.ruts.empty())
        sinkage = self._run(ctx, blank, False, None).sinkage
        start = replace(blank, anchor=xy, ruts=None if self.ruts is None else self.ruts.pressed(blank.ruts, xy, sinkage, self._half_sides()))
        start = replace(start, max_sinkage=np.maximum(sinkage, 0.0) if self.ruts is None else self.ruts.depth(start.ruts, xy) * (blank.patch >= 0))
        return {self.history_key: self._converged(ctx, start)}

    def _half_sides(self) -> np.ndarray:
        """(P,) half the side of each point's footprint, sqrt(A) / 2 [m]."""
        return 0.5 * np.sqrt(self.slaves.areas)

    def commit(self, ctx: EvaluationContext) -> dict:
        """The history after a converged step: the deepest sinkage (or the ruts) so far, the
        anchors moved by the return map, the points' states and forces and their patches."""
        return {self.history_key: self._converged(ctx, self._history(ctx.extras))}

    def _converged(self, ctx: EvaluationContext, history: SoilHistory) -> SoilHistory:
        """The history after a step that converged at ctx from `history` (the step's own)."""
        out = self._run(ctx, history, False, None)
        k_t = self.friction.tangential_stiffness * self.slaves.areas
        anchor = np.where((out.states == STICK)[:, None], history.anchor, out.positions)
        anchor = np.where((out.states == SLIP)[:, None], out.positions + out.friction / k_t[:, None], anchor)  # as slip_anchor
        on_soil = history.patch >= 0
        patch = self._patch_of(out.positions)
        if self.ruts is None:
            # The deepest sinkage moves with the point; a point that leaves the soil meets fresh soil next.
            max_sinkage = np.where(patch >= 0, np.where(on_soil, np.maximum(history.max_sinkage, out.sinkage), 0.0), 0.0)
            ruts = None
        else:
            if history.ruts is None or history.ruts.shape != self.ruts.shape:
                raise ValueError(f"the soil {self.name!r} has another rut grid than this state's history: set_patches changes the soil for the next episode's start")
            ruts = self.ruts.pressed(history.ruts, out.positions, np.where(on_soil, out.sinkage, 0.0), self._half_sides())
            max_sinkage = self.ruts.depth(ruts, out.positions) * (patch >= 0)
        P = out.states.size
        normal_force = np.zeros((P, 3))
        normal_force[:, 2] = out.normal
        friction_force = np.zeros((P, 3))
        friction_force[:, :2] = out.friction
        return SoilHistory(max_sinkage, anchor, out.states, normal_force, friction_force, patch, ruts, out.sinkage)

    def measurements(self, ctx: EvaluationContext) -> dict:
        """At ctx: sinkage (P,) [m] (0 off the soil), pressure (P,) [Pa], total_force [N] (upward),
        in_soil (P,) bool; from the converged history: max_sinkage (P,) [m], normal_force,
        friction_force (P, 3) [N], state (P,), total_friction (3,) [N], n_contact, n_stick, n_slip,
        contact_area [m^2], contact_fraction, mean_sinkage [m] (over the points the soil carries,
        0 if none), and with ruts deepest_rut [m]."""
        h = self._history(ctx.extras)
        out = self._run(ctx, h, False, None)
        area = self.slaves.areas
        pressure = out.normal / area
        forces, counts = point_measurements(h, area)
        carried = h.normal_force[:, 2] > 0.0
        extra = {} if h.ruts is None else {"deepest_rut": float(h.ruts.max()) if h.ruts.size else 0.0}
        return {
            "sinkage": out.sinkage, "max_sinkage": h.max_sinkage, "pressure": pressure, "total_force": float(out.normal.sum()), "in_soil": h.patch >= 0,
            **forces, "total_friction": h.friction_force.sum(axis=0), **counts,
            "mean_sinkage": float(np.mean(h.sinkage[carried])) if carried.any() else 0.0, **extra,
        }
