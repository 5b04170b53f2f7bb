"""Numba kernels of the ANCF thin-plate triangle: elastic forces, exact tangents, strain energy.

One compiled path for every material law (selected by an integer kind, physics/materials.py) and
every quadrature rule. Loops run over elements (in parallel) x quadrature points; element vectors
and blocks are written to per-element buffers and scattered serially elsewhere (scatter-adds in a
prange race).

Notation per quadrature point (PHYSICS.md sections 2-3): r_x, r_y, r_xx, r_yy, r_xy from the
element coordinates ex (9 nodal 3-vectors); n = r_x x r_y, m = |n|, n^ = n/m, P = I - n^ n^T.
Membrane strain eps = [1/2 (r_x.r_x - 1), 1/2 (r_y.r_y - 1), r_x.r_y] with resultant S (N/m) and
material tangent D; curvature kappa = [n^.r_xx, n^.r_yy, 2 n^.r_xy] with moment M = D_kap kappa.

The shape-function derivatives enter through the 5 scalars phi_k(a) = (N_x, N_y, N_xx, N_yy, N_xy)
of shape function a. Both the force and the tangent factor through them:
    f_a = sum_k phi_k(a) z_k                 (z_k: 3-vectors of the point)
    K_ab = sum_k phi_k(a) Z_k(b)             (Z_k(b): 3x3 blocks of the point and of b)
which is what keeps the cost at a few thousand flops per point (no 27-wide products).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

STATUS_OK = 0
STATUS_DEGENERATE_NORMAL = 1  # r_x x r_y vanished: the surface folded onto a line
STATUS_INVERTED_MEMBRANE = 2  # det C <= 0: the membrane was crushed (incompressible laws)


@njit(cache=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def _skew(a):
    """[a]x with [a]x v = a x v."""
    s = np.zeros((3, 3))
    s[0, 1] = -a[2]
    s[0, 2] = a[1]
    s[1, 0] = a[2]
    s[1, 2] = -a[0]
    s[2, 0] = -a[1]
    s[2, 1] = a[0]
    return s


@njit(cache=True)
def _membrane_law(kind, params, h, Dm, cxx, cyy, cxy, S, D, want_tangent):
    """Membrane resultant S (3,) [N/m] and tangent D = dS/deps (3, 3) [N/m]; returns energy per area [J/m^2].

    cxx, cyy, cxy are the components of C = [r_a.r_b]. Returns -1.0 if det C <= 0 (incompressible).
    """
    if kind == 0:
        e0 = 0.5 * (cxx - 1.0)
        e1 = 0.5 * (cyy - 1.0)
        e2 = cxy
        for i in range(3):
            S[i] = Dm[i, 0] * e0 + Dm[i, 1] * e1 + Dm[i, 2] * e2
            if want_tangent:
                for j in range(3):
                    D[i, j] = Dm[i, j]
        return 0.5 * (S[0] * e0 + S[1] * e1 + S[2] * e2)
    # Incompressible Mooney-Rivlin: psi(a, b, c) = c1 (a + b + 1/J - 3) + c2 (J + (a + b)/J - 3)
    # with a = C11, b = C22, c = C12, J = det C; S = [2 psi_a, 2 psi_b, psi_c] (engineering shear).
    c1 = params[0]
    c2 = params[1]
    J = cxx * cyy - cxy * cxy
    if J <= 0.0:
        return -1.0
    u = 1.0 / J
    Jg = np.array([cyy, cxx, -2.0 * cxy])
    t = np.array([1.0, 1.0, 0.0])
    ug = -Jg * u * u
    s = cxx + cyy
    scale = np.array([2.0, 2.0, 1.0])
    for i in range(3):
        S[i] = h * scale[i] * (c1 * (t[i] + ug[i]) + c2 * (Jg[i] + t[i] * u + s * ug[i]))
    if want_tangent:
        Jh = np.zeros((3, 3))
        Jh[0, 1] = 1.0
        Jh[1, 0] = 1.0
        Jh[2, 2] = -2.0
        for i in range(3):
            for j in range(3):
                uh = 2.0 * Jg[i] * Jg[j] * u * u * u - Jh[i, j] * u * u
                psi_ij = c1 * uh + c2 * (Jh[i, j] + t[i] * ug[j] + t[j] * ug[i] + s * uh)
                D[i, j] = h * scale[i] * scale[j] * psi_ij
    return h * (c1 * (s + u - 3.0) + c2 * (J + s * u - 3.0))


@njit(cache=True)
def _gather(q, dofs_e, ex):
    for a in range(9):
        for d in range(3):
            ex[a, d] = q[dofs_e[3 * a + d]]


@njit(cache=True)
def _point_kinematics(ex, phi_ep):
    """r_x, r_y, r_xx, r_yy, r_xy (each (3,)) at one point; phi_ep is (5, 9)."""
    g = np.zeros((5, 3))
    for k in range(5):
        for a in range(9):
            c = phi_ep[k, a]
            for d in range(3):
                g[k, d] += c * ex[a, d]
    return g


@njit(cache=True)
def _point_state(kind, params, h, Dm, Db, g, S, D, want_tangent):
    """Stress resultants at one point. Returns (status, energy per area, n^, m, kappa, M)."""
    rx = g[0]
    ry = g[1]
    n = _cross(rx, ry)
    m = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    nh = np.zeros(3)
    kappa = np.zeros(3)
    M = np.zeros(3)
    if not (m > 1e-12):
        return STATUS_DEGENERATE_NORMAL, 0.0, nh, m, kappa, M
    nh = n / m
    cxx = rx[0] * rx[0] + rx[1] * rx[1] + rx[2] * rx[2]
    cyy = ry[0] * ry[0] + ry[1] * ry[1] + ry[2] * ry[2]
    cxy = rx[0] * ry[0] + rx[1] * ry[1] + rx[2] * ry[2]
    energy = _membrane_law(kind, params, h, Dm, cxx, cyy, cxy, S, D, want_tangent)
    if energy < 0.0 and kind != 0:
        return STATUS_INVERTED_MEMBRANE, 0.0, nh, m, kappa, M
    for c in range(3):
        v = g[2 + c]
        kappa[c] = nh[0] * v[0] + nh[1] * v[1] + nh[2] * v[2]
    kappa[2] *= 2.0
    for i in range(3):
        M[i] = Db[i, 0] * kappa[0] + Db[i, 1] * kappa[1] + Db[i, 2] * kappa[2]
    energy += 0.5 * (M[0] * kappa[0] + M[1] * kappa[1] + M[2] * kappa[2])
    return STATUS_OK, energy, nh, m, kappa, M


@njit(cache=True)
def _project_over_m(v, nh, m):
    """P v / m."""
    dot = nh[0] * v[0] + nh[1] * v[1] + nh[2] * v[2]
    return (v - dot * nh) / m


@njit(cache=True, parallel=True)
def plate_forces(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, energy, status):
    """Elastic forces of every element.

    Args:
        q: (n_dof,) global coordinates [m, -].
        dofs: (E, 27) global index of each element coordinate (order: shape function a, component d -> 3a + d).
        phi: (E, P, 5, 9) shape-function derivatives N_x, N_y [1/m], N_xx, N_yy, N_xy [1/m^2] (slope functions times m).
        weights: (E, P) quadrature weight x area [m^2].
        kind, params, h, Dm, Db: material kind and parameters, thickness [m], membrane (3,3) [N/m] and bending (3,3) [N m] matrices.
    Outputs:
        fe: (E, 27) internal force Q = dU/de [N, N m].
        energy: (E,) strain energy [J].
        status: (E,) STATUS_* code.
    """
    E = dofs.shape[0]
    P = weights.shape[1]
    for e in prange(E):
        ex = np.empty((9, 3))
        _gather(q, dofs[e], ex)
        S = np.zeros(3)
        D = np.zeros((3, 3))
        f = np.zeros((9, 3))
        u_e = 0.0
        st = 0
        for p in range(P):
            ph = phi[e, p]
            g = _point_kinematics(ex, ph)
            st, u_p, nh, m, kappa, M = _point_state(kind, params, h, Dm, Db, g, S, D, False)
            if st != 0:
                break
            w = weights[e, p]
            u_e += w * u_p
            rx = g[0]
            ry = g[1]
            veff = M[0] * g[2] + M[1] * g[3] + 2.0 * M[2] * g[4]
            pe = _project_over_m(veff, nh, m)
            pex = _cross(pe, rx)
            pey = _cross(pe, ry)
            z = np.empty((5, 3))
            for d in range(3):
                z[0, d] = w * (S[0] * rx[d] + S[2] * ry[d] - pey[d])
                z[1, d] = w * (S[1] * ry[d] + S[2] * rx[d] + pex[d])
                z[2, d] = w * M[0] * nh[d]
                z[3, d] = w * M[1] * nh[d]
                z[4, d] = w * 2.0 * M[2] * nh[d]
            for a in range(9):
                for k in range(5):
                    c = ph[k, a]
                    for d in range(3):
                        f[a, d] += c * z[k, d]
        status[e] = st
        energy[e] = u_e
        for a in range(9):
            for d in range(3):
                fe[e, 3 * a + d] = f[a, d]


@njit(cache=True, parallel=True)
def plate_forces_tangents(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, Ke, energy, status):
    """Elastic forces and their exact tangent K = dQ/de of every element.

    Same arguments as `plate_forces`, plus the output Ke: (E, 27, 27) [N/m, N, N m].
    """
    E = dofs.shape[0]
    P = weights.shape[1]
    for e in prange(E):
        ex = np.empty((9, 3))
        _gather(q, dofs[e], ex)
        S = np.zeros(3)
        D = np.zeros((3, 3))
        f = np.zeros((9, 3))
        K = np.zeros((9, 9, 3, 3))
        Z = np.empty((5, 9, 3, 3))
        U1 = np.zeros((6, 3))
        U2 = np.zeros((6, 3))
        B = np.empty((6, 3))
        DB = np.empty((6, 3))
        u_e = 0.0
        st = 0
        for p in range(P):
            ph = phi[e, p]
            g = _point_kinematics(ex, ph)
            st, u_p, nh, m, kappa, M = _point_state(kind, params, h, Dm, Db, g, S, D, True)
            if st != 0:
                break
            w = weights[e, p]
            u_e += w * u_p
            rx = g[0]
            ry = g[1]
            # --- force (as in plate_forces) ---
            veff = M[0] * g[2] + M[1] * g[3] + 2.0 * M[2] * g[4]
            pe = _project_over_m(veff, nh, m)
            pex = _cross(pe, rx)
            pey = _cross(pe, ry)
            for d in range(3):
                zx = w * (S[0] * rx[d] + S[2] * ry[d] - pey[d])
                zy = w * (S[1] * ry[d] + S[2] * rx[d] + pex[d])
                for a in range(9):
                    f[a, d] += ph[0, a] * zx + ph[1, a] * zy + w * nh[d] * (
                        ph[2, a] * M[0] + ph[3, a] * M[1] + 2.0 * ph[4, a] * M[2]
                    )
            # --- strain gradients: B(a)[c] = Nx_a U1[c] + Ny_a U2[c] + (curvature rows) Ncc_a nh ---
            for d in range(3):
                U1[0, d] = rx[d]
                U1[2, d] = ry[d]
                U2[1, d] = ry[d]
                U2[2, d] = rx[d]
            for c in range(3):
                vc = g[2 + c] * (2.0 if c == 2 else 1.0)
                pc = _project_over_m(vc, nh, m)
                pcx = _cross(pc, rx)
                pcy = _cross(pc, ry)
                for d in range(3):
                    U1[3 + c, d] = -pcy[d]
                    U2[3 + c, d] = pcx[d]
            # --- geometric-stiffness matrices of the point ---
            Xm = _skew(rx)
            Ym = _skew(ry)
            PXm = (Xm - np.outer(nh, nh @ Xm)) / m  # P [r_x]x / m
            PYm = (Ym - np.outer(nh, nh @ Ym)) / m
            vdn = veff @ nh
            H = (-(np.outer(veff, nh) + np.outer(nh, veff)) - vdn * np.eye(3) + 3.0 * vdn * np.outer(nh, nh)) / (m * m)
            XHX = Xm @ H @ Xm
            XHY = Xm @ H @ Ym
            YHX = Ym @ H @ Xm
            YHY = Ym @ H @ Ym
            Pm = _skew(pe)
            # --- Z_k(b): K_ab = sum_k phi_k(a) Z_k(b), material + geometric parts ---
            for b in range(9):
                nx_b = ph[0, b]
                ny_b = ph[1, b]
                wb_b = ph[2, b] * M[0] + ph[3, b] * M[1] + 2.0 * ph[4, b] * M[2]
                for c in range(6):
                    for d in range(3):
                        B[c, d] = nx_b * U1[c, d] + ny_b * U2[c, d]
                for d in range(3):
                    B[3, d] += ph[2, b] * nh[d]
                    B[4, d] += ph[3, b] * nh[d]
                    B[5, d] += 2.0 * ph[4, b] * nh[d]
                for c in range(3):
                    for d in range(3):
                        DB[c, d] = w * (D[c, 0] * B[0, d] + D[c, 1] * B[1, d] + D[c, 2] * B[2, d])
                        DB[3 + c, d] = w * (Db[c, 0] * B[3, d] + Db[c, 1] * B[4, d] + Db[c, 2] * B[5, d])
                sm1 = w * (S[0] * nx_b + S[2] * ny_b)
                sm2 = w * (S[1] * ny_b + S[2] * nx_b)
                for i in range(3):
                    for j in range(3):
                        v1 = 0.0
                        v2 = 0.0
                        for c in range(6):
                            v1 += U1[c, i] * DB[c, j]
                            v2 += U2[c, i] * DB[c, j]
                        t1 = w * (-wb_b * PYm[j, i] + ny_b * YHX[i, j] - nx_b * YHY[i, j] - ny_b * Pm[i, j])
                        t2 = w * (wb_b * PXm[j, i] - ny_b * XHX[i, j] + nx_b * XHY[i, j] + nx_b * Pm[i, j])
                        t3 = w * (ny_b * PXm[i, j] - nx_b * PYm[i, j])
                        if i == j:
                            t1 += sm1
                            t2 += sm2
                        Z[0, b, i, j] = v1 + t1
                        Z[1, b, i, j] = v2 + t2
                        Z[2, b, i, j] = nh[i] * DB[3, j] + M[0] * t3
                        Z[3, b, i, j] = nh[i] * DB[4, j] + M[1] * t3
                        Z[4, b, i, j] = 2.0 * nh[i] * DB[5, j] + 2.0 * M[2] * t3
            for a in range(9):
                for b in range(a, 9):
                    for k in range(5):
                        c = ph[k, a]
                        if c != 0.0:
                            for i in range(3):
                                for j in range(3):
                                    K[a, b, i, j] += c * Z[k, b, i, j]
        status[e] = st
        energy[e] = u_e
        for a in range(9):
            for d in range(3):
                fe[e, 3 * a + d] = f[a, d]
            for b in range(a, 9):
                for i in range(3):
                    for j in range(3):
                        Ke[e, 3 * a + i, 3 * b + j] = K[a, b, i, j]
                        Ke[e, 3 * b + j, 3 * a + i] = K[a, b, i, j]
