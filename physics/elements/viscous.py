"""Numba kernel of Kelvin-Voigt material damping for the ANCF thin-plate triangle.

Viscous resultants proportional to the strain rates: sigma_v = tau D eps_dot (membrane, with the
small-strain modulus D of the law) and m_v = tau D_kap kappa_dot (bending), tau the retardation
time [s]. With eps_dot = B v (B the strain gradients at the current configuration, as in the
elastic kernels) the generalised force is f = Int B^T sigma_v dA and its velocity tangent
C = tau Int B^T D6 B dA (D6 = diag(D, D_kap)). Rigid motion has zero strain rate, so rigid
rotations are not damped (unlike stiffness-proportional damping with a fixed reference K).
The configuration derivative of f is left out of the iteration matrix (an inexact Newton term
that vanishes with the strain rate).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def plate_viscous_forces(q, v, dofs, phi, weights, D6, fe, Ce, want_tangent, status):
    """Viscous forces (E, 27) [N, N m] and velocity tangents (E, 27, 27) [N s/m] of every element.

    Args:
        q, v: (n_global,) coordinates and velocities.
        dofs: (E, 27) element coordinate indices; phi: (E, P, 5, 9) shape derivatives;
        weights: (E, P) [m^2]; D6: (6, 6) tau * diag(D_membrane, D_bending) [N s/m, N m s].
    Outputs: fe, Ce (written only if want_tangent), status (1 where the normal vanished).
    """
    E = dofs.shape[0]
    P = weights.shape[1]
    for e in prange(E):
        ex = np.empty((9, 3))
        vx = np.empty((9, 3))
        for a in range(9):
            for d in range(3):
                ex[a, d] = q[dofs[e, 3 * a + d]]
                vx[a, d] = v[dofs[e, 3 * a + d]]
        f = np.zeros((9, 3))
        C = np.zeros((27, 27))
        B = np.zeros((9, 6, 3))
        st = 0
        for p in range(P):
            ph = phi[e, p]
            g = np.zeros((5, 3))
            for k in range(5):
                for a in range(9):
                    for d in range(3):
                        g[k, d] += ph[k, a] * ex[a, d]
            rx = g[0]
            ry = g[1]
            n = np.array([rx[1] * ry[2] - rx[2] * ry[1], rx[2] * ry[0] - rx[0] * ry[2], rx[0] * ry[1] - rx[1] * ry[0]])
            m = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
            if not (m > 1e-12):
                st = 1
                break
            nh = n / m
            pcx = np.zeros((3, 3))
            pcy = np.zeros((3, 3))
            for c in range(3):
                vc = g[2 + c] * (2.0 if c == 2 else 1.0)
                dot = nh[0] * vc[0] + nh[1] * vc[1] + nh[2] * vc[2]
                pc = (vc - dot * nh) / m
                pcx[c] = np.array([pc[1] * rx[2] - pc[2] * rx[1], pc[2] * rx[0] - pc[0] * rx[2], pc[0] * rx[1] - pc[1] * rx[0]])
                pcy[c] = np.array([pc[1] * ry[2] - pc[2] * ry[1], pc[2] * ry[0] - pc[0] * ry[2], pc[0] * ry[1] - pc[1] * ry[0]])
            for a in range(9):
                nx, ny = ph[0, a], ph[1, a]
                ncc = (ph[2, a], ph[3, a], 2.0 * ph[4, a])
                for d in range(3):
                    B[a, 0, d] = nx * rx[d]
                    B[a, 1, d] = ny * ry[d]
                    B[a, 2, d] = nx * ry[d] + ny * rx[d]
                    for c in range(3):
                        B[a, 3 + c, d] = ncc[c] * nh[d] + ny * pcx[c, d] - nx * pcy[c, d]
            rate = np.zeros(6)
            for c in range(6):
                for a in range(9):
                    for d in range(3):
                        rate[c] += B[a, c, d] * vx[a, d]
            w = weights[e, p]
            sigma = w * (D6 @ rate)
            for a in range(9):
                for d in range(3):
                    acc = 0.0
                    for c in range(6):
                        acc += B[a, c, d] * sigma[c]
                    f[a, d] += acc
            if want_tangent:
                DB = np.zeros((9, 6, 3))
                for b in range(9):
                    for c in range(6):
                        for k in range(6):
                            for d in range(3):
                                DB[b, c, d] += w * D6[c, k] * B[b, k, d]
                for a in range(9):
                    for b in range(9):
                        for i in range(3):
                            for j in range(3):
                                acc = 0.0
                                for c in range(6):
                                    acc += B[a, c, i] * DB[b, c, j]
                                C[3 * a + i, 3 * b + j] += acc
        status[e] = st
        for a in range(9):
            for d in range(3):
                fe[e, 3 * a + d] = f[a, d]
        if want_tangent:
            for i in range(27):
                for j in range(27):
                    Ce[e, i, j] = C[i, j]
