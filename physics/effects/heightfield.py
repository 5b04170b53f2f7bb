"""Rough ground: frictional contact with a smooth height field z = h(x, y).

The master surface is the graph of

    h(x, y) = base + sum_k a_k cos(kx_k x + ky_k y + phase_k)
                   + sum_j H_j / 2 (1 + tanh((x - x_j) / w_j))
                   + sum_i b_i exp(-((x - x_i)^2 + (y - y_i)^2) / (2 r_i^2)),

a sum of cosine modes (ridges, a corrugation), smooth steps across X (a kerb of height H_j at x_j
whose flank is about 2 w_j wide; a wide one is a ramp) and round bumps (stones, dents). Every term is smooth, so the surface has a normal and
curvatures everywhere and the contact tangent is continuous.

Each slave point x is projected onto the surface along its normal: the closest point c = c(s),
s = (s1, s2) the ground coordinates with c(s) = (s1, s2, h(s)), solves the stationarity conditions

    F_a(s) = (c(s) - x) . c_a(s) = 0,   c_1 = (1, 0, h_x),  c_2 = (0, 1, h_y),

by Newton's method from s = (x1, x2), with the Hessian H_ab = c_a . c_b + (c - x) . c_ab =
delta_ab + h_a h_b + (c_z - x_z) h_ab. The normal is n = (-h_x, -h_y, 1) / sqrt(1 + h_x^2 + h_y^2)
at c, the gap g = (x - c) . n - offset, and the gap rate n . x_dot (the ground is fixed). The point
law (physics.effects.friction.point_law: penalty normal force, return-mapped Coulomb friction
with stick anchors) then acts with this n.

Consistent tangent. At the closest point dg/dx = n^T (the envelope theorem: x - c is along n), and
the normal turns with the point: dn/dx = (dn/ds)(ds/dx), ds/dx = H^-1 C^T (C = [c_1 c_2], 3 x 2),
dn/ds_a = (I - n n^T) dm/ds_a / |m| for m = (-h_x, -h_y, 1). point_law returns the Jacobians for a
fixed n; the kernel adds the terms of the turning normal, with N = dn/dx, w = k_T (x - a) + c_T
x_dot and e = -c_N N^T x_dot (the gap rate's change):
    normal part:  f_N N + n e^T
    stick:        (n . w) N + n (N^T w)^T                      (t = -(I - n n^T) w)
    slip:         mu_k t^ e^T + mu_k f_N / |t| (I - t^ t^^T) [(n . w) N + n (N^T w)^T]
and checks them against finite differences (validation case heightfield-tangent).

Points whose height above the surface exceeds (offset + CONTACT_MARGIN) sqrt(1 + G^2), G the
largest slope the field can have, cannot touch (the surface lies below the cone of slope G under
them) and are not projected.

The projection is damped Newton (Levenberg-Marquardt) from the point's own (x, y). One that does
not converge, ends on a saddle of the distance (a point straight under a crest curved more
sharply than its depth) or on a stationary point on the wrong side of the surface (above the
graph while the normal distance says below, or the reverse) raises a ConvergenceError naming the point.

The effect is a GroundContact (history, friction coefficients and fields, measurements) whose
master is the height field, with its own compiled force term (HeightFieldTerm) for compiled
scene evaluations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from physics.effects.base import EvaluationContext
from physics.effects.contact import _NO_BLOCKS, ContactHistory, GroundContact, Plane, point_blocks, slave_point
from physics.effects.friction import FREE, SLIP, STICK, point_law
from physics.errors import ConvergenceError
from physics.force_terms import BlockTangent, scatter_tangent, term_kernel

CONTACT_MARGIN = 1e-3  # [m] points this far beyond touching (plus the slope allowance) are not projected
_PROJECTION_ITERATIONS = 100
_PROJECTION_TOLERANCE = 1e-13  # [m] on the Newton update of the closest point's ground coordinates


@dataclass(frozen=True)
class HeightMode:
    """One cosine mode a cos(2 pi (x / wavelength_x + y / wavelength_y) + phase) of a height
    field: amplitude a [m], wavelengths [m] (inf: constant along that axis), phase [rad]."""

    amplitude: float
    wavelength_x: float = math.inf
    wavelength_y: float = math.inf
    phase: float = 0.0

    def __post_init__(self) -> None:
        for name in ("amplitude", "phase"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"height mode {name} must be finite, got {getattr(self, name)!r}")
        for name in ("wavelength_x", "wavelength_y"):
            value = getattr(self, name)
            if math.isnan(value) or value == 0.0:
                raise ValueError(f"height mode {name} must be a non-zero length [m] (inf: constant along that axis), got {value!r}")


@dataclass(frozen=True)
class HeightStep:
    """A smooth step across X: height / 2 (1 + tanh((x - position) / width)) [m]; height may be
    negative (a drop), width > 0 [m] sets the flank (its steepest slope is height / (2 width))."""

    height: float
    position: float = 0.0
    width: float = 0.005

    def __post_init__(self) -> None:
        if not (math.isfinite(self.height) and math.isfinite(self.position)):
            raise ValueError(f"height step height and position must be finite, got {self.height!r}, {self.position!r}")
        if not (math.isfinite(self.width) and self.width > 0.0):
            raise ValueError(f"height step width must be a finite length > 0 [m], got {self.width!r}")


@dataclass(frozen=True)
class HeightBump:
    """A round bump (or dent, amplitude < 0) amplitude exp(-|(x, y) - (x, y)_0|^2 / (2 radius^2)):
    amplitude [m], centre x, y [m], radius > 0 [m] (its steepest slope is 0.61 amplitude / radius)."""

    amplitude: float
    x: float = 0.0
    y: float = 0.0
    radius: float = 0.01

    def __post_init__(self) -> None:
        for name in ("amplitude", "x", "y"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"height bump {name} must be finite, got {getattr(self, name)!r}")
        if not (math.isfinite(self.radius) and self.radius > 0.0):
            raise ValueError(f"height bump radius must be a finite length > 0 [m], got {self.radius!r}")


@dataclass(frozen=True)
class HeightField:
    """The ground z = h(x, y) = base + modes + steps + bumps (module docstring) [m]."""

    base: float = 0.0
    modes: tuple = ()
    steps: tuple = ()
    bumps: tuple = ()

    def __post_init__(self) -> None:
        if not math.isfinite(self.base):
            raise ValueError(f"height field base must be finite, got {self.base!r}")
        object.__setattr__(self, "modes", tuple(self.modes))
        object.__setattr__(self, "steps", tuple(self.steps))
        object.__setattr__(self, "bumps", tuple(self.bumps))
        if not all(isinstance(m, HeightMode) for m in self.modes):
            raise TypeError("height field modes must be HeightMode instances")
        if not all(isinstance(s, HeightStep) for s in self.steps):
            raise TypeError("height field steps must be HeightStep instances")
        if not all(isinstance(b, HeightBump) for b in self.bumps):
            raise TypeError("height field bumps must be HeightBump instances")

    def feature_array(self) -> np.ndarray:
        """(F, 5) the kernel's rows: (MODE, amplitude [m], kx, ky [rad/m], phase [rad]),
        (STEP, height [m], position [m], width [m], 0), (BUMP, amplitude [m], x0, y0, radius [m])."""
        rows = [(MODE, m.amplitude, 2 * np.pi / m.wavelength_x, 2 * np.pi / m.wavelength_y, m.phase) for m in self.modes]
        rows += [(STEP, s.height, s.position, s.width, 0.0) for s in self.steps]
        rows += [(BUMP, b.amplitude, b.x, b.y, b.radius) for b in self.bumps]
        return np.array(rows, dtype=float).reshape(-1, 5)

    @property
    def max_slope(self) -> float:
        """An upper bound G of |grad h| over the ground [-]: the modes' and bumps' steepest slopes
        summed, plus the steps' bound (_step_slope_bound)."""
        return float(sum(abs(m.amplitude) * math.hypot(2 * np.pi / m.wavelength_x, 2 * np.pi / m.wavelength_y) for m in self.modes)
                     + _step_slope_bound(self.steps)
                     + sum(abs(b.amplitude) / b.radius * math.exp(-0.5) for b in self.bumps))

    def height(self, x, y) -> np.ndarray:
        """h at ground coordinates x, y (arrays of one shape) [m]."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = np.empty(x.shape)
        features = self.feature_array()
        for i, (xi, yi) in enumerate(zip(x.ravel(), y.ravel())):
            out.flat[i] = _surface(xi, yi, self.base, features)[0]
        return out


def _step_slope_bound(steps) -> float:
    """An upper bound of the steps' slope sum_j |H_j| / (2 w_j) sech^2((x - x_j) / w_j) over x [-].

    Steps far apart do not add up: the bound is the largest, over cells of a grid along X (cells a
    quarter of the narrowest width wide), of each step's steepest slope within the cell (at the
    cell's point nearest its centre) summed over the steps; beyond the grid, within it. Never more
    than the sum of the steepest slopes.
    """
    if not steps:
        return 0.0
    centre = np.array([s.position for s in steps])
    width = np.array([s.width for s in steps])
    steepest = np.array([abs(s.height) / (2.0 * s.width) for s in steps])
    total = float(steepest.sum())
    cell = 0.25 * float(width.min())
    low, high = float(centre.min()), float(centre.max())
    n = int(math.ceil((high - low) / cell)) + 1
    if n > 200_000:  # too many cells for the bound's cost: the plain sum
        return total
    edges = low + cell * np.arange(n + 1)
    a, b = edges[:-1, None], edges[1:, None]  # each cell [a, b], against each step (columns)
    distance = np.where((centre >= a) & (centre <= b), 0.0, np.minimum(np.abs(a - centre), np.abs(b - centre)))
    # Beyond [low, high] each step's slope only falls, so the cells cover every x.
    bound = float(np.max(np.sum(steepest / np.cosh(np.minimum(distance / width, 300.0)) ** 2, axis=1)))
    return min(bound, total)


# ---- the surface and the projection -------------------------------------------------------------
NONE, MODE, STEP, BUMP = -1, 0, 1, 2  # the kinds of the kernel's feature rows (NONE: an unused row)


@njit(cache=True)
def _surface(x, y, base, features):
    """(h, h_x, h_y, h_xx, h_xy, h_yy) of the field at (x, y) [m, -, -, 1/m, 1/m, 1/m];
    features (F, 5): HeightField.feature_array's rows."""
    h, hx, hy, hxx, hxy, hyy = base, 0.0, 0.0, 0.0, 0.0, 0.0
    for k in range(features.shape[0]):
        kind = features[k, 0]
        if kind == MODE:
            a, kx, ky, phase = features[k, 1], features[k, 2], features[k, 3], features[k, 4]
            arg = kx * x + ky * y + phase
            c, s = np.cos(arg), np.sin(arg)
            h += a * c
            hx -= a * kx * s
            hy -= a * ky * s
            hxx -= a * kx * kx * c
            hxy -= a * kx * ky * c
            hyy -= a * ky * ky * c
        elif kind == STEP:
            height, x0, w = features[k, 1], features[k, 2], features[k, 3]
            th = np.tanh((x - x0) / w)
            sech2 = 1.0 - th * th
            h += 0.5 * height * (1.0 + th)
            hx += 0.5 * height * sech2 / w
            hxx -= height * th * sech2 / (w * w)
        elif kind == BUMP:
            a, x0, y0, radius = features[k, 1], features[k, 2], features[k, 3], features[k, 4]
            dx, dy, r2 = x - x0, y - y0, radius * radius
            e = a * np.exp(-0.5 * (dx * dx + dy * dy) / r2)
            h += e
            hx -= e * dx / r2
            hy -= e * dy / r2
            hxx += e * (dx * dx / r2 - 1.0) / r2
            hxy += e * dx * dy / (r2 * r2)
            hyy += e * (dy * dy / r2 - 1.0) / r2
    return h, hx, hy, hxx, hxy, hyy


