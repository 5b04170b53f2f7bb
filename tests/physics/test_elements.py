"""Unit tests of the ANCF thin-plate triangle: quadrature, shape functions, mass, elastic kernels.

References used below (each test says which one it compares with):
  * exact integrals of monomials in area coordinates, Int_T L1^a L2^b L3^c dA = 2A a! b! c! / (a+b+c+2)!;
  * the interpolation properties of Specht's triangle stated in docs/formulation.md, section 1 (Kronecker
    property, partition of unity, exact complete quadratics);
  * a 6x6 collapsed Gauss rule built here (exact to degree 10 > 8, the degree of S^T S);
  * central finite differences of the kernels' own forces and energies (docs/formulation.md, eqs. (3.4)-(3.8));
  * the small-strain plane-stress matrix D = E/(1-nu^2) [[1, nu, 0], [nu, 1, 0], [0, 0, (1-nu)/2]]
    with E = 3 mu (neo-Hookean) or 6 (c1 + c2) (Mooney-Rivlin), nu = 1/2 (docs/formulation.md, eq. (2.10)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics import (
    QUADRATURE_RULES,
    ElementFailureError,
    MooneyRivlin,
    NeoHookean,
    PhysicsError,
    Plate,
    SaintVenantKirchhoff,
    mesh_from_arrays,
)
from physics.elements.ancf_triangle import element_areas, element_mass_matrices, shape_values
from physics.elements.quadrature import RULE_NAMES, triangle_rule

# A distorted (no right angle, no two equal edges) counter-clockwise triangle [m].
TRIANGLE = np.array([[0.1, -0.2], [1.3, 0.15], [0.4, 0.9]])

POSITION_FUNCTIONS = (0, 3, 6)  # shape-function index 3 i + s with s = 0
SLOPE_X_FUNCTIONS = (1, 4, 7)
SLOPE_Y_FUNCTIONS = (2, 5, 8)

MATERIALS = {
    "svk": SaintVenantKirchhoff(youngs_modulus=1.0e5, poisson_ratio=0.3),
    "neo-hookean": NeoHookean(shear_modulus=3.0e4),
    "mooney-rivlin": MooneyRivlin(c1=1.2e4, c2=4.0e3),
}

# Thick on purpose: h^2/12 is then large enough for the bending terms to matter in every
# finite-difference comparison (the kernels do not care about the physical slenderness).
THICKNESS = 0.2
DENSITY = 1000.0


def area_coordinates(vertices: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(P, 3) area coordinates of the points (x, y) in the triangle `vertices` (3, 2)."""
    A = np.vstack([vertices[:, 0], vertices[:, 1], np.ones(3)])
    return np.linalg.solve(A, np.vstack([x, y, np.ones_like(x)])).T


def random_interior_points(rng, n: int) -> np.ndarray:
    """(n, 3) random area coordinates strictly inside the triangle."""
    L = rng.dirichlet(np.ones(3), size=n)
    return 0.9 * L + 0.1 / 3.0


def five_node_mesh():
    """A small irregular mesh: four distorted triangles around an off-centre node."""
    nodes = np.array([[0.0, 0.0], [1.0, 0.1], [1.1, 0.9], [-0.1, 1.0], [0.45, 0.55]])
    triangles = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return mesh_from_arrays(nodes, triangles)


def make_plate(material, quadrature="radon7"):
    return Plate(five_node_mesh(), material, THICKNESS, DENSITY, quadrature=quadrature)


def field_coordinates(plate: Plate, r, r_x, r_y) -> np.ndarray:
    """Plate coordinates interpolating a 3D field: r, r_x, r_y are callables (x, y) -> (n, 3)."""
    x, y = plate.mesh.nodes[:, 0], plate.mesh.nodes[:, 1]
    q = np.stack([r(x, y), r_x(x, y), r_y(x, y)], axis=1)  # (n, 3 slots, 3)
    return q.ravel()


