"""Numba kernels of Kelvin-Voigt material damping for the ANCF thin-plate triangle.

Viscous resultants proportional to the strain rates: sigma_v = tau D eps_dot (membrane, with the
small-strain modulus D of the law) and m_v = tau D_kap kappa_dot (bending), tau the retardation
time [s]. With eps_dot = B v (B the strain gradients at the current configuration, as in the
elastic kernels) the generalised force is f = Int B^T sigma_v dA and its velocity tangent
C = tau Int B^T D6 B dA (D6 = diag(D, D_kap)). Rigid motion has zero strain rate, so rigid
rotations are not damped (unlike stiffness-proportional damping with a fixed reference K).
The configuration derivative of f is left out of the iteration matrix (an inexact Newton term
that vanishes with the strain rate).

Both products with B reuse the elastic kernels (physics/elements/kernels.py): the point
kinematics and the curvature projections p_c are theirs (`_point_kinematics`,
`_curvature_projection`), the force is the elastic force expression with the viscous resultants
in place of the elastic ones (`_point_force`), and the tangent is the elastic tangent's material
part with the viscous moduli (`plate_material_tangents`). The strain rates need only the velocity gradients
v_x, v_y, v_xx, v_yy, v_xy of the point:
    eps_dot   = [r_x.v_x, r_y.v_y, r_x.v_y + r_y.v_x]
    kappa_dot = n^.w_c + (p_c x r_x).v_y - (p_c x r_y).v_x,   w_c = (v_xx, v_yy, 2 v_xy),
                p_c = P (r_xx, r_yy, 2 r_xy)_c / m
(the rate of kappa_c = n^.r_cc: d n^/dt . r_cc written with the same p_c as the bending rows of B).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from physics.elements.kernels import _OPTIONS, _n_chunks, _point_force, _point_kinematics, _viscous_resultants


@njit(**_OPTIONS)
def _viscous_range(q, v, dofs, phi, weights, Dm, Db, fe, power, status, e_begin, e_end):
    """plate_viscous_forces on the elements e_begin <= e < e_end (serial; buffers allocated once)."""
    P = weights.shape[1]
    ex = np.empty((9, 3))
    vx = np.empty((9, 3))
    g = np.empty((5, 3))
    gv = np.empty((5, 3))
    S = np.empty(3)
    res = np.empty(6)
    rate = np.empty(6)
    f = np.empty((9, 3))
    for e in range(e_begin, e_end):
        for a in range(9):
            for d in range(3):
                i = dofs[e, 3 * a + d]
                ex[a, d] = q[i]
                vx[a, d] = v[i]
                f[a, d] = 0.0
        st = 0
        pw = 0.0
        for p in range(P):
            ph = phi[e, p]
            st, m, nh0, nh1, nh2 = _point_kinematics(ex, ph, g)
            if st != 0:
                break
            _viscous_resultants(g, vx, ph, gv, m, nh0, nh1, nh2, Dm, Db, res, rate)
            S[0] = res[0]
            S[1] = res[1]
            S[2] = res[2]
            w = weights[e, p]
            pw += w * (res[0] * rate[0] + res[1] * rate[1] + res[2] * rate[2] + res[3] * rate[3] + res[4] * rate[4] + res[5] * rate[5])
            _point_force(w, g, S, m, nh0, nh1, nh2, res[3], res[4], res[5], ph, f)
        status[e] = st
        power[e] = pw
        for a in range(9):
            for d in range(3):
                fe[e, 3 * a + d] = f[a, d]


@njit(cache=True, parallel=True)
def plate_viscous_forces(q, v, dofs, phi, weights, Dm, Db, fe, power, status):
    """Viscous forces f = Int B^T [tau D eps_dot; tau D_kap kappa_dot] dA of every element.

    Args:
        q, v: (n_global,) coordinates [m, -] and velocities [m/s, 1/s].
        dofs: (E, 27) element coordinate indices; phi: (E, P, 5, 9) shape derivatives;
        weights: (E, P) [m^2]; Dm: (3, 3) tau D [N s/m]; Db: (3, 3) tau D_kap [N m s].
    Outputs:
        fe: (E, 27) viscous force [N, N m] (it opposes the strain rates: the applied force is -fe);
        power: (E,) dissipated power f.v >= 0 [W]; status: (E,) 1 where the normal vanished.
    """
    E = dofs.shape[0]
    n = _n_chunks(E)
    if n <= 1:
        _viscous_range(q, v, dofs, phi, weights, Dm, Db, fe, power, status, 0, E)
    else:
        for c in prange(n):
            _viscous_range(q, v, dofs, phi, weights, Dm, Db, fe, power, status, (c * E) // n, ((c + 1) * E) // n)