@njit(cache=True)
def _distance2(s1, s2, x, base, features):
    """|c(s) - x|^2 [m^2]."""
    h = _surface(s1, s2, base, features)[0]
    return (s1 - x[0]) ** 2 + (s2 - x[1]) ** 2 + (h - x[2]) ** 2


@njit(cache=True)
def _project(x, base, features, c, n, N):
    """Closest point c (3,) of the field to x (3,), the unit normal n (3,) there and N = dn/dx
    (3, 3), all written in place; returns the number of Newton iterations, or -1 if the projection
    did not converge.

    Newton's method on the squared distance, damped in the Levenberg-Marquardt manner where the
    Hessian is not positive definite or a full step would not decrease the distance (near a
    sharp step's corners the undamped iteration can leave the basin); undamped, and so quadratic,
    near the solution."""
    s1, s2 = x[0], x[1]
    phi = _distance2(s1, s2, x, base, features)
    damping = 0.0
    converged = -1
    for it in range(_PROJECTION_ITERATIONS):
        h, hx, hy, hxx, hxy, hyy = _surface(s1, s2, base, features)
        rz = h - x[2]
        g1 = (s1 - x[0]) + rz * hx
        g2 = (s2 - x[1]) + rz * hy
        a11 = 1.0 + hx * hx + rz * hxx
        a12 = hx * hy + rz * hxy
        a22 = 1.0 + hy * hy + rz * hyy
        scale = 1.0 + abs(a11) + abs(a22)
        accepted = False
        d1, d2 = 0.0, 0.0
        while damping <= 1e12 * scale:
            b11, b22 = a11 + damping, a22 + damping
            det = b11 * b22 - a12 * a12
            if b11 > 0.0 and det > 0.0:
                d1 = -(b22 * g1 - a12 * g2) / det
                d2 = -(b11 * g2 - a12 * g1) / det
                trial = _distance2(s1 + d1, s2 + d2, x, base, features)
                # Accept any step that does not increase the distance (beyond round-off of phi).
                if trial <= phi * (1.0 + 1e-12) + 1e-300:
                    accepted = True
                    phi = trial
                    break
            damping = max(10.0 * damping, 1e-6 * scale)
        if not accepted:
            return -1
        damping = 0.1 * damping if damping > 1e-9 * scale else 0.0
        s1 += d1
        s2 += d2
        if abs(d1) + abs(d2) <= _PROJECTION_TOLERANCE * (1.0 + abs(s1) + abs(s2)):
            converged = it + 1
            break
    if converged < 0:
        return -1
    h, hx, hy, hxx, hxy, hyy = _surface(s1, s2, base, features)
    c[0], c[1], c[2] = s1, s2, h
    rz = h - x[2]
    norm = np.sqrt(1.0 + hx * hx + hy * hy)
    n[0], n[1], n[2] = -hx / norm, -hy / norm, 1.0 / norm
    # ds/dx = H^-1 C^T, C = [(1, 0, hx), (0, 1, hy)] as columns.
    a11 = 1.0 + hx * hx + rz * hxx
    a12 = hx * hy + rz * hxy
    a22 = 1.0 + hy * hy + rz * hyy
    det = a11 * a22 - a12 * a12
    if not (a11 > 0.0 and det > 0.0):  # a saddle or maximum of the distance (under a crest): no closest point
        return -1
    i11, i12, i22 = a22 / det, -a12 / det, a11 / det
    ds = np.empty((2, 3))
    for col in range(3):
        ct1 = 1.0 if col == 0 else (hx if col == 2 else 0.0)
        ct2 = 1.0 if col == 1 else (hy if col == 2 else 0.0)
        ds[0, col] = i11 * ct1 + i12 * ct2
        ds[1, col] = i12 * ct1 + i22 * ct2
    # dn/ds_a = (I - n n^T) dm/ds_a / |m|, m = (-hx, -hy, 1): dm/ds_1 = (-hxx, -hxy, 0), dm/ds_2 = (-hxy, -hyy, 0).
    dn = np.empty((3, 2))
    for a in range(2):
        m0 = -hxx if a == 0 else -hxy
        m1 = -hxy if a == 0 else -hyy
        nm = n[0] * m0 + n[1] * m1
        dn[0, a] = (m0 - n[0] * nm) / norm
        dn[1, a] = (m1 - n[1] * nm) / norm
        dn[2, a] = (0.0 - n[2] * nm) / norm
    for i in range(3):
        for j in range(3):
            N[i, j] = dn[i, 0] * ds[0, j] + dn[i, 1] * ds[1, j]
    return converged


