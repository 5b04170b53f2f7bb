"""Kelvin-Voigt material damping of a plate (see physics/elements/viscous.py)."""

from __future__ import annotations

import math

import numpy as np

from physics.effects.base import Effect, EvaluationContext
from physics.elements.kernels import plate_material_tangents
from physics.elements.viscous import plate_viscous_forces
from physics.errors import PhysicsError
from physics.materials import bending_matrix, membrane_matrix
from physics.solvers.assembly import scatter_vectors


class KelvinVoigtDamping(Effect):
    """Viscous stresses tau D eps_dot (membrane) and tau D_kap kappa_dot (bending) in a plate.

    Args:
        plate: the Plate.
        retardation_time: tau [s] >= 0 (membrane); bending_retardation_time: tau_b [s] (default tau).
    Measurements: "power" [W], the rate of energy dissipated (>= 0).
    """

    name = "kelvin-voigt"

    def __init__(self, plate, retardation_time: float, bending_retardation_time: float | None = None):
        tau_b = retardation_time if bending_retardation_time is None else bending_retardation_time
        for pname, value in (("retardation_time", retardation_time), ("bending_retardation_time", tau_b)):
            if not isinstance(value, (int, float, np.floating)) or not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{pname} must be a finite number >= 0, got {value!r}")
        self.body = plate
        self.bodies = [plate]
        self._Dm = retardation_time * membrane_matrix(plate.material, plate.thickness)  # [N s/m]
        self._Db = tau_b * bending_matrix(plate.material, plate.thickness)  # [N m s]

    def _forces(self, ctx: EvaluationContext):
        """(dofs (E, 27), viscous element forces fe (E, 27) [N, N m], dissipated power (E,) [W])."""
        plate = self.body
        dofs = plate.element_coordinates + ctx.scene.offset(plate)
        E = plate.n_elements
        fe = np.empty((E, 27))
        power = np.empty(E)
        status = np.zeros(E, dtype=np.int64)
        phi, weights = plate.kernel_data()[:2]
        plate_viscous_forces(ctx.q, ctx.v, dofs, phi, weights, self._Dm, self._Db, fe, power, status)
        self._check(status)
        return dofs, fe, power

    def _check(self, status: np.ndarray) -> None:
        if status.any():
            raise PhysicsError(f"Kelvin-Voigt damping: element {int(np.flatnonzero(status)[0])} of {self.body.name!r} folded")

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        """The viscous force into f; with want_tangent [(None, C (E, 27, 27) [N s/m])], its
        velocity tangent per element. Nothing without velocities (statics)."""
        if ctx.v is not None:
            dofs, fe, _ = self._forces(ctx)
            fe *= -1.0
            scatter_vectors(fe, dofs, f)
        if not want_tangent:
            return None
        return [(None, self.velocity_tangent(ctx) if ctx.v is not None else None)]

    def velocity_tangent(self, ctx: EvaluationContext) -> np.ndarray:
        """(E, 27, 27) the viscous force's velocity tangent per element [N s/m] at ctx.q."""
        plate = self.body
        dofs = plate.element_coordinates + ctx.scene.offset(plate)
        Ce = np.empty((plate.n_elements, 27, 27))
        status = np.zeros(plate.n_elements, dtype=np.int64)
        phi, weights = plate.kernel_data()[:2]
        plate_material_tangents(ctx.q, dofs, phi, weights, self._Dm, self._Db, Ce, status)
        self._check(status)
        return Ce

    def coupling(self, scene):
        return [self.body.element_coordinates + scene.offset(self.body)]

    def body_damping_moduli(self):
        return self.body, self._Dm, self._Db

    def measurements(self, ctx: EvaluationContext) -> dict:
        if ctx.v is None:
            return {"power": 0.0}
        return {"power": float(self._forces(ctx)[2].sum())}


class RayleighDamping(Effect):
    """Rayleigh damping f = -(alpha M + beta K_m) v of a plate.

    K_m is the material stiffness B^T D B at the current configuration (the small-strain moduli),
    i.e. the stiffness-proportional part is Kelvin-Voigt damping with tau = beta: unlike a fixed
    reference stiffness it does not damp rigid rotations. The mass-proportional part damps every
    motion (like drag).

    Args:
        plate: the Plate; alpha: [1/s] >= 0; beta: [s] >= 0.
    Measurements: "power" [W] dissipated.
    """

    name = "rayleigh"

    def __init__(self, plate, alpha: float, beta: float):
        from physics.effects.springs import MassDamping

        self.body = plate
        self.bodies = [plate]
        self._mass = MassDamping([plate], alpha)
        self._stiffness = KelvinVoigtDamping(plate, beta)

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool):
        self._mass.evaluate(ctx, f, False)
        self._stiffness.evaluate(ctx, f, False)
        if not want_tangent:
            return None
        if ctx.v is None:
            return [(None, None)]
        return [(None, self._mass.velocity_tangent() + self._stiffness.velocity_tangent(ctx))]

    def coupling(self, scene):
        return self._stiffness.coupling(scene)  # the same element blocks as the mass part

    def measurements(self, ctx: EvaluationContext) -> dict:
        return {"power": self._mass.measurements(ctx)["power"] + self._stiffness.measurements(ctx)["power"]}
