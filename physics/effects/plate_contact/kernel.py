"""The plate-plate contact kernel: every slave point's contact force on the master, its reaction
on the master and (if asked) their consistent tangent; the slip anchors after a converged step.
See the package docstring for the formulation."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from physics.effects.contact import slave_point
from physics.effects.friction import FREE, SLIP, STICK, point_law
from physics.effects.plate_contact.projection import EDGE, INSIDE, NOT_CONVERGED, locate, project
from physics.effects.plate_contact.surface import surface_at, surface_point


class SlaveSet(NamedTuple):
    """One slave point set of a PlateContact: x_p = sum_j weights[p, j] q[dofs[p, 3 j : 3 j + 3]].

    Attributes:
        dofs: (P, 3B) global coordinates of each point's blocks; weights: (P, B).
        offsets: (P,) gap offsets [m]; max_penetration: (P,) depth taken as passed through [m].
        kn, cn, kt, ct: (P,) each point's normal and tangential penalty [N/m] and damping [N s/m].
    """

    dofs: np.ndarray
    weights: np.ndarray
    offsets: np.ndarray
    kn: np.ndarray
    cn: np.ndarray
    kt: np.ndarray
    ct: np.ndarray
    max_penetration: np.ndarray


class ContactLaw(NamedTuple):
    """mu_s, mu_k: friction coefficients; side: +1 or -1 (the master normal's side the slaves
    are on); mode: 0 grid search with walking projection, 1 brute force (every element)."""

    mu_s: float
    mu_k: float
    side: float
    mode: int


class PointHistory(NamedTuple):
    """The last converged step's data per point: the stick anchor (anchor_element (P,), -1: none;
    anchor_coords (P, 3) its area coordinates), the state (P,), and the projection (element (P,),
    coords (P, 3)) as the warm start."""

    anchor_element: np.ndarray
    anchor_coords: np.ndarray
    state: np.ndarray
    element: np.ndarray
    coords: np.ndarray


class PointOutputs(NamedTuple):
    """Per point outputs: states (P,), forces on the slave (P, 3) [N], normals (P, 3), gaps (P,)
    [m] (inf: no projection), elements (P,) (-1: none), coords (P, 3) area coordinates, positions
    (P, 3) [m], status (P,) projection outcome."""

    states: np.ndarray
    forces: np.ndarray
    normals: np.ndarray
    gaps: np.ndarray
    elements: np.ndarray
    coords: np.ndarray
    positions: np.ndarray
    status: np.ndarray


class PointLaw(NamedTuple):
    """One point's contact-law data (work): n (3,) unit normal, F (3,) force on the slave, A, Bv
    (3, 3) dF/dx and dF/dv of point_law, rel (3,) slip (foot point minus anchor), vrel (3,)
    relative velocity, xs (3,) the slave point."""

    n: np.ndarray
    F: np.ndarray
    A: np.ndarray
    Bv: np.ndarray
    rel: np.ndarray
    vrel: np.ndarray
    xs: np.ndarray


class TangentWork(NamedTuple):
    """Work arrays of _point_tangent, W = 3B + 27 columns: J, JV (3, W) dF/du, dF/du_dot; dxi
    (2, W) the contact point's motion; dxr, drx, dry, dn (3, W); Tn, Mn (3, 3); dg (W,); rdot
    (2, 3)."""

    J: np.ndarray
    JV: np.ndarray
    dxi: np.ndarray
    dxr: np.ndarray
    drx: np.ndarray
    dry: np.ndarray
    dn: np.ndarray
    Tn: np.ndarray
    Mn: np.ndarray
    dg: np.ndarray
    rdot: np.ndarray


@njit(cache=True)
def contact_kernel(q, v, slaves, law, mdofs, surface, grid, history, want_tangent, f, K, D, out):
    """Contact forces of one slave set (a SlaveSet) on the master; adds generalised forces to f
    (n_global,): the force on the slave points and the reaction -S(xi*)^T F on the master.

    mdofs (E, 27): the master's element coordinates; surface: MasterSurface; grid: SearchGrid;
    history: PointHistory; out: PointOutputs. Local blocks K, D (P, W, W), W = 3B + 27, over
    [slave coordinates (3B), contact element's 27] of -df/dq and -df/dv (written when
    want_tangent).
    """
    sdofs, sw, soff, kn, cn, kt, ct, max_pen = slaves
    mu_s, mu_k, side, mode = law
    emd = surface.emd
    X = surface.geometry.X
    anchor_e, anchor_L, prev_state, warm_e, warm_L = history
    states, F_out, n_out, gap_out, elem_out, L_out, x_out, status_out = out
    P, B = sw.shape
    W = 3 * B + 27
    law_point = PointLaw(np.zeros(3), np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), np.zeros(3), np.zeros(3))
    n, F, A, Bv, rel, vrel, xs = law_point
    vs = np.zeros(3)
    pt = surface_point()
    anc = surface_point()
    L, Nb, S = pt.L, pt.N, pt.S
    Na, Sa = anc.N, anc.S
    cand = np.empty(surface.em.shape[0], dtype=np.int64)
    tw = TangentWork(
        np.zeros((3, W)), np.zeros((3, W)), np.zeros((2, W)), np.zeros((3, W)), np.zeros((3, W)), np.zeros((3, W)), np.zeros((3, W)),
        np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(W), np.zeros((2, 3)),
    )
    for p in range(P):
        slave_point(q, v, sdofs, sw, p, xs, vs)
        for c in range(3):
            x_out[p, c] = xs[c]
            F_out[p, c] = 0.0
        if want_tangent:
            for a in range(W):
                for b in range(W):
                    K[p, a, b] = 0.0
                    D[p, a, b] = 0.0
        states[p] = FREE
        gap_out[p] = np.inf
        st, e = locate(xs, warm_e[p], warm_L[p], mode, surface, grid, cand, pt)
        status_out[p] = st
        elem_out[p] = e if (st == INSIDE or st == EDGE) else -1
        if st != INSIDE and st != EDGE:
            continue
        for i in range(3):
            L_out[p, i] = L[i]
        # Unit normal on the configured side.
        n0 = S[1, 1] * S[2, 2] - S[1, 2] * S[2, 1]
        n1 = S[1, 2] * S[2, 0] - S[1, 0] * S[2, 2]
        n2 = S[1, 0] * S[2, 1] - S[1, 1] * S[2, 0]
        nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if not nn > 0.0:
            status_out[p] = NOT_CONVERGED
            elem_out[p] = -1
            continue
        n[0] = side * n0 / nn
        n[1] = side * n1 / nn
        n[2] = side * n2 / nn
        gap = -soff[p]
        rate = 0.0
        vm = np.zeros(3)
        for c in range(3):
            s = 0.0
            for a in range(9):
                s += Nb[0, a] * emd[e, a, c]
            vm[c] = s
        for c in range(3):
            gap += n[c] * (xs[c] - S[0, c])
            rate += n[c] * (vs[c] - vm[c])
            vrel[c] = vs[c] - vm[c]
            n_out[p, c] = n[c]
        gap_out[p] = gap
        if gap < -max_pen[p]:
            continue  # passed through the master: not a contact
        # Anchor: the stored material point, evaluated in the contact element (see module doc).
        ae = anchor_e[p]
        if ae >= 0:
            axx = anchor_L[p, 0] * X[ae, 0, 0] + anchor_L[p, 1] * X[ae, 1, 0] + anchor_L[p, 2] * X[ae, 2, 0]
            ayy = anchor_L[p, 0] * X[ae, 0, 1] + anchor_L[p, 1] * X[ae, 1, 1] + anchor_L[p, 2] * X[ae, 2, 1]
            surface_at(surface, e, axx, ayy, anc)
        else:
            for k in range(6):
                for a in range(9):
                    Na[k, a] = Nb[k, a]
            for c in range(3):
                Sa[0, c] = S[0, c]
        for c in range(3):
            rel[c] = S[0, c] - Sa[0, c]  # slip on the surface: the foot point minus the anchor
        s_ = point_law(n, gap, rate, rel, vrel, kn[p], cn[p], kt[p], ct[p], mu_s, mu_k, prev_state[p], F, A, Bv)
        states[p] = s_
        for c in range(3):
            F_out[p, c] = F[c]
        if s_ == FREE:
            continue
        for j in range(B):
            w = sw[p, j]
            for c in range(3):
                f[sdofs[p, 3 * j + c]] += w * F[c]
        for a in range(9):
            for c in range(3):
                f[mdofs[e, 3 * a + c]] -= Nb[0, a] * F[c]
        if want_tangent:
            _point_tangent(p, st == INSIDE, s_ == STICK, e, slaves, mu_k, side, nn, law_point, pt, anc, surface, tw, K, D)


@njit(cache=True)
def _point_tangent(p, inside, stick, e, slaves, mu_k, side, nn, law_point, pt, anc, surface, tw, K, D):
    """Point p's rows of K and D (contact_kernel): exact derivatives of the force on the slave
    point and of the reaction with respect to the slave point's and the contact element's
    coordinates (package docstring). inside: the projection is INSIDE (else EDGE: the contact
    point's motion is left out); stick: the return map's branch."""
    sdofs, sw, soff, kn, cn, kt, ct, max_pen = slaves
    n, F, A, Bv, rel, vrel, xs = law_point
    J, JV, dxi, dxr, drx, dry, dn, Tn, Mn, dg, rdot = tw
    S, Nb = pt.S, pt.N
    Na = anc.N
    emd = surface.emd
    B = sw.shape[1]
    W = 3 * B + 27
    # Split dF/dx into the gap part G = (A n) n^T and the tangential part T = A - G.
    An = np.zeros(3)
    for i in range(3):
        for c in range(3):
            An[i] += A[i, c] * n[c]
    # d xi / d u from the projection's optimality R = [r_x.d, r_y.d] = 0 (INSIDE only).
    for al in range(2):
        for u in range(W):
            dxi[al, u] = 0.0
    if inside:
        d = np.zeros(3)
        for c in range(3):
            d[c] = S[0, c] - xs[c]
        h00 = h01 = h11 = 0.0
        for c in range(3):
            h00 += S[1, c] * S[1, c] + S[3, c] * d[c]
            h01 += S[1, c] * S[2, c] + S[5, c] * d[c]
            h11 += S[2, c] * S[2, c] + S[4, c] * d[c]
        det = h00 * h11 - h01 * h01
        if det > 0.0 and h00 > 0.0:
            i00, i01, i11 = h11 / det, -h01 / det, h00 / det
            R = np.zeros((2, W))
            for al in range(2):
                for j in range(B):
                    for c in range(3):
                        R[al, 3 * j + c] = -sw[p, j] * S[1 + al, c]
                for a in range(9):
                    for c in range(3):
                        R[al, 3 * B + 3 * a + c] = Nb[1 + al, a] * d[c] + Nb[0, a] * S[1 + al, c]
            for u in range(W):
                dxi[0, u] = -(i00 * R[0, u] + i01 * R[1, u])
                dxi[1, u] = -(i01 * R[0, u] + i11 * R[1, u])
    for al in range(2):
        for c in range(3):
            s = 0.0
            for a in range(9):
                s += Nb[1 + al, a] * emd[e, a, c]
            rdot[al, c] = s
    # Velocity-of-the-contact-point term: dF = -Bv (rdot_al dxi_al).
    Brd = np.zeros((2, 3))
    for al in range(2):
        for i in range(3):
            s = 0.0
            for c in range(3):
                s += Bv[i, c] * rdot[al, c]
            Brd[al, i] = s
    # Rotation of the normal: dF = Mn dn with dn = side P (dr_x x r_y + r_x x dr_y) / |r_x x r_y|
    # and dr_al = sum_a N_a,al de_a + r_al,be dxi_be.
    fn = F[0] * n[0] + F[1] * n[1] + F[2] * n[2]
    xn = rel[0] * n[0] + rel[1] * n[1] + rel[2] * n[2]
    vn = vrel[0] * n[0] + vrel[1] * n[1] + vrel[2] * n[2]
    for i in range(3):
        for c in range(3):
            Tn[i, c] = kt[p] * (xn * (1.0 if i == c else 0.0) + n[i] * rel[c]) + ct[p] * (vn * (1.0 if i == c else 0.0) + n[i] * vrel[c])
    for i in range(3):
        for c in range(3):
            Mn[i, c] = fn * (1.0 if i == c else 0.0) - cn[p] * n[i] * vrel[c]
    if stick:
        for i in range(3):
            for c in range(3):
                Mn[i, c] += Tn[i, c]
    else:
        ttr = np.zeros(3)
        for i in range(3):
            ttr[i] = -kt[p] * (rel[i] - xn * n[i]) - ct[p] * (vrel[i] - vn * n[i])
        tnorm = np.sqrt(ttr[0] ** 2 + ttr[1] ** 2 + ttr[2] ** 2)
        for i in range(3):
            th_i = ttr[i] / tnorm
            for c in range(3):
                s = 0.0
                for k in range(3):
                    s += ((1.0 if i == k else 0.0) - th_i * ttr[k] / tnorm) * Tn[k, c]
                Mn[i, c] += mu_k * (fn * s / tnorm - cn[p] * th_i * vrel[c])
    for u in range(W):
        for c in range(3):
            drx[c, u] = S[3, c] * dxi[0, u] + S[5, c] * dxi[1, u]
            dry[c, u] = S[5, c] * dxi[0, u] + S[4, c] * dxi[1, u]
    for a in range(9):
        for c in range(3):
            drx[c, 3 * B + 3 * a + c] += Nb[1, a]
            dry[c, 3 * B + 3 * a + c] += Nb[2, a]
    rx0, rx1, rx2 = S[1, 0], S[1, 1], S[1, 2]
    ry0, ry1, ry2 = S[2, 0], S[2, 1], S[2, 2]
    for u in range(W):
        # dn~ = dr_x x r_y + r_x x dr_y
        w0 = (drx[1, u] * ry2 - drx[2, u] * ry1) + (rx1 * dry[2, u] - rx2 * dry[1, u])
        w1 = (drx[2, u] * ry0 - drx[0, u] * ry2) + (rx2 * dry[0, u] - rx0 * dry[2, u])
        w2 = (drx[0, u] * ry1 - drx[1, u] * ry0) + (rx0 * dry[1, u] - rx1 * dry[0, u])
        wn = w0 * n[0] + w1 * n[1] + w2 * n[2]
        scale = side / nn
        dn[0, u] = scale * (w0 - wn * n[0])
        dn[1, u] = scale * (w1 - wn * n[1])
        dn[2, u] = scale * (w2 - wn * n[2])
    # dg/du and d(x_rel)/du, x_rel = r(xi*) - S(xi_a) e: the foot point moves with xi*.
    for u in range(W):
        for c in range(3):
            dxr[c, u] = S[1, c] * dxi[0, u] + S[2, c] * dxi[1, u]
    for j in range(B):
        for c in range(3):
            dg[3 * j + c] = sw[p, j] * n[c]
    for a in range(9):
        for c in range(3):
            dg[3 * B + 3 * a + c] = -Nb[0, a] * n[c]
            dxr[c, 3 * B + 3 * a + c] += Nb[0, a] - Na[0, a]
    for i in range(3):
        for u in range(W):
            s = An[i] * dg[u] - Brd[0, i] * dxi[0, u] - Brd[1, i] * dxi[1, u]
            for c in range(3):
                s += Mn[i, c] * dn[c, u]
            for c in range(3):
                s += (A[i, c] - An[i] * n[c]) * dxr[c, u]
            J[i, u] = s
        for j in range(B):
            w = sw[p, j]
            for c in range(3):
                JV[i, 3 * j + c] = w * Bv[i, c]
        for a in range(9):
            for c in range(3):
                JV[i, 3 * B + 3 * a + c] = -Nb[0, a] * Bv[i, c]
    for i in range(B):
        w = sw[p, i]
        for c in range(3):
            row = 3 * i + c
            for u in range(W):
                K[p, row, u] = -w * J[c, u]
                D[p, row, u] = -w * JV[c, u]
    for b in range(9):
        for c in range(3):
            row = 3 * B + 3 * b + c
            nb0 = Nb[0, b]
            gx = Nb[1, b] * F[c]
            gy = Nb[2, b] * F[c]
            for u in range(W):
                K[p, row, u] = nb0 * J[c, u] + gx * dxi[0, u] + gy * dxi[1, u]
                D[p, row, u] = nb0 * JV[c, u]



@njit(cache=True)
def scatter_local(K, D, elem, pair_ptr, pair_elem, B3, Ks, Ds, Kp, Dp):
    """Local point blocks into the pattern's blocks: the pair block (p, elem[p]) if it exists,
    else the slave block only (cross terms dropped); returns the number of such misses."""
    P = K.shape[0]
    misses = 0
    for p in range(P):
        e = elem[p]
        if e < 0:
            continue
        hit = -1
        for k in range(pair_ptr[p], pair_ptr[p + 1]):
            if pair_elem[k] == e:
                hit = k
                break
        if hit >= 0:
            for a in range(K.shape[1]):
                for b in range(K.shape[2]):
                    Kp[hit, a, b] = K[p, a, b]
                    Dp[hit, a, b] = D[p, a, b]
        else:
            nonzero = False
            for a in range(B3):
                for b in range(B3):
                    Ks[p, a, b] = K[p, a, b]
                    Ds[p, a, b] = D[p, a, b]
                    nonzero = nonzero or K[p, a, b] != 0.0
            if nonzero and pair_ptr[P] > 0:
                misses += 1
    return misses


@njit(cache=True)
def slip_anchors(F_all, n_all, states, kt, elem, Lc, surface, out_e, out_L):
    """Anchors of slipping points after a converged step: the return-map position
    r(xi*) + f_T / k_T projected on the master (a MasterSurface; walking from the contact
    point), so that k_T |P (r(xi*) - x_anchor)| = mu_k f_N."""
    X = surface.geometry.X
    pt = surface_point()
    L, S = pt.L, pt.S
    target = np.zeros(3)
    for p in range(states.shape[0]):
        if states[p] != SLIP:
            continue
        e = elem[p]
        fn = 0.0
        for c in range(3):
            fn += F_all[p, c] * n_all[p, c]
        x0 = Lc[p, 0] * X[e, 0, 0] + Lc[p, 1] * X[e, 1, 0] + Lc[p, 2] * X[e, 2, 0]
        y0 = Lc[p, 0] * X[e, 0, 1] + Lc[p, 1] * X[e, 1, 1] + Lc[p, 2] * X[e, 2, 1]
        surface_at(surface, e, x0, y0, pt)  # the foot point r(xi*)
        for c in range(3):
            target[c] = S[0, c] + (F_all[p, c] - fn * n_all[p, c]) / kt[p]
        st, e2 = project(target, e, x0, y0, True, surface, pt)
        if st == INSIDE or st == EDGE:
            out_e[p] = e2
            for i in range(3):
                out_L[p, i] = L[i]
        else:  # off the master's edge: keep the contact point
            out_e[p] = e
            for i in range(3):
                out_L[p, i] = Lc[p, i]

