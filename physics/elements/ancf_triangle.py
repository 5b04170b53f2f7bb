"""The 3-node ANCF Kirchhoff thin-plate triangle (27 coordinates).

Per node i the coordinates are e_i = [r_i, r_i,x, r_i,y]: position and the two in-plane material
gradients, 9 numbers; the element holds e = [e_1, e_2, e_3]. The interpolation is
r(x, y) = S e with S = [N_1 I3, N_1x I3, N_1y I3, ...], the Kronecker product of 9 scalar shape
functions with I3: everything here works with the 9 scalars, never with the 3x27 matrix.

Shape functions: Specht's non-conforming plate triangle with (w, w_x, w_y) replaced by
(r, r_x, r_y) (Dmitrochenko & Mikkola, J. Comput. Nonlinear Dyn. 3(4) 041012, 2008;
docs/formulation.md, eqs. (1.3)-(1.6)). They interpolate nodal values and slopes exactly, reproduce every complete quadratic
(hence exact rigid motion and constant strain) and pass the patch test on irregular meshes. They
are quartic in (x, y).

Scalar shape-function index a = 3 i + s: node i (0..2), slot s (0 position, 1 x-slope, 2 y-slope),
matching the order of the coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physics.elements.quadrature import TriangleRule, triangle_rule

N_NODES = 3
N_SHAPE = 9  # scalar shape functions per element
N_COORDS = 27  # element coordinates
COORDS_PER_NODE = 9


def _geometry(vertices: np.ndarray):
    """Per-element geometry of Specht's functions.

    Args:
        vertices: (E, 3, 2) vertex coordinates [m], counter-clockwise.
    Returns:
        b, c: (E, 3) with b_i = y_j - y_k, c_i = x_k - x_j [m];
        two_area: (E,) twice the area [m^2];
        mu: (E, 3) the edge-length parameters mu_i of Specht's g7..g9 [-].
    """
    x, y = vertices[..., 0], vertices[..., 1]
    j = [1, 2, 0]
    k = [2, 0, 1]
    b = y[:, j] - y[:, k]
    c = x[:, k] - x[:, j]
    two_area = b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]
    d2 = b**2 + c**2  # squared length of the edge opposite vertex i
    mu = np.column_stack(
        [
            (d2[:, 2] - d2[:, 1]) / d2[:, 0],
            (d2[:, 0] - d2[:, 2]) / d2[:, 1],
            (d2[:, 1] - d2[:, 0]) / d2[:, 2],
        ]
    )
    return b, c, two_area, mu


def _g_functions(L: np.ndarray, mu: np.ndarray):
    """Specht's nine auxiliary functions g1..g9 with their area-coordinate derivatives.

    Args:
        L: (P, 3) area coordinates of the evaluation points.
        mu: (E, 3) edge parameters.
    Returns:
        g: (E, P, 9), dg: (E, P, 9, 3) d/dL_m, ddg: (E, P, 9, 3, 3) d2/dL_m dL_n.
        (g1..g6 do not depend on the element, but broadcasting keeps the code uniform.)
    """
    E, P = mu.shape[0], L.shape[0]
    g = np.zeros((E, P, 9))
    dg = np.zeros((E, P, 9, 3))
    ddg = np.zeros((E, P, 9, 3, 3))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        # g_{i+1} = L_i
        g[:, :, i] = L[:, i]
        dg[:, :, i, i] = 1.0
        # g_{i+4} = L_i L_j
        g[:, :, 3 + i] = L[:, i] * L[:, j]
        dg[:, :, 3 + i, i] = L[:, j]
        dg[:, :, 3 + i, j] = L[:, i]
        ddg[:, :, 3 + i, i, j] = 1.0
        ddg[:, :, 3 + i, j, i] = 1.0
    # Product P3 = L1 L2 L3 and its derivatives, shared by g7..g9.
    p3 = L[:, 0] * L[:, 1] * L[:, 2]
    dp3 = np.column_stack([L[:, 1] * L[:, 2], L[:, 0] * L[:, 2], L[:, 0] * L[:, 1]])  # (P, 3)
    ddp3 = np.zeros((P, 3, 3))
    ddp3[:, 0, 1] = ddp3[:, 1, 0] = L[:, 2]
    ddp3[:, 0, 2] = ddp3[:, 2, 0] = L[:, 1]
    ddp3[:, 1, 2] = ddp3[:, 2, 1] = L[:, 0]
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        # g_{i+7} = L_i^2 L_j + 1/2 P3 B,  B = alpha L_i + beta L_j + gamma L_k (mu_k of the rule)
        m = mu[:, k]
        coeff = np.zeros((E, 3))
        coeff[:, i] = 3.0 * (1.0 - m)
        coeff[:, j] = -(1.0 + 3.0 * m)
        coeff[:, k] = 1.0 + 3.0 * m
        B = coeff @ L.T  # (E, P)
        a = 6 + i
        g[:, :, a] = L[:, i] ** 2 * L[:, j] + 0.5 * p3 * B
        cubic_grad = np.zeros((P, 3))
        cubic_grad[:, i] = 2.0 * L[:, i] * L[:, j]
        cubic_grad[:, j] = L[:, i] ** 2
        dg[:, :, a, :] = cubic_grad + 0.5 * (B[:, :, None] * dp3 + p3[None, :, None] * coeff[:, None, :])
        cubic_hess = np.zeros((P, 3, 3))
        cubic_hess[:, i, i] = 2.0 * L[:, j]
        cubic_hess[:, i, j] = cubic_hess[:, j, i] = 2.0 * L[:, i]
        outer = dp3[None, :, :, None] * coeff[:, None, None, :]
        ddg[:, :, a] = cubic_hess + 0.5 * (B[:, :, None, None] * ddp3 + outer + np.swapaxes(outer, -1, -2))
    return g, dg, ddg


def _combination_matrix(b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(E, 9, 9) matrix C with N_a = sum_m C[a, m] g_m (docs/formulation.md, eq. (1.6))."""
    E = b.shape[0]
    C = np.zeros((E, 9, 9))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        row = 3 * i
        # N_i = g_i - g_{i+3} + g_{k+3} + 2 (g_{i+6} - g_{k+6})
        C[:, row, i] += 1.0
        C[:, row, 3 + i] -= 1.0
        C[:, row, 3 + k] += 1.0
        C[:, row, 6 + i] += 2.0
        C[:, row, 6 + k] -= 2.0
        # N_ix = c_j (g_{k+6} - g_{k+3}) + c_k g_{i+6}
        C[:, row + 1, 6 + k] += c[:, j]
        C[:, row + 1, 3 + k] -= c[:, j]
        C[:, row + 1, 6 + i] += c[:, k]
        # N_iy = -b_j (g_{k+6} - g_{k+3}) - b_k g_{i+6}
        C[:, row + 2, 6 + k] -= b[:, j]
        C[:, row + 2, 3 + k] += b[:, j]
        C[:, row + 2, 6 + i] -= b[:, k]
    return C


