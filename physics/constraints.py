"""Holonomic constraints carried with Lagrange multipliers: C(q) = 0.

Each constraint knows its global coordinates `dofs` (k,), evaluates C (n_c,), its Jacobian
C_q (n_c, k), the multiplier Hessian term d(C_q^T lambda)/dq (k, k) and gamma = (C_q v)_q v (n_c,)
used for consistent initial accelerations.
"""

from __future__ import annotations

import numpy as np


class RigidityConstraint:
    """|r_a|^2 - 1 = 0 and r_a . r_b = 0 for the axes of a free reference node.

    Args:
        node: the ReferenceNode; offset: its first global coordinate.
    """

    def __init__(self, node, offset: int):
        self.node = node
        k = node.n_axes
        self.pairs = [(a, a) for a in range(k)] + [(a, b) for a in range(k) for b in range(a + 1, k)]
        self.n_equations = len(self.pairs)
        self.dofs = offset + np.arange(3, 3 + 3 * k)  # the axis coordinates only

    def _axes(self, q):
        return q[self.dofs].reshape(-1, 3)

    def evaluate(self, q, t) -> np.ndarray:
        r = self._axes(q)
        return np.array([r[a] @ r[b] - (1.0 if a == b else 0.0) for a, b in self.pairs])

    def jacobian(self, q) -> np.ndarray:
        r = self._axes(q)
        J = np.zeros((self.n_equations, self.dofs.size))
        for row, (a, b) in enumerate(self.pairs):
            if a == b:
                J[row, 3 * a : 3 * a + 3] = 2.0 * r[a]
            else:
                J[row, 3 * a : 3 * a + 3] = r[b]
                J[row, 3 * b : 3 * b + 3] = r[a]
        return J

    def multiplier_hessian(self, q, lam) -> np.ndarray:
        H = np.zeros((self.dofs.size, self.dofs.size))
        eye = np.eye(3)
        for row, (a, b) in enumerate(self.pairs):
            if a == b:
                H[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] += 2.0 * lam[row] * eye
            else:
                H[3 * a : 3 * a + 3, 3 * b : 3 * b + 3] += lam[row] * eye
                H[3 * b : 3 * b + 3, 3 * a : 3 * a + 3] += lam[row] * eye
        return H

    def gamma(self, q, v) -> np.ndarray:
        w = v[self.dofs].reshape(-1, 3)
        # d/dq (C_q v) v = 2 w_a . w_b for both kinds of equation.
        return np.array([2.0 * (w[a] @ w[b]) for a, b in self.pairs])


class LinearConstraint:
    """A linear constraint A q[dofs] - b = 0 with constant A (n_c, k): ties between free bodies."""

    def __init__(self, dofs: np.ndarray, A: np.ndarray, b: np.ndarray | None = None):
        self.dofs = np.asarray(dofs, dtype=np.int64)
        self.A = np.asarray(A, dtype=float)
        self.n_equations = self.A.shape[0]
        self.b = np.zeros(self.n_equations) if b is None else np.asarray(b, dtype=float)

    def evaluate(self, q, t) -> np.ndarray:
        return self.A @ q[self.dofs] - self.b

    def jacobian(self, q) -> np.ndarray:
        return self.A

    def multiplier_hessian(self, q, lam) -> np.ndarray:
        return np.zeros((self.dofs.size, self.dofs.size))

    def gamma(self, q, v) -> np.ndarray:
        return np.zeros(self.n_equations)
