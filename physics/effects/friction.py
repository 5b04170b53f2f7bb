"""The point contact law shared by ground and plate-plate contact (docs/formulation.md,
eqs. (7.1)-(7.5)).

Penalty normal force with optional damping, never pulling; Coulomb friction by return mapping
with static and kinetic coefficients and the consistent (non-symmetric) tangent. Everything is per
slave point, in world coordinates, on plain arrays; the callers map points to coordinates.

For one point with unit master normal n, gap g (< 0 penetrates), gap rate g_dot, position x and
stick anchor a (both in the master's frame, so a moving master carries the anchor):
    f_N = <k_N (-g) - c_N g_dot>                 (0 when g >= 0 or when the damping would pull)
    t_tr = -k_T P (x - a) - c_T P (x_dot - u),  P = I - n n^T   (u: the master's velocity)
    stick if |t_tr| <= mu f_N  (mu = mu_k if the point slipped in the last converged step, else mu_s)
    slip otherwise: f_T = mu_k f_N t_tr / |t_tr|
and the returned Jacobians are dF/dx and dF/dx_dot of F = f_N n + f_T (the caller negates them for
the tangent blocks). The tangential damper c_T (optional) damps the stick spring's oscillation: with
it a stopped body settles instead of ringing against the friction limit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

FREE, STICK, SLIP = 0, 1, 2
STATE_NAMES = ("free", "stick", "slip")


@njit(cache=True)
def point_law(n, gap, gap_rate, x_rel, v_rel, k_n, c_n, k_t, c_t, mu_s, mu_k, previous_state, force, dF_dx, dF_dv):
    """Force on one slave point and its Jacobians; returns the point's state (FREE/STICK/SLIP).

    Args:
        n: (3,) unit master normal; gap [m]; gap_rate [m/s].
        x_rel: (3,) slave position minus stick anchor [m] (any normal part is projected out).
        v_rel: (3,) slave velocity minus the master's velocity [m/s].
        k_n, k_t: normal and tangential penalty [N/m] (per point: per-area value times area).
        c_n, c_t: normal and tangential damping [N s/m]; mu_s, mu_k: friction coefficients.
        previous_state: state in the last converged step (SLIP selects mu_k as the threshold).
        force, dF_dx, dF_dv: (3,), (3, 3), (3, 3) outputs, overwritten.
    """
    for i in range(3):
        force[i] = 0.0
        for j in range(3):
            dF_dx[i, j] = 0.0
            dF_dv[i, j] = 0.0
    if gap >= 0.0:
        return FREE
    f_n = -k_n * gap - c_n * gap_rate
    if f_n <= 0.0:
        return FREE
    # Normal part: dF/dx = n (d f_N/dx) = -k_N n n^T, dF/dv = -c_N n n^T.
    for i in range(3):
        force[i] = f_n * n[i]
        for j in range(3):
            dF_dx[i, j] = -k_n * n[i] * n[j]
            dF_dv[i, j] = -c_n * n[i] * n[j]
    xn = x_rel[0] * n[0] + x_rel[1] * n[1] + x_rel[2] * n[2]
    vn = v_rel[0] * n[0] + v_rel[1] * n[1] + v_rel[2] * n[2]
    t0 = -k_t * (x_rel[0] - xn * n[0]) - c_t * (v_rel[0] - vn * n[0])
    t1 = -k_t * (x_rel[1] - xn * n[1]) - c_t * (v_rel[1] - vn * n[1])
    t2 = -k_t * (x_rel[2] - xn * n[2]) - c_t * (v_rel[2] - vn * n[2])
    t_norm = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    threshold = (mu_k if previous_state == SLIP else mu_s) * f_n
    if t_norm <= threshold:
        force[0] += t0
        force[1] += t1
        force[2] += t2
        for i in range(3):
            for j in range(3):
                proj = (1.0 if i == j else 0.0) - n[i] * n[j]
                dF_dx[i, j] -= k_t * proj
                dF_dv[i, j] -= c_t * proj
        return STICK
    that = np.empty(3)
    that[0] = t0 / t_norm
    that[1] = t1 / t_norm
    that[2] = t2 / t_norm
    f_t = mu_k * f_n
    ratio = f_t / t_norm
    for i in range(3):
        force[i] += f_t * that[i]
        for j in range(3):
            proj = (1.0 if i == j else 0.0) - n[i] * n[j] - that[i] * that[j]
            dF_dx[i, j] += -ratio * k_t * proj - mu_k * k_n * that[i] * n[j]
            dF_dv[i, j] += -ratio * c_t * proj - mu_k * c_n * that[i] * n[j]
    return SLIP


@njit(cache=True)
def slip_anchor(x, friction, k_t, anchor_out):
    """The anchor after a converged slip: behind x along the friction force, at the distance where
    the tangential spring alone carries it, k_T |x - a| = |f_T| [m]."""
    for c in range(3):
        anchor_out[c] = x[c] + friction[c] / k_t