@dataclass(frozen=True)
class ShapeValues:
    """Shape functions and their material derivatives at points of every element.

    Arrays are (E, P, 9): E elements, P points, 9 scalar shape functions (index 3 i + s).
    Units: N [-] for position functions, [m] for slope functions; each x-derivative divides by m.
    """

    N: np.ndarray
    Nx: np.ndarray
    Ny: np.ndarray
    Nxx: np.ndarray
    Nyy: np.ndarray
    Nxy: np.ndarray


def shape_values(vertices: np.ndarray, L: np.ndarray) -> ShapeValues:
    """Evaluate the 9 shape functions and their first and second x, y derivatives.

    Args:
        vertices: (E, 3, 2) element vertex coordinates [m], counter-clockwise.
        L: (P, 3) area coordinates of the evaluation points (the same in every element).
    """
    vertices = np.asarray(vertices, dtype=float)
    L = np.atleast_2d(np.asarray(L, dtype=float))
    b, c, two_area, mu = _geometry(vertices)
    g, dg, ddg = _g_functions(L, mu)
    C = _combination_matrix(b, c)
    N = np.einsum("eam,epm->epa", C, g)
    dN = np.einsum("eam,epmn->epan", C, dg)  # d/dL_n
    ddN = np.einsum("eam,epmno->epano", C, ddg)
    Lx = b / two_area[:, None]  # dL_n/dx
    Ly = c / two_area[:, None]
    Nx = np.einsum("epan,en->epa", dN, Lx)
    Ny = np.einsum("epan,en->epa", dN, Ly)
    Nxx = np.einsum("epano,en,eo->epa", ddN, Lx, Lx)
    Nyy = np.einsum("epano,en,eo->epa", ddN, Ly, Ly)
    Nxy = np.einsum("epano,en,eo->epa", ddN, Lx, Ly)
    return ShapeValues(N, Nx, Ny, Nxx, Nyy, Nxy)


def element_areas(vertices: np.ndarray) -> np.ndarray:
    """(E,) element areas [m^2]."""
    _, _, two_area, _ = _geometry(np.asarray(vertices, dtype=float))
    return 0.5 * two_area


@dataclass(frozen=True)
class QuadratureData:
    """Shape data at the quadrature points of every element, precomputed once (fixed reference).

    Attributes:
        rule: the triangle rule.
        shape: ShapeValues with arrays (E, P, 9).
        weights: (E, P) quadrature weight times element area [m^2].
    """

    rule: TriangleRule
    shape: ShapeValues
    weights: np.ndarray


def quadrature_data(vertices: np.ndarray, rule: str | TriangleRule) -> QuadratureData:
    rule = triangle_rule(rule) if isinstance(rule, str) else rule
    shape = shape_values(vertices, rule.points)
    weights = element_areas(vertices)[:, None] * rule.weights[None, :]
    return QuadratureData(rule, shape, np.ascontiguousarray(weights))


def element_mass_matrices(vertices: np.ndarray, mass_per_area: float) -> np.ndarray:
    """Scalar consistent mass matrices m_ab = Int rho h N_a N_b dA, (E, 9, 9) [kg, kg m, kg m^2].

    The full 27x27 element mass matrix is m (x) I3. Integrated exactly by the 5x5 collapsed Gauss
    rule (S^T S is of degree 8).
    """
    q = quadrature_data(vertices, "duffy25")
    return mass_per_area * np.einsum("ep,epa,epb->eab", q.weights, q.shape.N, q.shape.N)


def element_load_vectors(vertices: np.ndarray, load_per_area: float) -> np.ndarray:
    """Scalar consistent load weights Int p N_a dA, (E, 9), for a uniform load per area.

    The generalised force of a uniform force per area f (3-vector) is (weights (x) f).
    """
    q = quadrature_data(vertices, "duffy25")
    return load_per_area * np.einsum("ep,epa->ea", q.weights, q.shape.N)