# ---- the kernel -----------------------------------------------------------------------------------
@njit(cache=True)
def _heightfield_kernel(q, v, dofs, weights, points, friction, base, features, skip_height, anchors, prev, want_tangent, f, K, D, states, F_out, x_out, n_out, gap_out):
    """Forces of every slave point on the height field; adds generalised forces to f (n_global,).

    dofs (P, 3B), weights (P, B), points (5, P), friction (2, P): as the plane's kernel
    (physics.effects.contact._ground_kernel). base [m], features (F, 5): the field.
    skip_height: a point higher than offset + skip_height above h(x, y) is not projected [m].
    K, D: (P, 3B, 3B) outputs of -df/dq, -df/dv (written when want_tangent).
    states (P,), F_out (P, 3), x_out (P, 3), n_out (P, 3), gap_out (P,): per point state, force,
    position, normal at its closest point and gap [m] (outputs; n (0, 0, 0) and gap +inf where not
    projected). Returns -1, or the index of a point whose projection did not converge.
    """
    P, B = weights.shape
    offsets, k_n, c_n, k_t, c_t = points[0], points[1], points[2], points[3], points[4]
    x = np.zeros(3)
    xd = np.zeros(3)
    rel = np.zeros(3)
    c = np.zeros(3)
    n = np.zeros(3)
    N = np.zeros((3, 3))
    F = np.zeros(3)
    dFx = np.zeros((3, 3))
    dFv = np.zeros((3, 3))
    w = np.zeros(3)
    Ntw = np.zeros(3)
    e = np.zeros(3)
    for p in range(P):
        slave_point(q, v, dofs, weights, p, x, xd)
        for i in range(3):
            x_out[p, i] = x[i]
            n_out[p, i] = 0.0
        gap_out[p] = np.inf
        states[p] = FREE
        for i in range(3):
            F_out[p, i] = 0.0
        if want_tangent:
            for a in range(3 * B):
                for b in range(3 * B):
                    K[p, a, b] = 0.0
                    D[p, a, b] = 0.0
        if x[2] - _surface(x[0], x[1], base, features)[0] > offsets[p] + skip_height:
            continue
        if _project(x, base, features, c, n, N) < 0:
            return p
        distance = n[0] * (x[0] - c[0]) + n[1] * (x[1] - c[1]) + n[2] * (x[2] - c[2])
        above = x[2] - _surface(x[0], x[1], base, features)[0]
        if (above > 0.0) != (distance > 0.0) and abs(distance) > 1e-12:
            return p  # a stationary point on the wrong side: not the closest point of the surface
        gap = distance - offsets[p]
        rate = 0.0
        for i in range(3):
            rate += n[i] * xd[i]
            rel[i] = x[i] - anchors[p, i]
            n_out[p, i] = n[i]
        gap_out[p] = gap
        s = point_law(n, gap, rate, rel, xd, k_n[p], c_n[p], k_t[p], c_t[p], friction[0, p], friction[1, p], prev[p], F, dFx, dFv)
        states[p] = s
        if s == FREE:
            continue
        for i in range(3):
            F_out[p, i] = F[i]
        for j in range(B):
            wj = weights[p, j]
            for i in range(3):
                f[dofs[p, 3 * j + i]] += wj * F[i]
        if not want_tangent:
            continue
        # The turning normal's terms (module docstring), added to point_law's fixed-normal Jacobian.
        f_n = 0.0
        for i in range(3):
            f_n += F[i] * n[i]
            w[i] = k_t[p] * rel[i] + c_t[p] * xd[i]
        nw = n[0] * w[0] + n[1] * w[1] + n[2] * w[2]
        for j in range(3):
            Ntw[j] = N[0, j] * w[0] + N[1, j] * w[1] + N[2, j] * w[2]
            e[j] = -c_n[p] * (N[0, j] * xd[0] + N[1, j] * xd[1] + N[2, j] * xd[2])
        for i in range(3):
            for j in range(3):
                dFx[i, j] += f_n * N[i, j] + n[i] * e[j]
        if s == STICK:
            for i in range(3):
                for j in range(3):
                    dFx[i, j] += nw * N[i, j] + n[i] * Ntw[j]
        else:
            ft = np.empty(3)
            for i in range(3):
                ft[i] = F[i] - f_n * n[i]
            t_norm = 0.0
            trial = np.empty(3)
            for i in range(3):
                trial[i] = -(w[i] - n[i] * nw)
                t_norm += trial[i] * trial[i]
            t_norm = np.sqrt(t_norm)
            mu_k = friction[1, p]
            for i in range(3):
                that_i = trial[i] / t_norm
                for j in range(3):
                    turn = nw * N[i, j] + n[i] * Ntw[j]
                    proj_turn = turn
                    for m in range(3):
                        proj_turn -= that_i * (trial[m] / t_norm) * (nw * N[m, j] + n[m] * Ntw[j])
                    dFx[i, j] += mu_k * that_i * e[j] + mu_k * f_n / t_norm * proj_turn
        point_blocks(weights, p, dFx, dFv, K, D)
    return -1


