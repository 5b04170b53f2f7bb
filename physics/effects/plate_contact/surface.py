"""The master plate's surface at one material point, for plate-plate contact.

Specht's nine shape functions and their first and second derivatives at area coordinates (a numba
port of ancf_triangle.shape_values for one point), and from them r, r_x, r_y, r_xx, r_yy, r_xy of
the master's ANCF surface r(x, y) = S(x, y) e in its material frame (x, y).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from physics.elements.ancf_triangle import _combination_matrix, _geometry


class MasterGeometry(NamedTuple):
    """The master's element geometry in its material frame (fixed).

    Attributes:
        Cm: (E, 9, 9) shape-function combination matrices.
        gp: (E, 4, 3) rows mu (edge parameters), L0, dL/dx, dL/dy of the area coordinates.
        X: (E, 3, 2) vertex material coordinates [m].
        neighbours: (E, 3) element across the edge opposite each vertex (-1: boundary).
        size: (E,) longest edge [m].
        centroid: (E, 2) [m].
    """

    Cm: np.ndarray
    gp: np.ndarray
    X: np.ndarray
    neighbours: np.ndarray
    size: np.ndarray
    centroid: np.ndarray


def master_geometry(plate) -> MasterGeometry:
    """The MasterGeometry of a plate."""
    mesh = plate.mesh
    verts = mesh.nodes[mesh.triangles]  # (E, 3, 2)
    b, c, two_area, mu = _geometry(verts)
    x, y = verts[..., 0], verts[..., 1]
    j, k = [1, 2, 0], [2, 0, 1]
    l0 = (x[:, j] * y[:, k] - x[:, k] * y[:, j]) / two_area[:, None]
    return MasterGeometry(
        np.ascontiguousarray(_combination_matrix(b, c)),
        np.ascontiguousarray(np.stack([mu, l0, b / two_area[:, None], c / two_area[:, None]], axis=1)),
        np.ascontiguousarray(verts),
        mesh.element_neighbours(),
        np.sqrt(b**2 + c**2).max(axis=1),
        verts.mean(axis=1),
    )


class MasterSurface(NamedTuple):
    """The master at one evaluation: em, emd (E, 9, 3) element coordinate values and velocities,
    and its geometry."""

    em: np.ndarray
    emd: np.ndarray
    geometry: MasterGeometry


class SurfacePoint(NamedTuple):
    """Surface data at one material point (outputs of surface_at) and its work arrays.

    Attributes:
        L: (3,) area coordinates; N: (6, 9) N, N_x, N_y, N_xx, N_yy, N_xy; S: (6, 3) r, r_x, r_y,
        r_xx, r_yy, r_xy; xy: (2,) the material point (projection output); g (9,), dg (9, 3),
        ddg (9, 3, 3): work of _shape_at.
    """

    L: np.ndarray
    N: np.ndarray
    S: np.ndarray
    xy: np.ndarray
    g: np.ndarray
    dg: np.ndarray
    ddg: np.ndarray


@njit(cache=True)
def surface_point():
    """A new SurfacePoint (zeros)."""
    return SurfacePoint(np.zeros(3), np.zeros((6, 9)), np.zeros((6, 3)), np.zeros(2), np.zeros(9), np.zeros((9, 3)), np.zeros((9, 3, 3)))


@njit(cache=True)
def _shape_at(Cm, mu, Lx, Ly, L, N, Nx, Ny, Nxx, Nyy, Nxy, g, dg, ddg):
    """The 9 shape functions of one element and their x, y derivatives at area coordinates L.

    Cm (9, 9) combination matrix, mu (3,) edge parameters, Lx, Ly (3,) dL/dx, dL/dy; outputs
    N..Nxy (9,); g (9,), dg (9, 3), ddg (9, 3, 3) are work arrays.
    """
    for m in range(9):
        g[m] = 0.0
        for n in range(3):
            dg[m, n] = 0.0
            for o in range(3):
                ddg[m, n, o] = 0.0
    for i in range(3):
        j = (i + 1) % 3
        g[i] = L[i]
        dg[i, i] = 1.0
        g[3 + i] = L[i] * L[j]
        dg[3 + i, i] = L[j]
        dg[3 + i, j] = L[i]
        ddg[3 + i, i, j] = 1.0
        ddg[3 + i, j, i] = 1.0
    p3 = L[0] * L[1] * L[2]
    dp0, dp1, dp2 = L[1] * L[2], L[0] * L[2], L[0] * L[1]
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        m_ = mu[k]
        c = np.zeros(3)
        c[i] = 3.0 * (1.0 - m_)
        c[j] = -(1.0 + 3.0 * m_)
        c[k] = 1.0 + 3.0 * m_
        B = c[0] * L[0] + c[1] * L[1] + c[2] * L[2]
        a = 6 + i
        g[a] = L[i] * L[i] * L[j] + 0.5 * p3 * B
        dp = (dp0, dp1, dp2)
        for n in range(3):
            dg[a, n] = 0.5 * (B * dp[n] + p3 * c[n])
        dg[a, i] += 2.0 * L[i] * L[j]
        dg[a, j] += L[i] * L[i]
        for n in range(3):
            for o in range(3):
                ddp = 0.0
                if n != o:
                    ddp = L[3 - n - o]
                ddg[a, n, o] = 0.5 * (B * ddp + dp[n] * c[o] + c[n] * dp[o])
        ddg[a, i, i] += 2.0 * L[j]
        ddg[a, i, j] += 2.0 * L[i]
        ddg[a, j, i] += 2.0 * L[i]
    for a in range(9):
        s0 = 0.0
        sx = 0.0
        sy = 0.0
        sxx = 0.0
        syy = 0.0
        sxy = 0.0
        for m in range(9):
            cam = Cm[a, m]
            if cam == 0.0:
                continue
            s0 += cam * g[m]
            gx = 0.0
            gy = 0.0
            gxx = 0.0
            gyy = 0.0
            gxy = 0.0
            for n in range(3):
                gx += dg[m, n] * Lx[n]
                gy += dg[m, n] * Ly[n]
                for o in range(3):
                    d2 = ddg[m, n, o]
                    gxx += d2 * Lx[n] * Lx[o]
                    gyy += d2 * Ly[n] * Ly[o]
                    gxy += d2 * Lx[n] * Ly[o]
            sx += cam * gx
            sy += cam * gy
            sxx += cam * gxx
            syy += cam * gyy
            sxy += cam * gxy
        N[a] = s0
        Nx[a] = sx
        Ny[a] = sy
        Nxx[a] = sxx
        Nyy[a] = syy
        Nxy[a] = sxy



@njit(cache=True)
def _area_coordinates(gp, e, x, y, L):
    """Area coordinates of material point (x, y) in element e (may be negative: outside)."""
    for i in range(3):
        L[i] = gp[e, 1, i] + gp[e, 2, i] * x + gp[e, 3, i] * y



@njit(cache=True)
def surface_at(surface, e, x, y, p):
    """Surface data of element e at material point (x, y) into p (a SurfacePoint): p.L, p.N, p.S."""
    em, gp = surface.em, surface.geometry.gp
    L, Nb, S = p.L, p.N, p.S
    _area_coordinates(gp, e, x, y, L)
    _shape_at(surface.geometry.Cm[e], gp[e, 0], gp[e, 2], gp[e, 3], L, Nb[0], Nb[1], Nb[2], Nb[3], Nb[4], Nb[5], p.g, p.dg, p.ddg)
    for k in range(6):
        for c in range(3):
            s = 0.0
            for a in range(9):
                s += Nb[k, a] * em[e, a, c]
            S[k, c] = s
