"""Water on a plate: resistive-force hydrodynamics (drag per surface element) and buoyancy.

The resistive model that undulating-fin studies use for the fluid (Sfakiotakis et al., IEEE J.
Oceanic Eng. 24 (1999) 237, after Taylor's resistive theory): each surface element dA of the
plate feels a normal and a tangential drag from its velocity relative to the water,

    df = -1/2 rho (C_n |v_n| v_n + C_t |v_t| v_t) dA,   v_rel = v - u,
    v_n = (v_rel . n) n,   v_t = v_rel - v_n,

n the unit normal of the mid-surface, u the current, dA the current area element |r_x x r_y| dA0.
With buoyancy the submerged volume's displaced weight acts upward: df = rho g h dA e_up (h the
plate thickness). Only the part of the plate below the free surface is wetted: the force is
integrated over quadrature points, each counted where it lies below the surface, e_up . r < level
(a point on the surface counts as dry), so a partly submerged element feels the share of its
points that are wetted. e_up is the world's up in the frame the plate is simulated in: (0, 0, 1)
makes the surface the plane z = level; on a slope whose frame is tilted (the ground stays z = 0,
gravity tilts: physics.fin.FinSpec.gravity_vector) the horizontal free surface is a tilted plane
of that frame, e_up = -g / |g|.

Added mass (optional, `added_mass` m_a per unit area [kg/m^2]): the water accelerated with the
plate's normal motion, the inertia m_a (a . n) n dA per wetted area element, i.e. the mass blocks

    M_a,e = Int_wet m_a S^T n n^T S dA

added to the scene's mass matrix (Effect.mass_blocks). They are evaluated at the configuration at
the start of each step and held over it (the normal and the wetted share lag by one step; the
fluid momentum's change d(M_a)/dt v is not modelled). For a strip of width b moving normal to
itself, strip theory gives pi/4 rho b^2 per unit length, m_a = pi rho b / 4 per unit area.

The generalised force of the element is Q_e = Int S^T df over the element (S the element's ANCF
shape functions); its tangent (-dQ/dq, -dQ/dv, per element) is computed by complex-step
differentiation in the element's 27 coordinates and 27 velocities, exact to round-off (Squire &
Trapp, SIAM Rev. 40 (1998) 110; |v_n| is written sqrt(v_n . v_n), whose principal branch makes
the complex step exact at v_n = 0 too).

A scene without this effect computes none of it: the effect is evaluated only where a scene
lists it (Scene.evaluate's loop; it offers no compiled term).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from physics.effects.base import Effect, EvaluationContext
from physics.elements.ancf_triangle import quadrature_data

_COMPLEX_STEP = 1e-30  # nothing is subtracted, so any tiny step is exact


UP = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Water:
    """The fluid: density [kg/m^3], the free surface up . r = level [m] (inf: everything
    submerged), the current (3,) [m/s], gravity [m/s^2] (for buoyancy, along -up) and up (3,), the
    world's up direction in the simulation frame (normalised here; default (0, 0, 1): the surface
    is z = level)."""

    density: float = 1000.0
    level: float = math.inf
    current: tuple = (0.0, 0.0, 0.0)
    gravity: float = 9.81
    up: tuple = UP

    def __post_init__(self) -> None:
        if not (math.isfinite(self.density) and self.density > 0.0):
            raise ValueError(f"water density must be a finite positive number, got {self.density!r}")
        if math.isnan(self.level):
            raise ValueError("the water level must be a number (inf: everything submerged)")
        current = np.asarray(self.current, dtype=float)
        if current.shape != (3,) or not np.all(np.isfinite(current)):
            raise ValueError(f"the current must be a finite 3-vector [m/s], got {self.current!r}")
        object.__setattr__(self, "current", tuple(float(c) for c in current))
        if not (math.isfinite(self.gravity) and self.gravity >= 0.0):
            raise ValueError(f"gravity must be a finite number >= 0, got {self.gravity!r}")
        up = np.asarray(self.up, dtype=float)
        length = float(np.linalg.norm(up)) if up.shape == (3,) and np.all(np.isfinite(up)) else 0.0
        if not length > 0.0:
            raise ValueError(f"up must be a finite, nonzero 3-vector (the world's up in the simulation frame), got {self.up!r}")
        object.__setattr__(self, "up", tuple(float(c) for c in up / length))

    @property
    def vertical(self) -> bool:
        """True when up is +Z, the free surface the plane z = level."""
        return self.up == UP


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2], a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _dot(a, b):
    """a . b over the last axis (length 3), summed left to right as np.sum does for three terms,
    without its reduction machinery (the drag's hot loop calls it on small arrays)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


class ResistiveDrag(Effect):
    """Resistive-force drag (and optionally buoyancy) of water on a plate (module docstring).

    Args:
        plate: the Plate.
        water: the Water.
        normal_coefficient: C_n [-] > 0, the drag coefficient of motion normal to the surface (0
            allowed with added mass: water that only adds inertia).
        tangential_coefficient: C_t [-] >= 0, of motion along it.
        buoyancy: add the displaced water's weight rho g h dA (along water.up) of the wetted points.
        added_mass: m_a [kg/m^2] >= 0, the added mass per wetted area of normal motion (0: none).
        quadrature: the rule integrating the drag over each element (physics.elements.quadrature);
            gauss6 integrates the drag of a rigid rotation about an edge (degree 3) exactly.
        name: the effect's name, the prefix of its measurements in Scene.measurements.
    """

    name = "resistive-drag"

    def __init__(self, plate, water: Water, normal_coefficient: float = 2.0, tangential_coefficient: float = 0.0, buoyancy: bool = False, quadrature: str = "gauss6", name: str = "resistive-drag", added_mass: float = 0.0):
        if not isinstance(water, Water):
            raise TypeError(f"water must be a Water, got {type(water).__name__}")
        for label, value, positive in (("normal_coefficient", normal_coefficient, added_mass == 0.0), ("tangential_coefficient", tangential_coefficient, False), ("added_mass", added_mass, False)):
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0 or (positive and value == 0.0):
                raise ValueError(f"{label} must be a finite number {'> 0' if positive else '>= 0'}, got {value!r}")
        self.name = name
        self.plate = plate
        self.bodies = [plate]
        self.water = water
        self.normal_coefficient = float(normal_coefficient)
        self.tangential_coefficient = float(tangential_coefficient)
        self.buoyancy = bool(buoyancy)
        self.added_mass = float(added_mass)
        self.adds_mass = self.added_mass > 0.0
        qd = quadrature_data(plate.mesh.nodes[plate.mesh.triangles], quadrature)
        self._N, self._Nx, self._Ny = qd.shape.N, qd.shape.Nx, qd.shape.Ny  # (E, P, 9)
        self._NT = np.ascontiguousarray(self._N.transpose(0, 2, 1))  # (E, 9, P)
        self._weights = qd.weights  # (E, P) reference area per point [m^2]
        self._current = np.asarray(water.current)
        self._up = np.asarray(water.up)
        self._steps = tuple(self._unit_steps(shape) for shape in (self._N, self._Nx, self._Ny))  # each (27, E, P, 3)

    def _dofs(self, scene) -> np.ndarray:
        return scene.offset(self.plate) + self.plate.element_coordinates  # (E, 27)

    def coupling(self, scene):
        return [self._dofs(scene)]

    def _kinematics(self, e, ed):
        """(r, r_x, r_y, v_rel), each (E, P, 3), at the quadrature points of element coordinates
        e and velocities ed (E, 9, 3)."""
        return self._N @ e, self._Nx @ e, self._Ny @ e, self._N @ ed - self._current

    def _point_forces(self, r, rx, ry, v):
        """(forces (E, P, 3) [N] at the quadrature points, wetted (E, P) bool) from the points'
        kinematics (_kinematics), real or complex."""
        c = _cross(rx, ry)
        area = np.sqrt(_dot(c, c))  # |r_x x r_y|: current area per reference area
        n = c / area[..., None]
        vn = _dot(v, n)
        vt = v - vn[..., None] * n
        speed_t = np.sqrt(_dot(vt, vt))
        speed_n = np.sqrt(vn * vn)
        # The default surface reads z itself: the same operations as before up existed, bit for bit.
        height = r[..., 2].real if self.water.vertical else r.real @ self._up
        wet = height < self.water.level
        dA = np.where(wet, area * self._weights, 0.0)
        half_rho = 0.5 * self.water.density
        force = -half_rho * dA[..., None] * (self.normal_coefficient * (speed_n * vn)[..., None] * n + self.tangential_coefficient * speed_t[..., None] * vt)
        if self.buoyancy:
            force = force + np.multiply.outer(self.water.density * self.water.gravity * self.plate.thickness * dA, self._up)
        return force, wet

    def _project(self, force):
        """(..., E, 27) generalised forces sum_p S_p^T f_p of point forces (..., E, P, 3)."""
        return (self._NT @ force).reshape(*force.shape[:-2], 27)

    @staticmethod
    def _unit_steps(shape):
        """(27, E, P, 3): for coordinate k = 3 a + d of an element, shape function a (E, P, 9)
        in component d, zero in the others (the points' change per unit change of coordinate k)."""
        E, P, _ = shape.shape
        out = np.zeros((9, 3, E, P, 3))
        for d in range(3):
            out[:, d, :, :, d] = shape.transpose(2, 0, 1)
        return out.reshape(27, E, P, 3)

    def element_forces(self, e, ed):
        """(E, 27) generalised forces Q_e = sum_p S_p^T f_p [N, N m] of element coordinates e and
        velocities ed (E, 9, 3), real or complex."""
        return self._project(self._point_forces(*self._kinematics(e, ed))[0])

    def _element_state(self, ctx: EvaluationContext):
        dofs = self._dofs(ctx.scene)
        E = dofs.shape[0]
        v = ctx.v if ctx.v is not None else np.zeros_like(ctx.q)
        return dofs, ctx.q[dofs].reshape(E, 9, 3), v[dofs].reshape(E, 9, 3)

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """Add the drag (and buoyancy) to f; with want_tangent return [(K, D)], (E, 27, 27)
        blocks of -dQ/dq and -dQ/dv (complex steps)."""
        if self.normal_coefficient == 0.0 and self.tangential_coefficient == 0.0 and not self.buoyancy:
            return [(None, None)] if want_tangent else None  # inertia only (mass_blocks)
        dofs, e, ed = self._element_state(ctx)
        np.add.at(f, dofs, self.element_forces(e, ed))
        if not want_tangent:
            return None
        # A complex step in coordinate k = (node slot a, component d) moves only component d of
        # the points' kinematics, by i h times shape function a: all 27 steps at once, along a
        # leading axis, instead of recomputing the kinematics per coordinate.
        r, rx, ry, v = (x.astype(complex) for x in self._kinematics(e, ed))
        h = 1j * _COMPLEX_STEP
        dN, dNx, dNy = self._steps
        by_position = self._point_forces(r + h * dN, rx + h * dNx, ry + h * dNy, v)[0]
        by_velocity = self._point_forces(r, rx, ry, v + h * dN)[0]
        K = -self._project(by_position).imag.transpose(1, 2, 0) / _COMPLEX_STEP
        D = -self._project(by_velocity).imag.transpose(1, 2, 0) / _COMPLEX_STEP
        return [(K, D)]

    def mass_blocks(self, ctx: EvaluationContext) -> list[np.ndarray] | None:
        """[(E, 27, 27)] the added-mass blocks M_a,e = sum_p m_a dA_p S_p^T n_p n_p^T S_p over the
        wetted quadrature points at ctx (dA_p the current area), or None without added mass."""
        if not self.adds_mass:
            return None
        _, e, ed = self._element_state(ctx)
        r, rx, ry, _ = self._kinematics(e, ed)
        c = _cross(rx, ry)
        area = np.sqrt(_dot(c, c))
        n = c / area[..., None]
        height = r[..., 2] if self.water.vertical else r @ self._up
        weight = np.where(height < self.water.level, self.added_mass * area * self._weights, 0.0)  # (E, P) [kg]
        E = weight.shape[0]
        # (E, 9, 3, 9, 3): sum_p w_p N_pa n_pd N_pb n_pc, the layout of coordinate 3 a + d.
        Nn = self._N[:, :, :, None] * n[:, :, None, :]  # (E, P, 9, 3)
        blocks = np.einsum("ep,epad,epbc->eadbc", weight, Nn, Nn)
        return [blocks.reshape(E, 27, 27)]

    def measurements(self, ctx: EvaluationContext) -> dict:
        """force (3,) [N]: the total fluid force on the plate; wetted_fraction: the share of the
        plate's reference area whose quadrature points lie below the free surface."""
        _, e, ed = self._element_state(ctx)
        force, wet = self._point_forces(*self._kinematics(e, ed))
        return {"force": force.sum(axis=(0, 1)), "wetted_fraction": float(self._weights[wet].sum() / self._weights.sum())}
