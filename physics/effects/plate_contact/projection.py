"""Closest-point projection on the master plate's surface, for plate-plate contact.

Newton on phi(xi) = 1/2 |r(xi) - x_s|^2 over the material point xi (full Hessian, Gauss-Newton
when it is not positive definite), walking to the neighbour element across the edge the iterate
leaves by (all elements share the material frame, so xi is kept); leaving across a boundary edge
clamps to it, and a point whose projection stays outside the master is OUTSIDE; a point whose
iterate bounces across one edge (a kink of the non-conforming surface) is projected on that edge
(EDGE). `locate` picks the starting elements: the last converged projection, then the grid's
candidates by distance (or every element, brute force, for tests).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from physics.effects.plate_contact.search_grid import candidates
from physics.effects.plate_contact.surface import _area_coordinates, surface_at

# Projection outcomes.
INSIDE, OUTSIDE, EDGE, NOT_CONVERGED = 0, 1, 2, 3
MAX_PROJECTION_ITERATIONS = 60
MAX_HANDOVERS = 200
# Area-coordinate tolerance of "inside an element" (relative, dimensionless).
INSIDE_TOL = 1e-10


@njit(cache=True)
def _clamp_to_triangle(X, e, L, xy):
    """Material point of element e nearest-ish to area coordinates L: negatives clipped to 0 and
    renormalised (enough to keep an iterate on a boundary edge)."""
    total = 0.0
    for i in range(3):
        if L[i] < 0.0:
            L[i] = 0.0
        total += L[i]
    x = 0.0
    y = 0.0
    for i in range(3):
        L[i] /= total
        x += L[i] * X[e, i, 0]
        y += L[i] * X[e, i, 1]
    xy[0] = x
    xy[1] = y



@njit(cache=True)
def _edge_minimum(xs, e, i, surface, p):
    """Closest point to xs on the edge of element e opposite vertex i (1D Newton in the edge
    parameter, clamped to the edge); leaves the material point in p.xy and the surface data in p."""
    X = surface.geometry.X
    S, xy = p.S, p.xy
    j, k = (i + 1) % 3, (i + 2) % 3
    ax, ay = X[e, j, 0], X[e, j, 1]
    dx, dy = X[e, k, 0] - ax, X[e, k, 1] - ay
    t = 0.5
    for _ in range(MAX_PROJECTION_ITERATIONS):
        surface_at(surface, e, ax + t * dx, ay + t * dy, p)
        G = 0.0
        Hs = 0.0
        for c in range(3):
            rt = S[1, c] * dx + S[2, c] * dy
            rtt = S[3, c] * dx * dx + 2.0 * S[5, c] * dx * dy + S[4, c] * dy * dy
            d = S[0, c] - xs[c]
            G += rt * d
            Hs += rt * rt + rtt * d
        if not Hs > 0.0:
            Hs = 0.0
            for c in range(3):
                rt = S[1, c] * dx + S[2, c] * dy
                Hs += rt * rt
        step = -G / Hs
        t_new = min(1.0, max(0.0, t + step))
        done = abs(t_new - t) <= 1e-13
        t = t_new
        if done:
            break
    xy[0] = ax + t * dx
    xy[1] = ay + t * dy
    surface_at(surface, e, xy[0], xy[1], p)



@njit(cache=True)
def project(xs, e, x, y, walk, surface, p):
    """Closest point of the master surface to xs, starting in element e at material point (x, y).

    walk: hand over to neighbours across interior edges (else an element is searched alone).
    Returns (status, element); the material point is left in p.xy, and p holds the surface data
    there (valid for INSIDE and EDGE).
    """
    geometry = surface.geometry
    X, nbr, size, gp = geometry.X, geometry.neighbours, geometry.size, geometry.gp
    L, S, xy = p.L, p.S, p.xy
    tol = 1e-12 * size[e]
    prev = -1
    bounces = 0
    handovers = 0
    stuck = 0
    for _ in range(MAX_PROJECTION_ITERATIONS):
        surface_at(surface, e, x, y, p)
        d0 = S[0, 0] - xs[0]
        d1 = S[0, 1] - xs[1]
        d2 = S[0, 2] - xs[2]
        G0 = S[1, 0] * d0 + S[1, 1] * d1 + S[1, 2] * d2
        G1 = S[2, 0] * d0 + S[2, 1] * d1 + S[2, 2] * d2
        a00 = S[1, 0] * S[1, 0] + S[1, 1] * S[1, 1] + S[1, 2] * S[1, 2]
        a01 = S[1, 0] * S[2, 0] + S[1, 1] * S[2, 1] + S[1, 2] * S[2, 2]
        a11 = S[2, 0] * S[2, 0] + S[2, 1] * S[2, 1] + S[2, 2] * S[2, 2]
        h00 = a00 + S[3, 0] * d0 + S[3, 1] * d1 + S[3, 2] * d2
        h01 = a01 + S[5, 0] * d0 + S[5, 1] * d1 + S[5, 2] * d2
        h11 = a11 + S[4, 0] * d0 + S[4, 1] * d1 + S[4, 2] * d2
        det = h00 * h11 - h01 * h01
        if not (h00 > 0.0 and det > 1e-10 * a00 * a11):
            h00, h01, h11 = a00, a01, a11  # Gauss-Newton (the metric is positive definite)
            det = h00 * h11 - h01 * h01
            if not det > 0.0:
                return NOT_CONVERGED, e
        dx = -(h11 * G0 - h01 * G1) / det
        dy = -(h00 * G1 - h01 * G0) / det
        step = np.sqrt(dx * dx + dy * dy)
        if step > size[e]:
            dx *= size[e] / step
            dy *= size[e] / step
            step = size[e]
        xn = x + dx
        yn = y + dy
        _area_coordinates(gp, e, xn, yn, L)
        imin = 0
        for i in range(1, 3):
            if L[i] < L[imin]:
                imin = i
        if L[imin] < -INSIDE_TOL:
            nb = nbr[e, imin]
            if walk and nb >= 0:
                if nb == prev:
                    bounces += 1
                if bounces > 3:
                    # The iterate bounces across one edge: the closest point lies on the edge.
                    _edge_minimum(xs, e, imin, surface, p)
                    return EDGE, e
                prev = e
                e = nb
                x = xn
                y = yn
                handovers += 1
                if handovers > MAX_HANDOVERS:
                    return NOT_CONVERGED, e
                continue
            # A boundary edge (or a lone element): clamp; stuck there means outside.
            _clamp_to_triangle(X, e, L, xy)
            moved = np.sqrt((xy[0] - x) ** 2 + (xy[1] - y) ** 2)
            x = xy[0]
            y = xy[1]
            if moved <= 1e3 * tol:
                stuck += 1
                if stuck >= 2:
                    return OUTSIDE, e
            else:
                stuck = 0
            continue
        stuck = 0
        x = xn
        y = yn
        if step <= tol:
            surface_at(surface, e, x, y, p)
            xy[0] = x
            xy[1] = y
            return INSIDE, e
    return NOT_CONVERGED, e



@njit(cache=True)
def locate(xs, warm_e, warm_L, mode, surface, grid, cand, p):
    """Closest point of xs on the master: (status, element), the surface data left in p.

    mode 0: grid candidates, warm start at the last converged projection, walking projection;
    mode 1: brute force, every element projected alone, the nearest inside projection kept.
    """
    E = surface.em.shape[0]
    X, centroid = surface.geometry.X, surface.geometry.centroid
    boxes = grid.boxes
    S, xy = p.S, p.xy
    if mode == 1:
        best = np.inf
        best_e = -1
        best_status = OUTSIDE
        bx = 0.0
        by = 0.0
        for e in range(E):
            st, _ = project(xs, e, centroid[e, 0], centroid[e, 1], False, surface, p)
            if st == INSIDE or st == EDGE:
                dist = np.sqrt((S[0, 0] - xs[0]) ** 2 + (S[0, 1] - xs[1]) ** 2 + (S[0, 2] - xs[2]) ** 2)
                if dist < best:
                    best, best_e, best_status, bx, by = dist, e, st, xy[0], xy[1]
        if best_e < 0:
            return OUTSIDE, -1
        xy[0] = bx
        xy[1] = by
        surface_at(surface, best_e, bx, by, p)
        return best_status, best_e
    n = candidates(xs, grid, cand)
    if n == 0:
        return OUTSIDE, -1
    failed = False
    # First try: the warm start, else the candidate with the nearest centroid sample.
    if warm_e >= 0:
        x0 = warm_L[0] * X[warm_e, 0, 0] + warm_L[1] * X[warm_e, 1, 0] + warm_L[2] * X[warm_e, 2, 0]
        y0 = warm_L[0] * X[warm_e, 0, 1] + warm_L[1] * X[warm_e, 1, 1] + warm_L[2] * X[warm_e, 2, 1]
        st, e = project(xs, warm_e, x0, y0, True, surface, p)
        if st == INSIDE or st == EDGE:
            return st, e
        failed = failed or st == NOT_CONVERGED
    # Order the candidates by the distance of their centroid sample (insertion sort, n is small).
    dist = np.empty(n)
    for k in range(n):
        e = cand[k]
        s = 0.0
        # The box centre stands in for the element's position: cheap and enough for ordering.
        for c in range(3):
            mid = 0.5 * (boxes[e, c] + boxes[e, 3 + c])
            s += (mid - xs[c]) ** 2
        dist[k] = s
    for k in range(1, n):
        dk = dist[k]
        ek = cand[k]
        j = k - 1
        while j >= 0 and dist[j] > dk:
            dist[j + 1] = dist[j]
            cand[j + 1] = cand[j]
            j -= 1
        dist[j + 1] = dk
        cand[j + 1] = ek
    for k in range(n):
        e0 = cand[k]
        if e0 == warm_e:
            continue
        st, e = project(xs, e0, centroid[e0, 0], centroid[e0, 1], True, surface, p)
        if st == INSIDE or st == EDGE:
            return st, e
        failed = failed or st == NOT_CONVERGED
    return (NOT_CONVERGED if failed else OUTSIDE), -1

