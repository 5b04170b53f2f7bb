"""Unit tests of physics.materials and of the Plate's parameter validation.

References: the strain-energy densities of docs/formulation.md, eqs. (2.4)-(2.8) (St. Venant-Kirchhoff plane stress;
incompressible neo-Hookean and Mooney-Rivlin membranes with C33 = 1/det C, Kiendl et al. 2015),
coded independently here and compared with the kernels' energy on homogeneous states, which the
element represents exactly (it reproduces every linear field); the uniaxial nominal stress
P = mu (lambda - lambda^-2) (neo-Hookean) and 2 (lambda - lambda^-2)(c1 + c2/lambda) (Mooney-Rivlin).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics import QUADRATURE_RULES, MooneyRivlin, NeoHookean, Plate, SaintVenantKirchhoff, mesh_from_arrays, rectangle_mesh
from physics.materials import bending_matrix, membrane_matrix

NAN = float("nan")
INF = float("inf")


# ---------------------------------------------------------------------------------------------
# Parameter validation
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("E", [0.0, -1.0e5, NAN, INF, -INF])
def test_svk_rejects_bad_youngs_modulus(E):
    with pytest.raises(ValueError, match="youngs_modulus"):
        SaintVenantKirchhoff(youngs_modulus=E, poisson_ratio=0.3)


@pytest.mark.parametrize("nu", [-1.0, -1.5, 0.5, 0.7, NAN, INF])
def test_svk_rejects_poisson_ratio_outside_open_interval(nu):
    with pytest.raises(ValueError, match="poisson_ratio"):
        SaintVenantKirchhoff(youngs_modulus=1.0e5, poisson_ratio=nu)


@pytest.mark.parametrize("nu", [-0.999, 0.0, 0.3, 0.4999])
def test_svk_accepts_poisson_ratio_inside_interval(nu):
    material = SaintVenantKirchhoff(youngs_modulus=1.0e5, poisson_ratio=nu)
    assert material.small_strain_modulus == (1.0e5, nu)


@pytest.mark.parametrize("mu", [0.0, -2.0, NAN, INF])
def test_neo_hookean_rejects_bad_shear_modulus(mu):
    with pytest.raises(ValueError, match="shear_modulus"):
        NeoHookean(shear_modulus=mu)


@pytest.mark.parametrize("c1", [0.0, -1.0, NAN, INF])
def test_mooney_rivlin_rejects_bad_c1(c1):
    with pytest.raises(ValueError, match="c1"):
        MooneyRivlin(c1=c1, c2=1.0)


@pytest.mark.parametrize("c2", [-1.0e-9, -3.0, NAN, INF])
def test_mooney_rivlin_rejects_bad_c2(c2):
    with pytest.raises(ValueError, match="c2"):
        MooneyRivlin(c1=1.0, c2=c2)


def test_mooney_rivlin_accepts_c2_zero_and_small_strain_moduli():
    # docs/formulation.md, eq. (2.10): E = 3 mu (neo-Hookean), E = 6 (c1 + c2) (Mooney-Rivlin), nu = 1/2.
    assert MooneyRivlin(c1=2.0, c2=0.0).small_strain_modulus == (12.0, 0.5)
    assert MooneyRivlin(c1=2.0, c2=1.5).small_strain_modulus == (21.0, 0.5)
    assert NeoHookean(shear_modulus=4.0).small_strain_modulus == (12.0, 0.5)


def test_membrane_and_bending_matrices():
    # Reference: h E/(1-nu^2) [[1, nu, 0], [nu, 1, 0], [0, 0, (1-nu)/2]] and h^2/12 times it.
    E, nu, h = 2.0e5, 0.25, 0.01
    D = E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    material = SaintVenantKirchhoff(E, nu)
    np.testing.assert_allclose(membrane_matrix(material, h), h * D, rtol=1e-15)
    np.testing.assert_allclose(bending_matrix(material, h), h**3 / 12 * D, rtol=1e-15)
    # Incompressible small-strain limit: E/(1 - 1/4) = 4 mu, D_kap = mu h^3/3 [[1, 1/2, 0], ...].
    mu = 3.0
    Dn = bending_matrix(NeoHookean(mu), h)
    np.testing.assert_allclose(Dn, mu * h**3 / 3 * np.array([[1, 0.5, 0], [0.5, 1, 0], [0, 0, 0.25]]), rtol=1e-15)


# ---------------------------------------------------------------------------------------------
# Plate validation
# ---------------------------------------------------------------------------------------------


def small_mesh():
    return rectangle_mesh(1.0, 0.5, 1, 1, pattern="right")


@pytest.mark.parametrize("parameter", ["thickness", "density"])
@pytest.mark.parametrize("value", [0.0, -0.1, NAN, INF])
def test_plate_rejects_bad_thickness_and_density(parameter, value):
    kwargs = {"thickness": 0.01, "density": 1000.0}
    kwargs[parameter] = value
    with pytest.raises(ValueError, match=parameter):
        Plate(small_mesh(), SaintVenantKirchhoff(1.0e5, 0.3), **kwargs)


def test_plate_rejects_unknown_quadrature_naming_the_allowed_rules():
    with pytest.raises(ValueError) as info:
        Plate(small_mesh(), SaintVenantKirchhoff(1.0e5, 0.3), 0.01, 1000.0, quadrature="simpson")
    message = str(info.value)
    assert "simpson" in message
    for name in QUADRATURE_RULES:
        assert name in message


def test_plate_rejects_non_material_and_non_mesh():
    with pytest.raises(TypeError):
        Plate(small_mesh(), {"E": 1.0}, 0.01, 1000.0)
    with pytest.raises(TypeError):
        Plate(np.zeros((3, 2)), SaintVenantKirchhoff(1.0e5, 0.3), 0.01, 1000.0)


@pytest.mark.parametrize("rule", QUADRATURE_RULES)
def test_plate_accepts_every_rule(rule):
    plate = Plate(small_mesh(), NeoHookean(1.0e4), 0.01, 1000.0, quadrature=rule)
    assert plate.quadrature == rule
    assert plate.n_coordinates == 9 * 4


# ---------------------------------------------------------------------------------------------
# Material laws through the kernels, on homogeneous states
# ---------------------------------------------------------------------------------------------

THICKNESS = 0.02


def distorted_mesh():
    nodes = np.array([[0.0, 0.0], [1.2, 0.1], [1.0, 0.8], [0.1, 1.1], [0.55, 0.45]])
    triangles = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return mesh_from_arrays(nodes, triangles)


def homogeneous_coordinates(plate: Plate, Fdef: np.ndarray) -> np.ndarray:
    """Coordinates of r = Fdef (x, y) (Fdef 3x2): positions Fdef X, slopes the two columns."""
    X = plate.mesh.nodes
    q = np.zeros((plate.mesh.n_nodes, 3, 3))
    q[:, 0] = X @ Fdef.T
    q[:, 1] = Fdef[:, 0]
    q[:, 2] = Fdef[:, 1]
    return q.ravel()


def energy(plate: Plate, q: np.ndarray) -> float:
    return float(plate.elastic_forces(q, plate.element_coordinates, False)[2].sum())


def svk_density(E, nu, C):
    """h psi [J/m^2] of St. Venant-Kirchhoff plane stress."""
    eps = np.array([0.5 * (C[0, 0] - 1), 0.5 * (C[1, 1] - 1), C[0, 1]])
    D = E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    return THICKNESS * 0.5 * eps @ D @ eps


def mooney_rivlin_density(c1, c2, C):
    """h psi [J/m^2], psi = c1 (I1 - 3) + c2 (I2 - 3), C33 = 1/det C."""
    J = np.linalg.det(C)
    C33 = 1.0 / J
    I1 = np.trace(C) + C33
    I2 = J + C33 * np.trace(C)
    return THICKNESS * (c1 * (I1 - 3) + c2 * (I2 - 3))


DEFORMATIONS = [
    np.array([[1.3, 0.2], [-0.1, 0.9], [0.4, 0.3]]),  # stretch, shear and out-of-plane tilt
    np.array([[0.7, 0.0], [0.0, 1.6], [0.0, 0.0]]),  # biaxial, one direction compressed
]


@pytest.mark.parametrize("Fdef", DEFORMATIONS, ids=["general", "biaxial"])
@pytest.mark.parametrize(
    "material, density",
    [
        (SaintVenantKirchhoff(1.0e5, 0.3), lambda C: svk_density(1.0e5, 0.3, C)),
        (NeoHookean(2.0e4), lambda C: mooney_rivlin_density(1.0e4, 0.0, C)),
        (MooneyRivlin(1.5e4, 5.0e3), lambda C: mooney_rivlin_density(1.5e4, 5.0e3, C)),
    ],
    ids=["svk", "neo-hookean", "mooney-rivlin"],
)
def test_energy_of_homogeneous_states_matches_the_law(material, density, Fdef):
    plate = Plate(distorted_mesh(), material, THICKNESS, 1000.0)
    C = Fdef.T @ Fdef
    expected = plate.mesh.total_area * density(C)
    # The state is exactly representable and has zero curvature, so the kernel energy is the
    # density times the area. 1e-11 relative: round-off of the invariants and the quadrature sum.
    np.testing.assert_allclose(energy(plate, homogeneous_coordinates(plate, Fdef)), expected, rtol=1e-11)


@pytest.mark.parametrize("material", [NeoHookean(2.0e4), MooneyRivlin(1.5e4, 5.0e3)], ids=["neo-hookean", "mooney-rivlin"])
@pytest.mark.parametrize("stretch", [0.8, 1.5, 2.5])
def test_uniaxial_nominal_stress_from_the_kernel_energy(material, stretch):
    # Uniaxial tension of an incompressible membrane with free lateral edges: in-plane lateral
    # stretch lambda^-1/2. The energy W(l1, l2) = A h psi is stationary in l2 there, and
    # dW/dl1 = A h P. P from the helper is compared with central differences of the kernel energy.
    plate = Plate(distorted_mesh(), material, THICKNESS, 1000.0)
    A = plate.mesh.total_area

    def W(l1, l2):
        return energy(plate, homogeneous_coordinates(plate, np.array([[l1, 0.0], [0.0, l2], [0.0, 0.0]])))

    lateral = stretch**-0.5
    d = 1e-5
    dW1 = (W(stretch + d, lateral) - W(stretch - d, lateral)) / (2 * d)
    dW2 = (W(stretch, lateral + d) - W(stretch, lateral - d)) / (2 * d)
    P = material.nominal_uniaxial_stress(stretch)
    scale = A * THICKNESS * abs(P)
    # Central differences, step 1e-5: truncation ~1e-10 relative, round-off ~1e-16 W / d ~ 1e-11;
    # tolerance 1e-7 relative to A h |P|.
    assert abs(dW1 - A * THICKNESS * P) <= 1e-7 * scale
    assert abs(dW2) <= 1e-7 * scale


def test_neo_hookean_is_mooney_rivlin_with_c2_zero():
    mu = 2.0e4
    for Fdef in DEFORMATIONS:
        nh = Plate(distorted_mesh(), NeoHookean(mu), THICKNESS, 1000.0)
        mr = Plate(distorted_mesh(), MooneyRivlin(mu / 2, 0.0), THICKNESS, 1000.0)
        q = homogeneous_coordinates(nh, Fdef)
        fn, Kn, en = nh.elastic_forces(q, nh.element_coordinates, True)
        fm, Km, em = mr.elastic_forces(q, mr.element_coordinates, True)
        # Same law, same arithmetic: identical to round-off (1e-12 relative).
        np.testing.assert_allclose(en, em, rtol=1e-12)
        np.testing.assert_allclose(fn, fm, rtol=0, atol=1e-12 * np.abs(fm).max())
        np.testing.assert_allclose(Kn, Km, rtol=0, atol=1e-12 * np.abs(Km).max())
    for lam in (0.5, 1.0, 2.0):
        assert math.isclose(NeoHookean(mu).nominal_uniaxial_stress(lam), MooneyRivlin(mu / 2, 0.0).nominal_uniaxial_stress(lam), rel_tol=1e-14, abs_tol=1e-12)