class HeightFieldTerm(NamedTuple):
    """One slave set of a HeightFieldContact as a compiled force term (physics.force_terms).

    Attributes:
        dofs, weights, points: the set's layout as in _heightfield_kernel.
        base (1,) [m], features (F, 5), skip_height (1,) [m]: the field.
        friction (2, P), anchors (P, 3), previous (P,): the state's, copied in by bind_term.
        states (P,), forces (P, 3), positions (P, 3), normals (P, 3), gaps (P,): point outputs.
        failed: (1,) the set's point whose projection failed in the last pass (-1: none).
        blocks: the set's tangent blocks and their pattern positions.
    """

    dofs: np.ndarray
    weights: np.ndarray
    points: np.ndarray
    base: np.ndarray
    features: np.ndarray
    skip_height: np.ndarray
    friction: np.ndarray
    anchors: np.ndarray
    previous: np.ndarray
    states: np.ndarray
    forces: np.ndarray
    positions: np.ndarray
    normals: np.ndarray
    gaps: np.ndarray
    failed: np.ndarray
    blocks: BlockTangent


@term_kernel(HeightFieldTerm)
@njit(cache=True)
def heightfield_term(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
    """The set's contact forces into applied (and a K + b D into combined), as
    HeightFieldContact.evaluate; status 1 if a projection failed (term.failed says which point)."""
    blocks = term.blocks
    failed = _heightfield_kernel(
        q, v, term.dofs, term.weights, term.points, term.friction, term.base[0], term.features, term.skip_height[0], term.anchors, term.previous,
        tangent, applied, blocks.K, blocks.D, term.states, term.forces, term.positions, term.normals, term.gaps,
    )
    term.failed[0] = failed
    if failed >= 0:
        return 1
    if tangent:
        scatter_tangent(blocks, a, b, velocities, combined)
    return 0


# ---- the effect -----------------------------------------------------------------------------------
class HeightFieldContact(GroundContact):
    """Penalty contact with Coulomb stick-slip friction between a HeightField and slave point
    sets (physics.effects.contact.SlavePoints); arguments after `field` as GroundContact's, and
    capacity: the most features a field given to set_field may have (None: the first field's).
    The history (anchors in world coordinates, states, forces) lives in extras["contact/<name>"];
    the measurements add each point's normal at its closest point."""

    def __init__(self, field: HeightField, slaves, normal_stiffness=1e7, tangential_stiffness=None, mu_s=0.6, mu_k=None, normal_damping=0.0, tangential_damping=0.0, named_points=None, name="ground", friction_field=None, capacity: int | None = None):
        if not isinstance(field, HeightField):
            raise TypeError(f"field must be a HeightField, got {type(field).__name__}")
        # No stick recovery on a height field (its history keeps no stops): the plain stick spring.
        super().__init__(Plane((0.0, 0.0, field.base)), slaves, normal_stiffness, tangential_stiffness, mu_s, mu_k, normal_damping, tangential_damping, named_points, name, friction_field, stick_recovery=0.0)
        n_features = len(field.modes) + len(field.steps) + len(field.bumps)
        if capacity is None:
            capacity = n_features
        if not isinstance(capacity, int) or capacity < n_features:
            raise ValueError(f"capacity must be an int >= the field's {n_features} features, got {capacity!r}")
        # The kernels' inputs live in arrays the compiled terms share, so set_field changes the
        # ground without rebuilding the scene's terms: base (1,) [m], features (capacity, 5)
        # (unused rows of kind NONE), skip height (1,) [m].
        self._base = np.zeros(1)
        self._features = np.zeros((capacity, 5))
        self._skip = np.zeros(1)
        self._max_offset = float(np.max(np.concatenate([s.offsets for s in self.slaves])))
        self.set_field(field)

    def set_field(self, field: HeightField) -> None:
        """Replace the ground by `field` (in place, e.g. per episode): at most `capacity` features.
        The contact history is kept; a point's anchor is a world point, so a point that sticks
        stays attached where it is."""
        if not isinstance(field, HeightField):
            raise TypeError(f"field must be a HeightField, got {type(field).__name__}")
        rows = field.feature_array()
        if rows.shape[0] > self._features.shape[0]:
            raise ValueError(f"the field has {rows.shape[0]} features, more than this contact's capacity {self._features.shape[0]}")
        self.field = field
        self._base[0] = field.base
        self._features[:] = 0.0
        self._features[:, 0] = NONE
        self._features[: rows.shape[0]] = rows
        self._skip[0] = (self._max_offset + CONTACT_MARGIN) * (math.sqrt(1.0 + field.max_slope**2) - 1.0) + CONTACT_MARGIN
        self._normals = None  # the last _run's per point normals (P, 3) and gaps (P,)

    def _set_term(self, dofs, weights, points, blocks):
        """The HeightFieldTerm of one slave set (GroundContact.compiled_term builds one per set)."""
        P = dofs.shape[0]
        return HeightFieldTerm(
            dofs, weights, points, self._base, self._features, self._skip, np.zeros((2, P)), np.zeros((P, 3)),
            np.zeros(P, dtype=np.int64), np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)), np.zeros((P, 3)), np.zeros(P), np.full(1, -1, dtype=np.int64), blocks,
        )

    def term_failure(self, term) -> None:
        """Raise the ConvergenceError of a HeightFieldTerm whose projection failed."""
        p = int(term.failed[0])
        raise ConvergenceError(self._projection_failure(p, term.positions[p]))

    @staticmethod
    def _projection_failure(point: int, position) -> str:
        return (f"the closest-point projection of contact point {point} at {np.round(position, 6).tolist()} m onto the height field did not converge "
                "or found a point on the wrong side of the ground (a point deep below a sharply curved part of it)")

    def _run(self, ctx: EvaluationContext, history, want_tangent: bool, f, scratch: bool = False):
        """As GroundContact._run, on the height field; also keeps the points' normals and gaps."""
        v = ctx.v if ctx.v is not None else np.zeros_like(ctx.q)
        P = self.n_points
        states, forces, positions = np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3))
        normals, gaps = np.zeros((P, 3)), np.zeros(P)
        f_target = f if f is not None else np.zeros_like(ctx.q)
        friction = self.point_friction(history)
        blocks = []
        for k, (dofs, (w, points)) in enumerate(zip(self._dofs(ctx.scene), self._per_set)):
            a, b = self._starts[k], self._starts[k + 1]
            m, width = dofs.shape
            K = np.empty((m, width, width)) if want_tangent else _NO_BLOCKS
            D = np.empty((m, width, width)) if want_tangent else _NO_BLOCKS
            failed = _heightfield_kernel(
                ctx.q, v, dofs, w, points, np.ascontiguousarray(friction[:, a:b]), self._base[0], self._features, self._skip[0],
                history.anchor[a:b], history.state[a:b], want_tangent, f_target, K, D, states[a:b], forces[a:b], positions[a:b], normals[a:b], gaps[a:b],
            )
            if failed >= 0:
                raise ConvergenceError(self._projection_failure(a + failed, positions[a + failed]), time=float(ctx.t))
            blocks.append((K, D if self.penalty.damped else None))
        self._normals = (normals, gaps)
        return states, forces, positions, blocks

    def _converged(self, ctx, history) -> ContactHistory:
        states, forces, positions, _ = self._run(ctx, history, False, None)
        normals, _ = self._normals
        normal = np.einsum("pc,pc->p", forces, normals)[:, None] * normals
        friction = forces - normal
        anchor = np.where((states == FREE)[:, None], positions, history.anchor)
        slip = states == SLIP
        anchor[slip] = positions[slip] + friction[slip] / self._kt_areas[slip, None]  # as physics.effects.friction.slip_anchor
        return ContactHistory(anchor, states, normal, friction, float(ctx.t))

    def potential_energy(self, ctx: EvaluationContext) -> float:
        """Elastic energy of the penalty springs [J] (as GroundContact's, with each point's gap
        along its own normal)."""
        states, forces, _, _ = self._run(ctx, self._history(ctx), False, None)
        normals, gaps = self._normals
        kn = np.concatenate([points[1] for _, points in self._per_set])
        pen = np.where((states != FREE) & (gaps < 0.0), -gaps, 0.0)
        ft = forces - np.einsum("pc,pc->p", forces, normals)[:, None] * normals
        return float(0.5 * np.sum(kn * pen**2) + 0.5 * np.sum(np.einsum("pc,pc->p", ft, ft) / self._kt_areas))

    def measurements(self, ctx: EvaluationContext) -> dict:
        """GroundContact's measurements; total_normal is the sum of the normal forces' magnitudes
        [N] (each along its own normal) and total_force the resultant of all contact forces (3,) [N]."""
        out = super().measurements(ctx)
        h = self._history(ctx)
        out["total_normal"] = float(np.linalg.norm(h.normal_force, axis=1).sum())
        out["total_force"] = h.normal_force.sum(axis=0) + h.friction_force.sum(axis=0)
        return out