def large_deformation(plate: Plate, seed: int) -> np.ndarray:
    """A large-deformation state: bent through ~1.4 rad, stretched ~15 % and sheared, plus noise."""
    R = 0.8  # bending radius [m]

    def r(x, y):
        return np.column_stack([R * np.sin(x / R) + 0.2 * y, 1.15 * y + 0.1 * x**2, R * (1 - np.cos(x / R)) + 0.1 * y**2])

    def r_x(x, y):
        return np.column_stack([np.cos(x / R), 0.2 * x, np.sin(x / R)])

    def r_y(x, y):
        return np.column_stack([0.2 + 0 * x, 1.15 + 0 * x, 0.2 * y])

    rng = np.random.default_rng(seed)
    q = field_coordinates(plate, r, r_x, r_y)
    return q + 0.03 * rng.standard_normal(q.size)


def assemble(plate: Plate, q: np.ndarray, want_tangent: bool):
    """Global force (n,), tangent (n, n) or None, and energy [J] of a plate from its element arrays."""
    dofs = plate.element_coordinates
    fe, Ke, energy = plate.elastic_forces(q, dofs, want_tangent)
    F = np.zeros(plate.n_coordinates)
    np.add.at(F, dofs, fe)
    K = None
    if want_tangent:
        K = np.zeros((plate.n_coordinates, plate.n_coordinates))
        np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), Ke)
    return F, K, float(energy.sum())


