"""Numba kernels of the ANCF thin-plate triangle: elastic forces, exact tangents, strain energy.

One compiled path for every material law (selected by an integer kind, physics/materials.py) and
every quadrature rule. Loops run over elements (in parallel) x quadrature points; element vectors
and blocks are written to per-element buffers and scattered serially elsewhere (scatter-adds in a
prange race).

Notation per quadrature point (docs/formulation.md, eqs. (2.1)-(2.3) and (3.1)-(3.8)): r_x, r_y, r_xx, r_yy, r_xy from the
element coordinates ex (9 nodal 3-vectors); n = r_x x r_y, m = |n|, n^ = n/m, P = I - n^ n^T.
Membrane strain eps = [1/2 (r_x.r_x - 1), 1/2 (r_y.r_y - 1), r_x.r_y] with resultant S (N/m) and
material tangent D; curvature kappa = [n^.r_xx, n^.r_yy, 2 n^.r_xy] with moment M = D_kap kappa.

The shape-function derivatives enter through the 5 scalars phi_k(a) = (N_x, N_y, N_xx, N_yy, N_xy)
of shape function a. Both the force and the tangent factor through them:
    f_a = sum_k phi_k(a) z_k                 (z_k: 3-vectors of the point)
    K_ab = sum_kl phi_k(a) phi_l(b) W_kl     (W_kl: 3x3 blocks of the point; see _tangents_range)
which is what keeps the cost at a few thousand flops per point (no 27-wide products).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

STATUS_OK = 0
STATUS_DEGENERATE_NORMAL = 1  # r_x x r_y vanished: the surface folded onto a line
STATUS_INVERTED_MEMBRANE = 2  # det C <= 0: the membrane was crushed (incompressible laws)

# Performance notes (benchmarks/bench_kernels.py measures them against an older copy):
#  - no allocation below the element loop: every buffer is allocated once per chunk of elements
#    and the point-level algebra is scalar code or fixed-size loops over those buffers;
#  - the tangent uses K_ab = sum_kl phi_k(a) phi_l(b) W_kl with the structure of W (see
#    _tangents_range): per point 18 3x3 blocks are prepared, then a rank-2 update of 9 x 81
#    contiguous lanes (the one loop LLVM vectorises: numba runs no SLP vectoriser, and loops of
#    9 are unrolled to scalar code) and a scalar a <= b loop for the bending-bending part;
#  - small calls run serially (no parallel region: its launch costs more than the elements);
#    larger ones run over a few chunks of elements, each chunk with its own buffers.
# error_model="numpy" drops the division-by-zero checks (the divisors m and det C are tested
# before use). No fastmath, not even "contract": fused multiply-adds are ~15 % faster here but
# break exact cancellations (a x b - a x b != 0, so symmetric states get asymmetric round-off),
# and the fin formation (physics/fin.py) then converged to a different buckled state.
_OPTIONS = dict(cache=True, error_model="numpy")

SERIAL_ELEMENTS = 16  # calls with fewer elements run serially (no parallel region)
PARALLEL_CHUNKS = 16  # larger calls split the elements into at most this many chunks (prange iterations)
CHUNK_ELEMENTS = 8  # ... of at least this many elements


@njit(cache=True)
def _n_chunks(E):
    """Number of element chunks of a call: 1 (serial) below SERIAL_ELEMENTS, else 2..PARALLEL_CHUNKS.

    (numba.get_num_threads would make the kernels uncacheable; prange spreads the chunks over
    the threads, and a chunk's buffers cost far less than its elements.)
    """
    if E < SERIAL_ELEMENTS:
        return 1
    return min(PARALLEL_CHUNKS, max(2, E // CHUNK_ELEMENTS))


@njit(**_OPTIONS)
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
            for i in range(3):
                for j in range(3):
                    D[i, j] = Dm[i, j]
        return 0.5 * (S[0] * e0 + S[1] * e1 + S[2] * e2)
    # Incompressible Mooney-Rivlin: psi(a, b, c) = c1 (a + b + 1/J - 3) + c2 (J + (a + b)/J - 3)
    # with a = C11, b = C22, c = C12, J = det C; S = [2 psi_a, 2 psi_b, psi_c] (engineering shear).
    # Written out with Jg = dJ/d(a, b, c) = (b, a, -2c), t = (1, 1, 0), ug = d(1/J) = -Jg/J^2,
    # Jh = d2J = [[0, 1, 0], [1, 0, 0], [0, 0, -2]], uh = d2(1/J) = 2 Jg Jg^T/J^3 - Jh/J^2:
    #   psi_i = c1 (t_i + ug_i) + c2 (Jg_i + t_i/J + s ug_i)          (s = a + b)
    #   psi_ij = c1 uh_ij + c2 (Jh_ij + t_i ug_j + t_j ug_i + s uh_ij)
    c1 = params[0]
    c2 = params[1]
    J = cxx * cyy - cxy * cxy
    if J <= 0.0:
        return -1.0
    u = 1.0 / J
    uu = u * u
    g0 = cyy
    g1 = cxx
    g2 = -2.0 * cxy
    ug0 = -g0 * uu
    ug1 = -g1 * uu
    ug2 = -g2 * uu
    s = cxx + cyy
    S[0] = 2.0 * h * (c1 * (1.0 + ug0) + c2 * (g0 + u + s * ug0))
    S[1] = 2.0 * h * (c1 * (1.0 + ug1) + c2 * (g1 + u + s * ug1))
    S[2] = h * (c1 * ug2 + c2 * (g2 + s * ug2))
    if want_tangent:
        uuu = uu * u
        uh = 2.0 * g0 * g0 * uuu
        D[0, 0] = 4.0 * h * (c1 * uh + c2 * (2.0 * ug0 + s * uh))
        uh = 2.0 * g1 * g1 * uuu
        D[1, 1] = 4.0 * h * (c1 * uh + c2 * (2.0 * ug1 + s * uh))
        uh = 2.0 * g2 * g2 * uuu + 2.0 * uu
        D[2, 2] = h * (c1 * uh + c2 * (-2.0 + s * uh))
        uh = 2.0 * g0 * g1 * uuu - uu
        D[0, 1] = 4.0 * h * (c1 * uh + c2 * (1.0 + ug1 + ug0 + s * uh))
        D[1, 0] = D[0, 1]
        uh = 2.0 * g0 * g2 * uuu
        D[0, 2] = 2.0 * h * (c1 * uh + c2 * (ug2 + s * uh))
        D[2, 0] = D[0, 2]
        uh = 2.0 * g1 * g2 * uuu
        D[1, 2] = 2.0 * h * (c1 * uh + c2 * (ug2 + s * uh))
        D[2, 1] = D[1, 2]
    return h * (c1 * (s + u - 3.0) + c2 * (J + s * u - 3.0))


# inline="always": as a separate call the force kernel ran 1.4x slower (benchmarks/bench_kernels.py).
@njit(inline="always", **_OPTIONS)
def _point_kinematics(ex, ph, g):
    """g (5, 3) = r_x, r_y, r_xx, r_yy, r_xy at one point (ph: (5, 9) derivatives there) and the
    unit normal: returns (status, m = |r_x x r_y|, n^ (3 scalars))."""
    for k in range(5):
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        for a in range(9):
            c = ph[k, a]
            g0 += c * ex[a, 0]
            g1 += c * ex[a, 1]
            g2 += c * ex[a, 2]
        g[k, 0] = g0
        g[k, 1] = g1
        g[k, 2] = g2
    rx0 = g[0, 0]
    rx1 = g[0, 1]
    rx2 = g[0, 2]
    ry0 = g[1, 0]
    ry1 = g[1, 1]
    ry2 = g[1, 2]
    n0 = rx1 * ry2 - rx2 * ry1
    n1 = rx2 * ry0 - rx0 * ry2
    n2 = rx0 * ry1 - rx1 * ry0
    m = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if not (m > 1e-12):
        return STATUS_DEGENERATE_NORMAL, m, 0.0, 0.0, 0.0
    return STATUS_OK, m, n0 / m, n1 / m, n2 / m


@njit(**_OPTIONS)
def _point_state(kind, params, h, Dm, Db, ex, ph, g, S, D, want_tangent):
    """Kinematics and stress resultants at one point (ph: (5, 9) derivatives there).

    Fills g (5, 3) = r_x, r_y, r_xx, r_yy, r_xy, S and (want_tangent) D.
    Returns (status, energy per area, m, n^ (3 scalars), M (3 scalars)).
    """
    st, m, nh0, nh1, nh2 = _point_kinematics(ex, ph, g)
    if st != STATUS_OK:
        return st, 0.0, m, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    rx0 = g[0, 0]
    rx1 = g[0, 1]
    rx2 = g[0, 2]
    ry0 = g[1, 0]
    ry1 = g[1, 1]
    ry2 = g[1, 2]
    cxx = rx0 * rx0 + rx1 * rx1 + rx2 * rx2
    cyy = ry0 * ry0 + ry1 * ry1 + ry2 * ry2
    cxy = rx0 * ry0 + rx1 * ry1 + rx2 * ry2
    # det C tested here, not through the sign of the energy: round-off can leave the energy of
    # an unstrained point a few ulp below zero.
    if kind != 0 and cxx * cyy - cxy * cxy <= 0.0:
        return STATUS_INVERTED_MEMBRANE, 0.0, m, nh0, nh1, nh2, 0.0, 0.0, 0.0
    energy = _membrane_law(kind, params, h, Dm, cxx, cyy, cxy, S, D, want_tangent)
    k0 = nh0 * g[2, 0] + nh1 * g[2, 1] + nh2 * g[2, 2]
    k1 = nh0 * g[3, 0] + nh1 * g[3, 1] + nh2 * g[3, 2]
    k2 = 2.0 * (nh0 * g[4, 0] + nh1 * g[4, 1] + nh2 * g[4, 2])
    M0 = Db[0, 0] * k0 + Db[0, 1] * k1 + Db[0, 2] * k2
    M1 = Db[1, 0] * k0 + Db[1, 1] * k1 + Db[1, 2] * k2
    M2 = Db[2, 0] * k0 + Db[2, 1] * k1 + Db[2, 2] * k2
    energy += 0.5 * (M0 * k0 + M1 * k1 + M2 * k2)
    return STATUS_OK, energy, m, nh0, nh1, nh2, M0, M1, M2


@njit(**_OPTIONS)
def _curvature_projection(g, c, nh0, nh1, nh2, m):
    """p_c = P (r_xx, r_yy, 2 r_xy)_c / m (3 scalars): the normal's part of curvature row c's
    gradient (d kappa_c / d r_x = -(p_c x r_y) ... , see _tangents_range) and of its rate."""
    fac = 2.0 if c == 2 else 1.0
    v0 = fac * g[2 + c, 0]
    v1 = fac * g[2 + c, 1]
    v2 = fac * g[2 + c, 2]
    vdn = nh0 * v0 + nh1 * v1 + nh2 * v2
    return (v0 - vdn * nh0) / m, (v1 - vdn * nh1) / m, (v2 - vdn * nh2) / m


@njit(inline="always", **_OPTIONS)
def _moment_projection(g, m, nh0, nh1, nh2, M0, M1, M2):
    """p_e = P v_eff / m (3 scalars), v_eff = M0 r_xx + M1 r_yy + 2 M2 r_xy: the moments' part of
    the force on r_x and r_y (and of the tangent's geometric terms)."""
    v0 = M0 * g[2, 0] + M1 * g[3, 0] + 2.0 * M2 * g[4, 0]
    v1 = M0 * g[2, 1] + M1 * g[3, 1] + 2.0 * M2 * g[4, 1]
    v2 = M0 * g[2, 2] + M1 * g[3, 2] + 2.0 * M2 * g[4, 2]
    vdn = nh0 * v0 + nh1 * v1 + nh2 * v2
    return (v0 - vdn * nh0) / m, (v1 - vdn * nh1) / m, (v2 - vdn * nh2) / m


@njit(inline="always", **_OPTIONS)
def _viscous_resultants(g, vx, ph, gv, m, nh0, nh1, nh2, Dv, Dbv, res, rate):
    """Kelvin-Voigt resultants at one point (physics/elements/viscous.py): gv (5, 3) = the velocity
    gradients v_x, v_y, v_xx, v_yy, v_xy from the element velocities vx (9, 3); rate (6,) = the
    strain rates (eps_dot, kappa_dot); res (6,) = (Dv eps_dot, Dbv kappa_dot) [N/m, N]."""
    for k in range(5):
        for d in range(3):
            t = 0.0
            for a in range(9):
                t += ph[k, a] * vx[a, d]
            gv[k, d] = t
    rx0, rx1, rx2 = g[0, 0], g[0, 1], g[0, 2]
    ry0, ry1, ry2 = g[1, 0], g[1, 1], g[1, 2]
    e0 = rx0 * gv[0, 0] + rx1 * gv[0, 1] + rx2 * gv[0, 2]
    e1 = ry0 * gv[1, 0] + ry1 * gv[1, 1] + ry2 * gv[1, 2]
    e2 = rx0 * gv[1, 0] + rx1 * gv[1, 1] + rx2 * gv[1, 2] + ry0 * gv[0, 0] + ry1 * gv[0, 1] + ry2 * gv[0, 2]
    rate[0] = e0
    rate[1] = e1
    rate[2] = e2
    for c in range(3):
        fac = 2.0 if c == 2 else 1.0
        p0, p1, p2 = _curvature_projection(g, c, nh0, nh1, nh2, m)
        # fac n^.w_c + (p x r_x).v_y - (p x r_y).v_x
        r = fac * (nh0 * gv[2 + c, 0] + nh1 * gv[2 + c, 1] + nh2 * gv[2 + c, 2])
        r += (p1 * rx2 - p2 * rx1) * gv[1, 0] + (p2 * rx0 - p0 * rx2) * gv[1, 1] + (p0 * rx1 - p1 * rx0) * gv[1, 2]
        r -= (p1 * ry2 - p2 * ry1) * gv[0, 0] + (p2 * ry0 - p0 * ry2) * gv[0, 1] + (p0 * ry1 - p1 * ry0) * gv[0, 2]
        rate[3 + c] = r
    k0 = rate[3]
    k1 = rate[4]
    k2 = rate[5]
    for i in range(3):
        res[i] = Dv[i, 0] * e0 + Dv[i, 1] * e1 + Dv[i, 2] * e2
        res[3 + i] = Dbv[i, 0] * k0 + Dbv[i, 1] * k1 + Dbv[i, 2] * k2


@njit(**_OPTIONS)
def _point_force(w, g, S, m, nh0, nh1, nh2, M0, M1, M2, ph, f):
    """f_a += sum_k phi_k(a) z_k at one point; returns p_e = P v_eff / m (3 scalars)."""
    rx0 = g[0, 0]
    rx1 = g[0, 1]
    rx2 = g[0, 2]
    ry0 = g[1, 0]
    ry1 = g[1, 1]
    ry2 = g[1, 2]
    pe0, pe1, pe2 = _moment_projection(g, m, nh0, nh1, nh2, M0, M1, M2)
    # p_e x r_x and p_e x r_y
    pex0 = pe1 * rx2 - pe2 * rx1
    pex1 = pe2 * rx0 - pe0 * rx2
    pex2 = pe0 * rx1 - pe1 * rx0
    pey0 = pe1 * ry2 - pe2 * ry1
    pey1 = pe2 * ry0 - pe0 * ry2
    pey2 = pe0 * ry1 - pe1 * ry0
    S0 = S[0]
    S1 = S[1]
    S2 = S[2]
    zx0 = w * (S0 * rx0 + S2 * ry0 - pey0)
    zx1 = w * (S0 * rx1 + S2 * ry1 - pey1)
    zx2 = w * (S0 * rx2 + S2 * ry2 - pey2)
    zy0 = w * (S1 * ry0 + S2 * rx0 + pex0)
    zy1 = w * (S1 * ry1 + S2 * rx1 + pex1)
    zy2 = w * (S1 * ry2 + S2 * rx2 + pex2)
    wM0 = w * M0
    wM1 = w * M1
    wM2 = 2.0 * w * M2
    for a in range(9):
        cx = ph[0, a]
        cy = ph[1, a]
        cn = ph[2, a] * wM0 + ph[3, a] * wM1 + ph[4, a] * wM2
        f[a, 0] += cx * zx0 + cy * zy0 + cn * nh0
        f[a, 1] += cx * zx1 + cy * zy1 + cn * nh1
        f[a, 2] += cx * zx2 + cy * zy2 + cn * nh2
    return pe0, pe1, pe2


@njit(**_OPTIONS)
def _forces_range(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, energy, status, e_begin, e_end, viscous, vel, Dvf, Dbvf):
    """plate_internal_forces on the elements e_begin <= e < e_end (serial; buffers allocated once)."""
    P = weights.shape[1]
    ex = np.empty((9, 3))
    vx = np.empty((9, 3))
    g = np.empty((5, 3))
    gv = np.empty((5, 3))
    S = np.empty(3)
    D = np.empty((3, 3))
    f = np.empty((9, 3))
    res = np.empty(6)
    rate = np.empty(6)
    for e in range(e_begin, e_end):
        for a in range(9):
            for d in range(3):
                i = dofs[e, 3 * a + d]
                ex[a, d] = q[i]
                if viscous:
                    vx[a, d] = vel[i]
                f[a, d] = 0.0
        u_e = 0.0
        st = 0
        for p in range(P):
            ph = phi[e, p]
            st, u_p, m, nh0, nh1, nh2, M0, M1, M2 = _point_state(kind, params, h, Dm, Db, ex, ph, g, S, D, False)
            if st != 0:
                break
            w = weights[e, p]
            u_e += w * u_p
            if viscous:  # the force is linear in the resultants: add the viscous ones
                _viscous_resultants(g, vx, ph, gv, m, nh0, nh1, nh2, Dvf, Dbvf, res, rate)
                S[0] += res[0]
                S[1] += res[1]
                S[2] += res[2]
                M0 += res[3]
                M1 += res[4]
                M2 += res[5]
            _point_force(w, g, S, m, nh0, nh1, nh2, M0, M1, M2, ph, f)
        status[e] = st
        energy[e] = u_e
        for a in range(9):
            for d in range(3):
                fe[e, 3 * a + d] = f[a, d]


@njit(**_OPTIONS)
def _tangents_range(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, Ke, energy, status, e_begin, e_end, stiffness_weight, Dv, Dbv, viscous, vel, Dvf, Dbvf):
    """plate_iteration_tangents on the elements e_begin <= e < e_end (serial; buffers allocated once).

    Ke = a K + Int B^T diag(Dv, Dbv) B dA with a = stiffness_weight: the stiffness weighted, plus a
    material-type term with constant moduli (Kelvin-Voigt damping's velocity tangent, weighted,
    physics/elements/viscous.py). Both share B, so the term costs 9 products per point: the
    material part uses the moduli a D + Dv and a D_kap + Dbv, the geometric part the stresses
    a S and a M. a = 1 with Dv = Dbv = 0 is the elastic tangent, bitwise. a = 0 is the material
    term alone: the forces are then not evaluated (fe and energy are left zero). viscous, vel, Dvf,
    Dbvf: fe includes the Kelvin-Voigt force, as in _forces_range (the tangent does not).

    Per point, with B(a) = sum_l phi_l(a) V_l the (6, 3) strain gradient of shape function a
    (V_0 = U1, V_1 = U2: membrane rows and the normal's part of the curvature rows; V_{2+c}: the
    curvature row c times n^, with psi = (N_xx, N_yy, 2 N_xy)), the point's tangent is
        K_ab = sum_kl phi_k(a) phi_l(b) W_kl,   W_kl = w V_k^T diag(D, D_kap) V_l + geometric part.
    Its structure: W_kl (k, l < 2) are full 3x3 (W_10 = W_01^T); the k < 2 <= l blocks are
    (vector x n^) plus M-multiples of P [r]x / m; the bending-bending blocks are D_kap multiples
    of n^ n^T. With D and D_kap symmetric (every law: they are Hessians) this gives
        K_ab = L_ab + L_ba^T + beta(a, b) n^ n^T,   L_ab = N_x(a) Z0(b) + N_y(a) Z1(b),
        Z0(b) = (N_x(b) W_00 + N_y(b) W_01)/2 + Q0(b),  Z1(b) = (N_x(b) W_10 + N_y(b) W_11)/2 + Q1(b),
    Q0, Q1 the k < 2 <= l blocks contracted with psi(b), beta = w psi(a).D_kap psi(b).
    L (all a, b) is a rank-2 update of 9 x 81 contiguous lanes per point (vectorised); the
    bending-bending part is accumulated for a <= b only (6 entries of n^ n^T); Ke is exactly symmetric.
    """
    P = weights.shape[1]
    ex = np.empty((9, 3))
    g = np.empty((5, 3))
    S = np.empty(3)
    D = np.empty((3, 3))
    f = np.empty((9, 3))
    L = np.empty(729)  # L[81 a + 9 b + 3 i + j]: K_ab = L_ab + L_ba^T
    R = np.empty((2, 81))  # rows of the point
    Bn = np.empty(486)  # Bn[6 (9 a + b) + s]: bending-bending blocks, a <= b
    wdpsi = np.empty((9, 3))  # w D_kap psi(b)
    U1 = np.empty((6, 3))
    U2 = np.empty((6, 3))
    DU1 = np.empty((6, 3))
    DU2 = np.empty((6, 3))
    W = np.empty((4, 3, 3))  # W00, W01, W10, W11
    X = np.empty((3, 3))  # [r_x]x
    Y = np.empty((3, 3))  # [r_y]x
    H = np.empty((3, 3))
    HX = np.empty((3, 3))
    HY = np.empty((3, 3))
    PX = np.empty((3, 3))  # P [r_x]x / m
    PY = np.empty((3, 3))
    psi = np.empty((9, 3))  # psi(b) = (N_xx, N_yy, 2 N_xy)
    nh = np.empty(3)
    vx = np.empty((9, 3))
    gv = np.empty((5, 3))
    Sf = np.empty(3)  # elastic + viscous membrane resultants of the force
    res = np.empty(6)
    rate = np.empty(6)
    a_k = stiffness_weight
    Dt = np.empty((3, 3))  # the tangent's membrane moduli a D + Dv
    Dbt = np.empty((3, 3))  # ... and bending moduli a D_kap + Dbv (constant)
    St = np.empty(3)  # a S
    for i in range(3):
        for j in range(3):
            Dbt[i, j] = a_k * Db[i, j] + Dbv[i, j]
    for e in range(e_begin, e_end):
        for a in range(9):
            for d in range(3):
                i = dofs[e, 3 * a + d]
                ex[a, d] = q[i]
                if viscous:
                    vx[a, d] = vel[i]
                f[a, d] = 0.0
            for u in range(81):
                L[81 * a + u] = 0.0
            for u in range(54):
                Bn[54 * a + u] = 0.0
        u_e = 0.0
        st = 0
        for p in range(P):
            ph = phi[e, p]
            st, u_p, m, nh0, nh1, nh2, M0, M1, M2 = _point_state(kind, params, h, Dm, Db, ex, ph, g, S, D, True)
            if st != 0:
                break
            w = weights[e, p]
            if a_k == 0.0:
                pe0 = 0.0
                pe1 = 0.0
                pe2 = 0.0
            elif viscous:
                u_e += w * u_p
                # The force with the viscous resultants added; the tangent's p_e is the elastic one.
                _viscous_resultants(g, vx, ph, gv, m, nh0, nh1, nh2, Dvf, Dbvf, res, rate)
                for i in range(3):
                    Sf[i] = S[i] + res[i]
                _point_force(w, g, Sf, m, nh0, nh1, nh2, M0 + res[3], M1 + res[4], M2 + res[5], ph, f)
                pe0, pe1, pe2 = _moment_projection(g, m, nh0, nh1, nh2, M0, M1, M2)
            else:
                u_e += w * u_p
                pe0, pe1, pe2 = _point_force(w, g, S, m, nh0, nh1, nh2, M0, M1, M2, ph, f)
            # From here on the tangent's weighted stresses and moduli (a = 1, Dv = 0: the same values).
            for i in range(3):
                St[i] = a_k * S[i]
                for j in range(3):
                    Dt[i, j] = a_k * D[i, j] + Dv[i, j]
            M0 = a_k * M0
            M1 = a_k * M1
            M2 = a_k * M2
            pe0 = a_k * pe0
            pe1 = a_k * pe1
            pe2 = a_k * pe2
            nh[0] = nh0
            nh[1] = nh1
            nh[2] = nh2
            rx0 = g[0, 0]
            rx1 = g[0, 1]
            rx2 = g[0, 2]
            ry0 = g[1, 0]
            ry1 = g[1, 1]
            ry2 = g[1, 2]
            # --- strain gradients: U1, U2 (6, 3); curvature rows -(p_c x r_y), p_c x r_x ---
            for d in range(3):
                U1[0, d] = g[0, d]
                U1[1, d] = 0.0
                U1[2, d] = g[1, d]
                U2[0, d] = 0.0
                U2[1, d] = g[1, d]
                U2[2, d] = g[0, d]
            for c in range(3):
                p0, p1, p2 = _curvature_projection(g, c, nh0, nh1, nh2, m)
                U1[3 + c, 0] = -(p1 * ry2 - p2 * ry1)
                U1[3 + c, 1] = -(p2 * ry0 - p0 * ry2)
                U1[3 + c, 2] = -(p0 * ry1 - p1 * ry0)
                U2[3 + c, 0] = p1 * rx2 - p2 * rx1
                U2[3 + c, 1] = p2 * rx0 - p0 * rx2
                U2[3 + c, 2] = p0 * rx1 - p1 * rx0
            # --- material part of W_kl (k, l < 2): w U_k^T diag(D, D_kap) U_l ---
            for r in range(3):
                for d in range(3):
                    DU1[r, d] = Dt[r, 0] * U1[0, d] + Dt[r, 1] * U1[1, d] + Dt[r, 2] * U1[2, d]
                    DU2[r, d] = Dt[r, 0] * U2[0, d] + Dt[r, 1] * U2[1, d] + Dt[r, 2] * U2[2, d]
                    DU1[3 + r, d] = Dbt[r, 0] * U1[3, d] + Dbt[r, 1] * U1[4, d] + Dbt[r, 2] * U1[5, d]
                    DU2[3 + r, d] = Dbt[r, 0] * U2[3, d] + Dbt[r, 1] * U2[4, d] + Dbt[r, 2] * U2[5, d]
            for i in range(3):
                for j in range(3):
                    s00 = 0.0
                    s01 = 0.0
                    s10 = 0.0
                    s11 = 0.0
                    for r in range(6):
                        s00 += U1[r, i] * DU1[r, j]
                        s01 += U1[r, i] * DU2[r, j]
                        s10 += U2[r, i] * DU1[r, j]
                        s11 += U2[r, i] * DU2[r, j]
                    W[0, i, j] = s00
                    W[1, i, j] = s01
                    W[2, i, j] = s10
                    W[3, i, j] = s11
            # --- geometric part: X = [r_x]x, Y = [r_y]x, H = d2(n^.v_eff)/dn2 scaled, P[r]x/m ---
            v0 = M0 * g[2, 0] + M1 * g[3, 0] + 2.0 * M2 * g[4, 0]
            v1 = M0 * g[2, 1] + M1 * g[3, 1] + 2.0 * M2 * g[4, 1]
            v2 = M0 * g[2, 2] + M1 * g[3, 2] + 2.0 * M2 * g[4, 2]
            vdn = v0 * nh0 + v1 * nh1 + v2 * nh2
            mm = m * m
            X[0, 0] = 0.0
            X[0, 1] = -rx2
            X[0, 2] = rx1
            X[1, 0] = rx2
            X[1, 1] = 0.0
            X[1, 2] = -rx0
            X[2, 0] = -rx1
            X[2, 1] = rx0
            X[2, 2] = 0.0
            Y[0, 0] = 0.0
            Y[0, 1] = -ry2
            Y[0, 2] = ry1
            Y[1, 0] = ry2
            Y[1, 1] = 0.0
            Y[1, 2] = -ry0
            Y[2, 0] = -ry1
            Y[2, 1] = ry0
            Y[2, 2] = 0.0
            for i in range(3):
                vi = v0 if i == 0 else (v1 if i == 1 else v2)
                ni = nh[i]
                for j in range(3):
                    vj = v0 if j == 0 else (v1 if j == 1 else v2)
                    hij = -(vi * nh[j] + ni * vj) + 3.0 * vdn * ni * nh[j]
                    if i == j:
                        hij -= vdn
                    H[i, j] = hij / mm
            for j in range(3):
                nX = nh0 * X[0, j] + nh1 * X[1, j] + nh2 * X[2, j]
                nY = nh0 * Y[0, j] + nh1 * Y[1, j] + nh2 * Y[2, j]
                for i in range(3):
                    PX[i, j] = (X[i, j] - nh[i] * nX) / m
                    PY[i, j] = (Y[i, j] - nh[i] * nY) / m
            for i in range(3):
                for j in range(3):
                    HX[i, j] = H[i, 0] * X[0, j] + H[i, 1] * X[1, j] + H[i, 2] * X[2, j]
                    HY[i, j] = H[i, 0] * Y[0, j] + H[i, 1] * Y[1, j] + H[i, 2] * Y[2, j]
            for i in range(3):
                for j in range(3):
                    xhx = X[i, 0] * HX[0, j] + X[i, 1] * HX[1, j] + X[i, 2] * HX[2, j]
                    xhy = X[i, 0] * HY[0, j] + X[i, 1] * HY[1, j] + X[i, 2] * HY[2, j]
                    yhx = Y[i, 0] * HX[0, j] + Y[i, 1] * HX[1, j] + Y[i, 2] * HX[2, j]
                    yhy = Y[i, 0] * HY[0, j] + Y[i, 1] * HY[1, j] + Y[i, 2] * HY[2, j]
                    W[0, i, j] = w * (W[0, i, j] - yhy)
                    W[1, i, j] = w * (W[1, i, j] + yhx)
                    W[2, i, j] = w * (W[2, i, j] + xhy)
                    W[3, i, j] = w * (W[3, i, j] - xhx)
            # [p_e]x: -w in W01, +w in W10; the membrane resultants on the diagonals.
            W[1, 0, 1] += w * pe2
            W[1, 0, 2] -= w * pe1
            W[1, 1, 0] -= w * pe2
            W[1, 1, 2] += w * pe0
            W[1, 2, 0] += w * pe1
            W[1, 2, 1] -= w * pe0
            W[2, 0, 1] -= w * pe2
            W[2, 0, 2] += w * pe1
            W[2, 1, 0] += w * pe2
            W[2, 1, 2] -= w * pe0
            W[2, 2, 0] -= w * pe1
            W[2, 2, 1] += w * pe0
            for i in range(3):
                W[0, i, i] += w * St[0]
                W[1, i, i] += w * St[2]
                W[2, i, i] += w * St[2]
                W[3, i, i] += w * St[1]
            # --- rows of the point: R[0, 9 b + 3 i + j] = Z0(b)_ij, R[1] = Z1 ---
            for b in range(9):
                nxb = 0.5 * ph[0, b]
                nyb = 0.5 * ph[1, b]
                q0 = ph[2, b]
                q1 = ph[3, b]
                q2 = 2.0 * ph[4, b]
                psi[b, 0] = q0
                psi[b, 1] = q1
                psi[b, 2] = q2
                wb = w * (q0 * M0 + q1 * M1 + q2 * M2)
                d0 = w * (Dbt[0, 0] * q0 + Dbt[0, 1] * q1 + Dbt[0, 2] * q2)
                d1 = w * (Dbt[1, 0] * q0 + Dbt[1, 1] * q1 + Dbt[1, 2] * q2)
                d2 = w * (Dbt[2, 0] * q0 + Dbt[2, 1] * q1 + Dbt[2, 2] * q2)
                o = 9 * b
                for i in range(3):
                    s1 = U1[3, i] * d0 + U1[4, i] * d1 + U1[5, i] * d2
                    s2 = U2[3, i] * d0 + U2[4, i] * d1 + U2[5, i] * d2
                    for j in range(3):
                        t = 3 * i + j
                        R[0, o + t] = nxb * W[0, i, j] + nyb * W[1, i, j] + (s1 * nh[j] - wb * PY[j, i])
                        R[1, o + t] = nxb * W[2, i, j] + nyb * W[3, i, j] + (s2 * nh[j] + wb * PX[j, i])
                wdpsi[b, 0] = d0
                wdpsi[b, 1] = d1
                wdpsi[b, 2] = d2
            # --- L[a] += N_x(a) R[0] + N_y(a) R[1] (three rows a per pass: R loaded once) ---
            for a in range(0, 9, 3):
                c0 = ph[0, a]
                c1 = ph[1, a]
                e0 = ph[0, a + 1]
                e1 = ph[1, a + 1]
                g0 = ph[0, a + 2]
                g1 = ph[1, a + 2]
                o = 81 * a
                for u in range(81):
                    r0 = R[0, u]
                    r1 = R[1, u]
                    L[o + u] += c0 * r0 + c1 * r1
                    L[o + 81 + u] += e0 * r0 + e1 * r1
                    L[o + 162 + u] += g0 * r0 + g1 * r1
            # --- bending-bending part: beta(a, b) n^ n^T, a <= b (6 entries of the symmetric n^ n^T) ---
            n00 = nh0 * nh0
            n01 = nh0 * nh1
            n02 = nh0 * nh2
            n11 = nh1 * nh1
            n12 = nh1 * nh2
            n22 = nh2 * nh2
            for a in range(9):
                pa0 = psi[a, 0]
                pa1 = psi[a, 1]
                pa2 = psi[a, 2]
                for b in range(a, 9):
                    beta = pa0 * wdpsi[b, 0] + pa1 * wdpsi[b, 1] + pa2 * wdpsi[b, 2]
                    o = 6 * (9 * a + b)
                    Bn[o] += beta * n00
                    Bn[o + 1] += beta * n01
                    Bn[o + 2] += beta * n02
                    Bn[o + 3] += beta * n11
                    Bn[o + 4] += beta * n12
                    Bn[o + 5] += beta * n22
        status[e] = st
        energy[e] = u_e
        # K_ab = L_ab + L_ba^T + (bending-bending)_ab, L[81 a + 9 b + 3 i + j] = (L_ab)_ij: exactly symmetric.
        for a in range(9):
            for d in range(3):
                fe[e, 3 * a + d] = f[a, d]
            for b in range(a, 9):
                o = 6 * (9 * a + b)
                for i in range(3):
                    for j in range(3):
                        ij = (0, 1, 2, 1, 3, 4, 2, 4, 5)[3 * i + j]
                        v = L[81 * a + 9 * b + 3 * i + j] + L[81 * b + 9 * a + 3 * j + i] + Bn[o + ij]
                        Ke[e, 3 * a + i, 3 * b + j] = v
                        Ke[e, 3 * b + j, 3 * a + i] = v


@njit(cache=True)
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
    plate_internal_forces(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, energy, status, False, q, Dm, Db)


@njit(cache=True, parallel=True)
def plate_internal_forces(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, energy, status, viscous, vel, Dvf, Dbvf):
    """Elastic forces of every element plus, if `viscous`, its Kelvin-Voigt force
    Int B^T [Dvf eps_dot; Dbvf kappa_dot] dA at the velocities vel (n_dof,) [m/s, 1/s] (Dvf: tau D
    [N s/m], Dbvf: tau_b D_kap [N m s]; physics/elements/viscous.py), in one pass: one point
    kinematics and one force expression for both (the force is linear in the resultants).

    Same arguments and outputs as `plate_forces` (energy: the elastic energy alone); vel, Dvf and
    Dbvf are not read when viscous is False.
    """
    E = dofs.shape[0]
    n = _n_chunks(E)
    if n <= 1:
        _forces_range(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, energy, status, 0, E, viscous, vel, Dvf, Dbvf)
    else:
        for c in prange(n):
            _forces_range(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, energy, status, (c * E) // n, ((c + 1) * E) // n, viscous, vel, Dvf, Dbvf)


@njit(cache=True)
def plate_forces_tangents(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, Ke, energy, status):
    """Elastic forces and their exact tangent K = dQ/de of every element.

    Same arguments as `plate_forces`, plus the output Ke: (E, 27, 27) [N/m, N, N m].
    Ke is written symmetric from its a <= b blocks.
    """
    Z = np.zeros((3, 3))
    plate_iteration_tangents(q, dofs, phi, weights, kind, params, h, Dm, Db, 1.0, Z, Z, fe, Ke, energy, status, False, q, Z, Z)


@njit(cache=True, parallel=True)
def plate_iteration_tangents(q, dofs, phi, weights, kind, params, h, Dm, Db, stiffness_weight, Dv, Dbv, fe, Ke, energy, status, viscous, vel, Dvf, Dbvf):
    """Elastic forces and the weighted tangent Ke = a K + Int B^T diag(Dv, Dbv) B dA of every element.

    With a = beta h^2 and Dv, Dbv = gamma h tau D, gamma h tau_b D_kap this is a plate's whole
    share of the generalised-alpha iteration matrix, Kelvin-Voigt damping included, in one pass.
    Same arguments as `plate_forces_tangents`, plus stiffness_weight a [-, s^2] (0: the material term
    alone, fe and energy left zero) and Dv, Dbv (3, 3) constant moduli (zeros: none); viscous, vel,
    Dvf, Dbvf as in `plate_internal_forces` (fe then includes the Kelvin-Voigt force).
    """
    E = dofs.shape[0]
    n = _n_chunks(E)
    if n <= 1:
        _tangents_range(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, Ke, energy, status, 0, E, stiffness_weight, Dv, Dbv, viscous, vel, Dvf, Dbvf)
    else:
        for c in prange(n):
            _tangents_range(q, dofs, phi, weights, kind, params, h, Dm, Db, fe, Ke, energy, status, (c * E) // n, ((c + 1) * E) // n, stiffness_weight, Dv, Dbv, viscous, vel, Dvf, Dbvf)


@njit(cache=True)
def plate_material_tangents(q, dofs, phi, weights, Dm, Db, Ke, status):
    """Material part of the tangent, Int B^T diag(Dm, Db) B dA, of every element (no stress terms).

    Args as `plate_forces`, Dm (3, 3) and Db (3, 3) constant moduli (for Kelvin-Voigt damping the
    viscous ones, tau D [N s/m] and tau D_kap [N m s]). Outputs: Ke (E, 27, 27) (symmetric), status.
    """
    E = dofs.shape[0]
    fe = np.zeros((E, 27))
    energy = np.zeros(E)
    plate_iteration_tangents(q, dofs, phi, weights, 0, np.zeros(2), 0.0, Dm, Db, 0.0, Dm, Db, fe, Ke, energy, status, False, q, Dm, Db)
