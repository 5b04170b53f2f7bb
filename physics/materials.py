"""Plate materials: St. Venant-Kirchhoff and incompressible rubber (neo-Hookean, Mooney-Rivlin).

A material is a small frozen dataclass validated on construction. The kernels see it as an integer
kind and a parameter vector (`kernel_parameters`), so the choice of law is a plain parameter of
the plate and one compiled path serves every law.

Membrane (docs/formulation.md, eqs. (2.1), (2.6)-(2.10)): Green-Lagrange strain eps = [E11, E22, 2 E12] of the mid-surface;
for the incompressible laws the thickness stretch follows from C33 = 1 / det C (Kiendl et al.,
CMAME 2015). Bending is linear in the curvature kappa = [k_xx, k_yy, 2 k_xy] with the small-strain
plane-stress modulus of the law: D_kap = E h^3 / (12 (1 - nu^2)) [[1, nu, 0], [nu, 1, 0], [0, 0, (1-nu)/2]].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Kernel material kinds (see physics/elements/kernels.py).
KIND_SVK = 0
KIND_MOONEY_RIVLIN = 1  # neo-Hookean is Mooney-Rivlin with c2 = 0


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return value


def _plane_stress_matrix(youngs_modulus: float, poisson_ratio: float) -> np.ndarray:
    f = youngs_modulus / (1.0 - poisson_ratio**2)
    nu = poisson_ratio
    return f * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])


@dataclass(frozen=True)
class SaintVenantKirchhoff:
    """St. Venant-Kirchhoff plane stress: S = D eps.

    Attributes:
        youngs_modulus: E [Pa], > 0.
        poisson_ratio: nu [-], in (-1, 0.5).
    """

    youngs_modulus: float
    poisson_ratio: float

    def __post_init__(self) -> None:
        _check_positive("youngs_modulus (E)", self.youngs_modulus)
        nu = float(self.poisson_ratio)
        if not math.isfinite(nu) or not (-1.0 < nu < 0.5):
            raise ValueError(f"poisson_ratio (nu) must lie in (-1, 0.5) for St. Venant-Kirchhoff, got {nu!r}")

    @property
    def small_strain_modulus(self) -> tuple[float, float]:
        """(E, nu) of the small-strain limit [Pa, -]."""
        return float(self.youngs_modulus), float(self.poisson_ratio)

    def kernel_parameters(self) -> tuple[int, np.ndarray]:
        return KIND_SVK, np.array([self.youngs_modulus, self.poisson_ratio], dtype=float)


@dataclass(frozen=True)
class MooneyRivlin:
    """Incompressible Mooney-Rivlin membrane: psi = c1 (I1 - 3) + c2 (I2 - 3).

    Attributes:
        c1: [Pa], > 0.
        c2: [Pa], >= 0.
    Small-strain limit: E = 6 (c1 + c2), nu = 1/2.
    """

    c1: float
    c2: float

    def __post_init__(self) -> None:
        _check_positive("c1", self.c1)
        c2 = float(self.c2)
        if not math.isfinite(c2) or c2 < 0.0:
            raise ValueError(f"c2 must be a finite number >= 0, got {c2!r}")

    @property
    def small_strain_modulus(self) -> tuple[float, float]:
        return 6.0 * (float(self.c1) + float(self.c2)), 0.5

    def kernel_parameters(self) -> tuple[int, np.ndarray]:
        return KIND_MOONEY_RIVLIN, np.array([self.c1, self.c2], dtype=float)

    def nominal_uniaxial_stress(self, stretch: float) -> float:
        """Nominal (first Piola-Kirchhoff) stress of uniaxial tension [Pa], lateral faces free.

        With lambda_1 = lambda, lambda_2 = lambda_3 = lambda^-1/2, the Cauchy stress is
        sigma = 2 (lambda^2 - 1/lambda)(c1 + c2/lambda); the nominal stress is sigma / lambda.
        """
        lam = float(stretch)
        return 2.0 * (lam - lam**-2) * (float(self.c1) + float(self.c2) / lam)


@dataclass(frozen=True)
class NeoHookean:
    """Incompressible neo-Hookean membrane: psi = mu/2 (I1 - 3).

    Attributes:
        shear_modulus: mu [Pa], > 0. Small-strain limit: E = 3 mu, nu = 1/2.
    """

    shear_modulus: float

    def __post_init__(self) -> None:
        _check_positive("shear_modulus (mu)", self.shear_modulus)

    @property
    def small_strain_modulus(self) -> tuple[float, float]:
        return 3.0 * float(self.shear_modulus), 0.5

    def kernel_parameters(self) -> tuple[int, np.ndarray]:
        return KIND_MOONEY_RIVLIN, np.array([0.5 * self.shear_modulus, 0.0], dtype=float)

    def nominal_uniaxial_stress(self, stretch: float) -> float:
        """P = mu (lambda - lambda^-2) [Pa]."""
        lam = float(stretch)
        return float(self.shear_modulus) * (lam - lam**-2)


Material = SaintVenantKirchhoff | NeoHookean | MooneyRivlin


def membrane_matrix(material: Material, thickness: float) -> np.ndarray:
    """(3, 3) small-strain membrane stiffness h D_eps [N/m] (the SVK law uses it at every strain)."""
    E, nu = material.small_strain_modulus
    return thickness * _plane_stress_matrix(E, nu)


def bending_matrix(material: Material, thickness: float) -> np.ndarray:
    """(3, 3) bending stiffness D_kap = h^3/12 D_eps [N m] (linear in the curvature)."""
    E, nu = material.small_strain_modulus
    return thickness**3 / 12.0 * _plane_stress_matrix(E, nu)