def rotation_matrix(axis, angle: float) -> np.ndarray:
    """Rodrigues' formula."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    Kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * Kx + (1.0 - math.cos(angle)) * Kx @ Kx


def membrane_modulus(material) -> float:
    """E [Pa] of the small-strain limit, for force scales."""
    return material.small_strain_modulus[0]


def assert_unstressed(plate: Plate, F: np.ndarray, U: float) -> None:
    """Forces and energy of a stress-free state (reference or rigid motion) are round-off.

    Scales: E h L for forces (L ~ 1 m here), E h A for the energy. Strains carry round-off
    ~1e-15, so forces are ~1e-15 E h L: bound 1e-12. The SVK energy is quadratic in that
    round-off, but the incompressible laws evaluate psi from invariants (I1 - 3, I2 - 3), which
    carries first-order round-off ~1e-16 mu h A per quadrature point (Mooney-Rivlin: observed up
    to 4e-18 E h A after random rotations): bound 1e-12 E h A, which is the energy of a ~1e-6 strain, far below that of
    any genuine (non-objective) strain under the O(1) rotations used here.
    """
    E = membrane_modulus(plate.material)
    assert np.abs(F).max() <= 1e-12 * E * plate.thickness
    assert abs(U) <= 1e-12 * E * plate.thickness * plate.mesh.total_area


# ---------------------------------------------------------------------------------------------
# Quadrature
# ---------------------------------------------------------------------------------------------


def exact_monomial(a: int, b: int, c: int) -> float:
    """Int_T L1^a L2^b L3^c dA / A (exact, standard area-coordinate formula)."""
    return 2.0 * math.factorial(a) * math.factorial(b) * math.factorial(c) / math.factorial(a + b + c + 2)


def monomial_errors(rule, degree: int) -> list[float]:
    """Absolute errors of the rule on every monomial of total degree `degree`."""
    L = rule.points
    errors = []
    for a in range(degree + 1):
        for b in range(degree + 1 - a):
            c = degree - a - b
            value = float(rule.weights @ (L[:, 0] ** a * L[:, 1] ** b * L[:, 2] ** c))
            errors.append(abs(value - exact_monomial(a, b, c)))
    return errors


def test_rule_names_are_the_public_list():
    assert tuple(QUADRATURE_RULES) == tuple(RULE_NAMES)
    assert set(RULE_NAMES) == {"gauss3", "gauss6", "radon7", "duffy16", "duffy25"}


@pytest.mark.parametrize("name", RULE_NAMES)
def test_quadrature_rule_is_a_valid_triangle_rule(name):
    rule = triangle_rule(name)
    assert rule.name == name
    assert rule.points.shape == (rule.n_points, 3)
    # Area coordinates sum to 1 (1e-14: round-off of the stored constants), points inside.
    np.testing.assert_allclose(rule.points.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.all(rule.points > 0.0) and np.all(rule.points < 1.0)
    assert np.all(rule.weights > 0.0)
    np.testing.assert_allclose(rule.weights.sum(), 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", RULE_NAMES)
def test_quadrature_rule_exact_to_its_stated_degree(name):
    rule = triangle_rule(name)
    for degree in range(rule.degree + 1):
        # Reference: the exact monomial integral. 1e-14 absolute: the published constants of
        # gauss6 carry 15 significant digits, everything else is round-off (values are <= 1).
        assert max(monomial_errors(rule, degree)) <= 1e-14, (name, degree)


@pytest.mark.parametrize("name", RULE_NAMES)
def test_quadrature_rule_degree_is_not_understated(name):
    # The stated degree is the largest one: some monomial of degree + 1 is integrated with an
    # error far above round-off (1e-8; the actual errors are ~1e-4..1e-3).
    rule = triangle_rule(name)
    assert max(monomial_errors(rule, rule.degree + 1)) > 1e-8


def test_unknown_quadrature_rule_names_the_allowed_ones():
    with pytest.raises(ValueError) as info:
        triangle_rule("gauss7")
    message = str(info.value)
    assert "gauss7" in message
    for name in RULE_NAMES:
        assert name in message


# ---------------------------------------------------------------------------------------------
# Shape functions
# ---------------------------------------------------------------------------------------------


def test_kronecker_property_at_the_vertices():
    # docs/formulation.md, eq. (1.6): N_i interpolates r_i, N_ix r_i,x, N_iy r_i,y at the vertices.
    sv = shape_values(TRIANGLE[None], np.eye(3))
    expected_N = np.zeros((3, 9))
    expected_Nx = np.zeros((3, 9))
    expected_Ny = np.zeros((3, 9))
    for v in range(3):
        expected_N[v, 3 * v] = 1.0
        expected_Nx[v, 3 * v + 1] = 1.0
        expected_Ny[v, 3 * v + 2] = 1.0
    # 1e-13 absolute: exact rational identities evaluated in floating point (values O(1)).
    np.testing.assert_allclose(sv.N[0], expected_N, rtol=0, atol=1e-13)
    np.testing.assert_allclose(sv.Nx[0], expected_Nx, rtol=0, atol=1e-13)
    np.testing.assert_allclose(sv.Ny[0], expected_Ny, rtol=0, atol=1e-13)


def test_partition_of_unity_and_linear_reproduction():
    rng = np.random.default_rng(1)
    L = random_interior_points(rng, 25)
    sv = shape_values(TRIANGLE[None], L)
    x = L @ TRIANGLE[:, 0]
    y = L @ TRIANGLE[:, 1]
    N = sv.N[0]
    pos = list(POSITION_FUNCTIONS)
    # Sum of the position functions is 1; the slope functions carry the rest of a linear field:
    # sum_i N_ix = x - sum_i N_i x_i and sum_i N_iy = y - sum_i N_i y_i (exact identities; 1e-13).
    np.testing.assert_allclose(N[:, pos].sum(axis=1), 1.0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(N[:, list(SLOPE_X_FUNCTIONS)].sum(axis=1), x - N[:, pos] @ TRIANGLE[:, 0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(N[:, list(SLOPE_Y_FUNCTIONS)].sum(axis=1), y - N[:, pos] @ TRIANGLE[:, 1], rtol=0, atol=1e-13)
    # The slope functions of one direction do not see the other coordinate.
    np.testing.assert_allclose(sv.Nx[0][:, pos].sum(axis=1), 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sv.Ny[0][:, pos].sum(axis=1), 0.0, rtol=0, atol=1e-12)


def _quadratic(c):
    """f, f_x, f_y, f_xx, f_yy, f_xy of f = c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2."""

    def f(x, y):
        return np.stack(
            [
                c[0] + c[1] * x + c[2] * y + c[3] * x**2 + c[4] * x * y + c[5] * y**2,
                c[1] + 2 * c[3] * x + c[4] * y,
                c[2] + c[4] * x + 2 * c[5] * y,
                2 * c[3] + 0 * x,
                2 * c[5] + 0 * x,
                c[4] + 0 * x,
            ]
        )

    return f


def _interpolate(f, L):
    """Interpolant of f (returning value and derivatives as in _quadratic) and its derivatives."""
    sv = shape_values(TRIANGLE[None], L)
    vx, vy = TRIANGLE[:, 0], TRIANGLE[:, 1]
    nodal = f(vx, vy)  # (6, 3)
    coeffs = np.empty(9)
    coeffs[list(POSITION_FUNCTIONS)] = nodal[0]
    coeffs[list(SLOPE_X_FUNCTIONS)] = nodal[1]
    coeffs[list(SLOPE_Y_FUNCTIONS)] = nodal[2]
    return np.stack([a[0] @ coeffs for a in (sv.N, sv.Nx, sv.Ny, sv.Nxx, sv.Nyy, sv.Nxy)])


def test_complete_quadratics_reproduced_with_first_and_second_derivatives():
    rng = np.random.default_rng(2)
    L = random_interior_points(rng, 30)
    x, y = L @ TRIANGLE[:, 0], L @ TRIANGLE[:, 1]
    for trial in range(6):
        c = np.zeros(6)
        c[trial] = 1.0  # each monomial alone ...
        if trial == 5:
            c = rng.standard_normal(6)  # ... and a random combination
        f = _quadratic(c)
        # Reference: the quadratic itself. 1e-11 absolute on O(1) values and derivatives
        # (second derivatives combine Specht's coefficients, ~1/(2A)^2 ~ 1 here, with round-off).
        np.testing.assert_allclose(_interpolate(f, L), f(x, y), rtol=0, atol=1e-11)


def test_cubics_are_not_reproduced():
    # 9 coordinates cannot span the 10 cubic monomials: the element is complete to degree 2
    # only. This shows the quadratic test above is discriminating (errors here are O(0.01)).
    rng = np.random.default_rng(3)
    L = random_interior_points(rng, 30)
    x, y = L @ TRIANGLE[:, 0], L @ TRIANGLE[:, 1]
    worst = 0.0
    for a in range(4):
        b = 3 - a

        def f(X, Y, a=a, b=b):
            zero = 0 * X
            fx = a * X ** max(a - 1, 0) * Y**b if a else zero
            fy = b * X**a * Y ** max(b - 1, 0) if b else zero
            return np.stack([X**a * Y**b, fx, fy, zero, zero, zero])

        worst = max(worst, float(np.max(np.abs(_interpolate(f, L)[0] - x**a * y**b))))
    assert worst > 1e-3


def test_shape_function_derivatives_match_finite_differences():
    rng = np.random.default_rng(4)
    L = random_interior_points(rng, 10)
    x, y = L @ TRIANGLE[:, 0], L @ TRIANGLE[:, 1]
    h = 1e-5

    def at(dx, dy):
        return shape_values(TRIANGLE[None], area_coordinates(TRIANGLE, x + dx, y + dy))

    sv = shape_values(TRIANGLE[None], L)
    px, mx, py, my = at(h, 0), at(-h, 0), at(0, h), at(0, -h)
    # Central differences: truncation ~h^2 |N'''| ~ 1e-10 for these quartics; tolerance 1e-8.
    tol = dict(rtol=0, atol=1e-8)
    np.testing.assert_allclose(sv.Nx, (px.N - mx.N) / (2 * h), **tol)
    np.testing.assert_allclose(sv.Ny, (py.N - my.N) / (2 * h), **tol)
    np.testing.assert_allclose(sv.Nxx, (px.Nx - mx.Nx) / (2 * h), **tol)
    np.testing.assert_allclose(sv.Nyy, (py.Ny - my.Ny) / (2 * h), **tol)
    np.testing.assert_allclose(sv.Nxy, (py.Nx - my.Nx) / (2 * h), **tol)
    np.testing.assert_allclose(sv.Nxy, (px.Ny - mx.Ny) / (2 * h), **tol)


def perturbed_grid_mesh():
    """3x3 cells of the unit square, interior nodes moved irregularly: 4 interior nodes."""
    n = 3
    xs = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="xy")
    nodes = np.column_stack([X.ravel(), Y.ravel()])
    shifts = {5: (0.07, -0.05), 6: (-0.06, 0.08), 9: (0.05, 0.06), 10: (-0.08, -0.04)}
    for k, d in shifts.items():
        nodes[k] += d
    tris = []
    for j in range(n):
        for i in range(n):
            a = i + (n + 1) * j
            b, c, d = a + 1, a + n + 2, a + n + 1
            tris += [[a, b, c], [a, c, d]] if (i + j) % 2 == 0 else [[a, b, d], [b, c, d]]
    return mesh_from_arrays(nodes, np.array(tris)), sorted(shifts)


@pytest.mark.parametrize("rule", ["gauss3", "radon7"])
def test_bending_patch_test_on_an_irregular_mesh(rule):
    # docs/formulation.md, section 1: Specht's functions pass the (weak-continuity) patch test on irregular
    # meshes. A constant-curvature field w = quadratic (small deflection: the tangent at the flat
    # reference) needs no force at interior nodes. The nodal normal slopes are non-conforming, so
    # this is what the edge parameters mu_i of g7..g9 are for; the Kronecker and quadratic tests
    # above do not depend on them. All rules integrate the constant-moment terms (degree 2) exactly.
    mesh, interior = perturbed_grid_mesh()
    plate = Plate(mesh, SaintVenantKirchhoff(1.0e5, 0.3), THICKNESS, DENSITY, quadrature=rule)
    K = assemble(plate, plate.reference_coordinates(), True)[1]
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    for w, w_x, w_y in ((x**2, 2 * x, 0 * x), (x * y, y, x), (y**2, 0 * x, 2 * y)):
        u = np.zeros((mesh.n_nodes, 3, 3))
        u[:, 0, 2], u[:, 1, 2], u[:, 2, 2] = w, w_x, w_y
        f = (K @ u.ravel()).reshape(mesh.n_nodes, 9)
        # Interior forces vanish to round-off (1e-10 relative to the boundary forces).
        assert np.abs(f[interior]).max() <= 1e-10 * np.abs(f).max()


# ---------------------------------------------------------------------------------------------
# Mass matrix
# ---------------------------------------------------------------------------------------------

MASS_PER_AREA = 7.5  # rho h [kg/m^2]


def collapsed_gauss_6x6():
    """(36, 3) area coordinates and (36,) weights (sum 1) of a 6x6 Duffy rule, exact to degree 10.

    Unit triangle (0,0), (1,0), (0,1): x = u, y = v (1 - u), dA = (1 - u) du dv with u, v
    Gauss-Legendre on [0, 1]; the weights are normalised by the area 1/2.
    """
    g, w = np.polynomial.legendre.leggauss(6)
    g, w = 0.5 * (g + 1.0), 0.5 * w
    pts, wts = [], []
    for ui, wi in zip(g, w):
        for vj, wj in zip(g, w):
            x, y = ui, vj * (1.0 - ui)
            pts.append([1.0 - x - y, x, y])
            wts.append(2.0 * wi * wj * (1.0 - ui))
    return np.array(pts), np.array(wts)


def test_mass_matrix_total_mass():
    m = element_mass_matrices(TRIANGLE[None], MASS_PER_AREA)[0]
    area = float(element_areas(TRIANGLE[None])[0])
    pos = np.ix_(POSITION_FUNCTIONS, POSITION_FUNCTIONS)
    # Reference: rho h A (the position functions sum to 1). 1e-13 relative: round-off.
    np.testing.assert_allclose(m[pos].sum(), MASS_PER_AREA * area, rtol=1e-13)


def test_mass_matrix_symmetric_positive_definite():
    m = element_mass_matrices(TRIANGLE[None], MASS_PER_AREA)[0]
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-15 * np.abs(m).max())
    eig = np.linalg.eigvalsh(m)
    # The 9 shape functions are linearly independent: a Gram matrix with a clear positive
    # spectrum (the smallest eigenvalue here is ~1e-4 of the largest; bound 1e-8).
    assert eig.min() > 1e-8 * eig.max()


def test_mass_matrix_exact_against_6x6_collapsed_gauss():
    L, w = collapsed_gauss_6x6()
    area = float(element_areas(TRIANGLE[None])[0])
    N = shape_values(TRIANGLE[None], L).N[0]
    reference = MASS_PER_AREA * area * np.einsum("p,pa,pb->ab", w, N, N)
    m = element_mass_matrices(TRIANGLE[None], MASS_PER_AREA)[0]
    # Both rules are exact for the degree-8 integrand: agreement to round-off (1e-13 relative).
    np.testing.assert_allclose(m, reference, rtol=0, atol=1e-13 * np.abs(reference).max())
    # A degree-6 rule is not exact: the comparison is sensitive to the integration order.
    r16 = triangle_rule("duffy16")
    N16 = shape_values(TRIANGLE[None], r16.points).N[0]
    m16 = MASS_PER_AREA * area * np.einsum("p,pa,pb->ab", r16.weights, N16, N16)
    assert np.abs(m16 - reference).max() > 1e-9 * np.abs(reference).max()


def test_mass_matrix_second_moments_of_linear_fields():
    # For the linear field phi = x (nodal values x_i, x-slope 1, y-slope 0), c^T m c = rho h Int x^2 dA;
    # likewise for y and x*y cross terms. Reference: the edge-midpoint rule, exact for quadratics.
    m = element_mass_matrices(TRIANGLE[None], MASS_PER_AREA)[0]
    area = float(element_areas(TRIANGLE[None])[0])
    cx = np.zeros(9)
    cy = np.zeros(9)
    cx[list(POSITION_FUNCTIONS)] = TRIANGLE[:, 0]
    cx[list(SLOPE_X_FUNCTIONS)] = 1.0
    cy[list(POSITION_FUNCTIONS)] = TRIANGLE[:, 1]
    cy[list(SLOPE_Y_FUNCTIONS)] = 1.0
    mid = 0.5 * (TRIANGLE + np.roll(TRIANGLE, -1, axis=0))
    for ca, cb, fa, fb in ((cx, cx, 0, 0), (cy, cy, 1, 1), (cx, cy, 0, 1)):
        exact = MASS_PER_AREA * area / 3.0 * float(np.sum(mid[:, fa] * mid[:, fb]))
        np.testing.assert_allclose(ca @ m @ cb, exact, rtol=1e-13)


def test_plate_mass_matrices_and_mass():
    plate = make_plate(MATERIALS["svk"])
    vertices = plate.mesh.nodes[plate.mesh.triangles]
    np.testing.assert_allclose(plate.element_mass, element_mass_matrices(vertices, DENSITY * THICKNESS), rtol=0, atol=1e-15)
    pos = np.ix_(range(plate.n_elements), POSITION_FUNCTIONS, POSITION_FUNCTIONS)
    # Reference: rho h A with A the mesh area. 1e-13 relative: round-off.
    np.testing.assert_allclose(plate.element_mass[pos].sum(), DENSITY * THICKNESS * plate.mesh.total_area, rtol=1e-13)
    np.testing.assert_allclose(plate.mass, DENSITY * THICKNESS * plate.mesh.total_area, rtol=1e-13)


# ---------------------------------------------------------------------------------------------
# Elastic kernels (through Plate.elastic_forces)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("rule", RULE_NAMES)
@pytest.mark.parametrize("material_name", list(MATERIALS))
def test_zero_force_and_energy_at_the_reference(material_name, rule):
    material = MATERIALS[material_name]
    plate = make_plate(material, rule)
    for want_tangent in (False, True):
        F, _, U = assemble(plate, plate.reference_coordinates(), want_tangent)
        # Reference: 0 (stress-free flat reference); bounds as in `assert_unstressed`.
        assert_unstressed(plate, F, U)


def _check_directional_derivatives(plate, q, n_directions, seed):
    """Compare K v and F.v with central differences of F and U along random directions v."""
    rng = np.random.default_rng(seed)
    F, K, U = assemble(plate, q, True)
    F_plain, _, U_plain = assemble(plate, q, False)
    # The force-only and force+tangent kernel paths agree (same arithmetic up to ordering).
    np.testing.assert_allclose(F_plain, F, rtol=0, atol=1e-12 * np.abs(F).max())
    np.testing.assert_allclose(U_plain, U, rtol=1e-12)
    h = 1e-6
    for _ in range(n_directions):
        v = rng.standard_normal(q.size)
        v /= np.linalg.norm(v)
        Fp, _, Up = assemble(plate, q + h * v, False)
        Fm, _, Um = assemble(plate, q - h * v, False)
        Kv = K @ v
        # Central differences, step 1e-6 on O(1) coordinates: truncation ~1e-12, round-off
        # ~1e-16 |F| / h = 1e-10 |F|; the tolerance 1e-6 relative leaves both far below it.
        assert np.linalg.norm((Fp - Fm) / (2 * h) - Kv) <= 1e-6 * np.linalg.norm(Kv)
        assert abs((Up - Um) / (2 * h) - F @ v) <= 1e-6 * np.linalg.norm(F)


@pytest.mark.parametrize("rule", RULE_NAMES)
@pytest.mark.parametrize("material_name", list(MATERIALS))
def test_tangent_and_force_match_finite_differences_along_random_directions(material_name, rule):
    plate = make_plate(MATERIALS[material_name], rule)
    _check_directional_derivatives(plate, large_deformation(plate, seed=10), n_directions=6, seed=11)


@pytest.mark.parametrize("material_name", list(MATERIALS))
def test_full_tangent_and_gradient_match_finite_differences(material_name):
    # Column by column: every entry of K = dQ/dq and every entry of Q = dU/dq.
    plate = make_plate(MATERIALS[material_name], "radon7")
    q = large_deformation(plate, seed=20)
    F, K, _ = assemble(plate, q, True)
    h = 1e-6
    K_fd = np.empty_like(K)
    F_fd = np.empty_like(F)
    for j in range(q.size):
        dq = np.zeros(q.size)
        dq[j] = h
        Fp, _, Up = assemble(plate, q + dq, False)
        Fm, _, Um = assemble(plate, q - dq, False)
        K_fd[:, j] = (Fp - Fm) / (2 * h)
        F_fd[j] = (Up - Um) / (2 * h)
    # Relative error <= 1e-6 (the tangent-fd validation case's bound; observed ~1e-10, see the
    # step-size note above).
    assert np.linalg.norm(K_fd - K) <= 1e-6 * np.linalg.norm(K)
    assert np.linalg.norm(F_fd - F) <= 1e-6 * np.linalg.norm(F)
    # Exact symmetry of the assembled tangent (hyperelastic: K is a Hessian); FD agrees with it.
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.linalg.norm(K_fd - K_fd.T) <= 1e-6 * np.linalg.norm(K)


@pytest.mark.parametrize("material_name", list(MATERIALS))
def test_rigid_motion_gives_no_energy_and_no_force(material_name):
    material = MATERIALS[material_name]
    plate = make_plate(material)
    ref = plate.reference_coordinates().reshape(-1, 3, 3)
    for axis, angle, shift in (((1, 2, 3), 2.0, (3.0, -1.0, 7.0)), ((0, 1, 0), math.pi / 2, (0.0, 0.0, 0.0)), ((1, -1, 0.3), 3.0, (-2.0, 5.0, 1.0))):
        R = rotation_matrix(axis, angle)
        q = np.einsum("ij,nsj->nsi", R, ref)
        q[:, 0, :] += np.asarray(shift)
        F, K, U = assemble(plate, q.ravel(), True)
        # Reference: 0 (frame invariance); round-off bounds as in `assert_unstressed`.
        assert_unstressed(plate, F, U)
        # The six rigid modes are in the kernel of the tangent (translations exactly).
        for d in range(3):
            t = np.zeros((plate.mesh.n_nodes, 3, 3))
            t[:, 0, d] = 1.0
            assert np.abs(K @ t.ravel()).max() <= 1e-12 * np.abs(K).max()
    # A deformed state does store energy: the bounds above are not vacuous.
    assert assemble(plate, large_deformation(plate, seed=30), False)[2] > 1e-6 * membrane_modulus(material) * THICKNESS * plate.mesh.total_area


def _reference_tangent(material, thickness=THICKNESS):
    plate = Plate(five_node_mesh(), material, thickness, DENSITY, quadrature="radon7")
    return assemble(plate, plate.reference_coordinates(), True)[1]


@pytest.mark.parametrize(
    "material_name, small_strain_E",
    [("neo-hookean", 3.0 * 3.0e4), ("mooney-rivlin", 6.0 * (1.2e4 + 4.0e3))],
)
def test_small_strain_limit_is_incompressible_plane_stress(material_name, small_strain_E):
    K = _reference_tangent(MATERIALS[material_name])
    # At the (stress-free) reference the tangent is linear in the plane-stress matrix D (membrane
    # h D, bending h^3/12 D). Write D(E, nu) = E/(1-nu^2) (A + nu B), A = diag(1, 1, 1/2),
    # B = [[0, 1, 0], [1, 0, 0], [0, 0, -1/2]]. With K(E, nu) the SVK tangents:
    #   K(A) = K_svk(1, 0),  K(A + B/4) = (15/16) K_svk(1, 1/4),
    # so the nu = 1/2 target E/(3/4) (A + B/2) = (4E/3) (2 K(A + B/4) - K(A)) exactly.
    K_a = _reference_tangent(SaintVenantKirchhoff(1.0, 0.0))
    K_ab = (15.0 / 16.0) * _reference_tangent(SaintVenantKirchhoff(1.0, 0.25))
    target = (4.0 * small_strain_E / 3.0) * (2.0 * K_ab - K_a)
    # Exact identity: agreement to round-off (1e-12 relative in the Frobenius norm).
    assert np.linalg.norm(K - target) <= 1e-12 * np.linalg.norm(target)
    # The same through SVK at nu = 0.5 - 1e-7: D changes by at most ~3.4e-7 relative
    # (d ln(1/(1-nu^2))/dnu * 1e-7 = 1.3e-7, d ln(nu)/dnu * 1e-7 = 2e-7, d ln(1-nu) * 1e-7 = 2e-7),
    # hence the tolerance 1e-6.
    K_near = _reference_tangent(SaintVenantKirchhoff(small_strain_E, 0.4999999))
    assert np.linalg.norm(K - K_near) <= 1e-6 * np.linalg.norm(K_near)
    # ... while a compressible nu is clearly distinguished (difference > 1 %).
    K_far = _reference_tangent(SaintVenantKirchhoff(small_strain_E, 0.3))
    assert np.linalg.norm(K - K_far) > 1e-2 * np.linalg.norm(K_far)


@pytest.mark.parametrize("material_name", list(MATERIALS))
def test_folded_state_raises_element_failure_not_nan(material_name):
    plate = make_plate(MATERIALS[material_name])
    # Every position on the X axis and both slopes along X: r = (x + y, 0, 0), n = r_x x r_y = 0.
    x, y = plate.mesh.nodes[:, 0], plate.mesh.nodes[:, 1]
    q = np.zeros((plate.mesh.n_nodes, 3, 3))
    q[:, 0, 0] = x + y
    q[:, 1, 0] = 1.0
    q[:, 2, 0] = 1.0
    for want_tangent in (False, True):
        with pytest.raises(ElementFailureError, match="folded"):
            plate.elastic_forces(q.ravel(), plate.element_coordinates, want_tangent)
    assert issubclass(ElementFailureError, PhysicsError)


@pytest.mark.parametrize("material_name", list(MATERIALS))
def test_non_finite_coordinates_raise_instead_of_returning_nan(material_name):
    plate = make_plate(MATERIALS[material_name])
    q = plate.reference_coordinates()
    q[10] = np.nan
    for want_tangent in (False, True):
        with pytest.raises(PhysicsError):
            plate.elastic_forces(q, plate.element_coordinates, want_tangent)


@pytest.mark.parametrize("rule, passes", [("gauss3", False), ("gauss6", True), ("radon7", True), ("duffy16", True)])
def test_membrane_patch_test_needs_a_rule_exact_for_cubics(rule, passes):
    # A homogeneous stretch imposed on the boundary of an irregular patch: the interior must
    # follow exactly (tolerance 1e-9) when the rule integrates the cubic N_x exactly (degree >= 3).
    # gauss3 (degree 2) does not: its interior error is ~0.1 (docs/physics.md, "Accuracy per DOF").
    import physics as ph
    from physics.validation.cases.plate import _irregular_mesh

    mesh = _irregular_mesh()
    boundary = mesh.node_set("boundary")
    interior = np.setdiff1d(np.arange(mesh.n_nodes), boundary)
    F = np.array([[1.3, 0.2], [0.1, 1.15], [0.0, 0.0]])
    exact = np.zeros((mesh.n_nodes, 3, 3))
    exact[:, 0] = mesh.nodes @ F.T
    exact[:, 1], exact[:, 2] = F[:, 0], F[:, 1]
    exact = exact.reshape(mesh.n_nodes, 9)
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1.5e6, 0.3), 0.01, 1000.0, quadrature=rule)
    scene = ph.Scene([plate], [], [ph.Prescribe(plate, boundary, range(9), exact[boundary])])
    start = exact.copy()
    start[interior, :3] += 0.01 * np.random.default_rng(5).uniform(-1, 1, (interior.size, 3))
    sol = ph.solve_static(scene, load_steps=1, q_start=start.ravel())
    err = np.abs(sol.body_coordinates(plate).reshape(-1, 9)[interior] - exact[interior]).max()
    assert (err < 1e-9) if passes else (err > 1e-3), err
