"""Quadrature rules on the triangle, in area coordinates.

Each rule is (points, weights): points (n, 3) area coordinates (L1, L2, L3), weights (n,) summing
to 1, so that Int_T f dA = A * sum_i w_i f(L_i) for a triangle of area A.

The force rule is an accuracy/time knob of a plate; the mass rule must integrate the degree-8
product S^T S exactly (Specht's shape functions are quartic), hence the 5x5 collapsed Gauss rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TriangleRule:
    """A triangle quadrature rule.

    Attributes:
        name: the rule's name as accepted by `triangle_rule`.
        degree: total polynomial degree integrated exactly.
        points: (n, 3) area coordinates.
        weights: (n,) weights, sum 1.
    """

    name: str
    degree: int
    points: np.ndarray
    weights: np.ndarray

    @property
    def n_points(self) -> int:
        return len(self.weights)


def _symmetric_orbit(a: float) -> np.ndarray:
    """The three points (1-2a, a, a) and permutations."""
    b = 1.0 - 2.0 * a
    return np.array([[b, a, a], [a, b, a], [a, a, b]])


def _gauss3() -> TriangleRule:
    # Strang-Fix interior 3-point rule, degree 2.
    return TriangleRule("gauss3", 2, _symmetric_orbit(1.0 / 6.0), np.full(3, 1.0 / 3.0))


def _gauss6() -> TriangleRule:
    # Dunavant's 6-point rule, degree 4 (Int. J. Numer. Meth. Eng. 21 (1985) 1129).
    a1, w1 = 0.445948490915965, 0.223381589678011
    a2, w2 = 0.091576213509771, 0.109951743655322
    points = np.vstack([_symmetric_orbit(a1), _symmetric_orbit(a2)])
    weights = np.concatenate([np.full(3, w1), np.full(3, w2)])
    return TriangleRule("gauss6", 4, points, weights)


def _radon7() -> TriangleRule:
    # Radon's 7-point rule, degree 5 (docs/formulation.md, eq. (4.4); weights for a rule summing to 1).
    s15 = np.sqrt(15.0)
    a1, a2 = (6.0 - s15) / 21.0, (6.0 + s15) / 21.0
    w1, w2 = (155.0 - s15) / 1200.0, (155.0 + s15) / 1200.0
    points = np.vstack([[1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0], _symmetric_orbit(a1), _symmetric_orbit(a2)])
    weights = np.concatenate([[9.0 / 40.0], np.full(3, w1), np.full(3, w2)])
    return TriangleRule("radon7", 5, points, weights)


def _collapsed_gauss(n: int) -> TriangleRule:
    # Duffy transform of an n x n Gauss-Legendre rule: x = u, y = v (1 - u), dA = (1 - u) du dv;
    # exact to total degree 2n - 2 on the triangle.
    u, w = np.polynomial.legendre.leggauss(n)
    u, w = 0.5 * (u + 1.0), 0.5 * w
    uu, vv = np.meshgrid(u, u, indexing="ij")
    wu, wv = np.meshgrid(w, w, indexing="ij")
    x = uu.ravel()
    y = (vv * (1.0 - uu)).ravel()
    weights = 2.0 * (wu * wv * (1.0 - uu)).ravel()  # area of the unit triangle is 1/2
    points = np.column_stack([1.0 - x - y, x, y])
    return TriangleRule(f"duffy{n * n}", 2 * n - 2, points, weights)


_RULES = {
    "gauss3": _gauss3,
    "gauss6": _gauss6,
    "radon7": _radon7,
    "duffy16": lambda: _collapsed_gauss(4),
    "duffy25": lambda: _collapsed_gauss(5),
}

RULE_NAMES = tuple(_RULES)


def triangle_rule(name: str) -> TriangleRule:
    """The rule named `name`: one of gauss3 (degree 2), gauss6 (4), radon7 (5), duffy16 (6), duffy25 (8)."""
    try:
        return _RULES[name]()
    except KeyError:
        raise ValueError(f"unknown quadrature rule {name!r}; choose one of {', '.join(RULE_NAMES)}") from None
