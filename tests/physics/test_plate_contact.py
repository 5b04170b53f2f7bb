"""Plate-plate contact: shape functions, closest-point projection on a curved master, the grid
search against brute force, the tangent against finite differences, Newton convergence on a free
master, history, typed errors, and the validation case.

References: ancf_triangle.shape_values (the numpy shape functions), an independent closest-point
solve with scipy.optimize.least_squares on shape_values, the analytic cylinder the master
interpolates, central finite differences of the forces, and the rigid-block stick-slip solution
(physics/validation/cases/plate_contact.py).
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import least_squares

import physics as ph
from physics.effects.base import EvaluationContext
from physics.effects.contact import nodal_areas, plate_nodes
from physics.effects.friction import FREE, SLIP, STICK
from physics.effects.plate_contact import PlateContact
from physics.effects.plate_contact.surface import _shape_at
from physics.elements.ancf_triangle import _combination_matrix, _geometry, shape_values
from physics.errors import NonFiniteStateError
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.validation import run_case

R = 0.3  # master cylinder radius [m]
H = 0.002  # thickness of both plates [m]


def _cylinder(nodes, radius, centre_height):
    """Plate coordinates of material points (x, y) wrapped on the cylinder about the Y axis
    through (0, 0, centre_height): arc length x, r_x the unit tangent, r_y = e_Y."""
    x, y = nodes[:, 0], nodes[:, 1]
    th = x / radius
    r = np.stack([radius * np.sin(th), y, radius * np.cos(th) + centre_height], 1)
    rx = np.stack([np.cos(th), 0 * x, -np.sin(th)], 1)
    ry = np.stack([0 * x, 1 + 0 * x, 0 * x], 1)
    return np.stack([r, rx, ry], 1).reshape(-1)


def _curved_pair(penetration=2e-4, slave_cells=(4, 3), **contact_kw):
    """A master plate bent on a cylinder of radius R (centre at z = -R) and a slave plate bent
    concentrically with its mid-surface `penetration` inside the contact distance H."""
    master = ph.Plate(ph.rectangle_mesh(0.2, 0.1, 6, 3, origin=(-0.1, -0.05)), ph.SaintVenantKirchhoff(1e7, 0.3), H, 1000.0, name="master")
    slave = ph.Plate(ph.rectangle_mesh(0.1, 0.06, *slave_cells, origin=(-0.05, -0.03)), ph.SaintVenantKirchhoff(1e7, 0.3), H, 1000.0, name="slave")
    kw = dict(normal_stiffness=1e7, mu_s=0.5, mu_k=0.3, normal_damping=10.0, tangential_damping=10.0)
    kw.update(contact_kw)
    contact = PlateContact(master, slave, **kw)
    scene = ph.Scene([master, slave], [contact])
    q = scene.reference.copy()
    mo, so = scene.offset(master), scene.offset(slave)
    q[mo : mo + master.n_coordinates] = _cylinder(master.mesh.nodes, R, -R)
    rho = R + H - penetration
    q[so : so + slave.n_coordinates] = _cylinder(slave.mesh.nodes, rho, -R)
    return scene, master, slave, contact, q


def _forces(contact, scene, q, v, extras, t=0.0):
    f = np.zeros(scene.n_coordinates)
    contact.evaluate(EvaluationContext(scene, q, v, t, 1.0, extras), f, False)
    return f


def _dense_local(contact, scene, q, v, extras):
    n = scene.n_coordinates
    K, D = np.zeros((n, n)), np.zeros((n, n))
    for dofs, Kb, Db in contact.local_tangent(EvaluationContext(scene, q, v, 0.0, 1.0, extras)):
        for p in range(dofs.shape[0]):
            K[np.ix_(dofs[p], dofs[p])] += Kb[p]
            D[np.ix_(dofs[p], dofs[p])] += Db[p]
    return K, D


def _dense_scene(contact, scene, q, v, extras):
    """The same from the blocks the scene scatters (coupling + evaluate's tangent)."""
    n = scene.n_coordinates
    K, D = np.zeros((n, n)), np.zeros((n, n))
    ctx = EvaluationContext(scene, q, v, 0.0, 1.0, extras)
    for dofs, (Kb, Db) in zip(contact.coupling(scene), contact.evaluate(ctx, np.zeros(scene.n_coordinates), True)):
        for p in range(dofs.shape[0]):
            K[np.ix_(dofs[p], dofs[p])] += Kb[p]
            if Db is not None:
                D[np.ix_(dofs[p], dofs[p])] += Db[p]
    return K, D


# ---- shape functions --------------------------------------------------------------------------
def test_point_shape_functions_match_shape_values():
    """The numba point evaluation against ancf_triangle.shape_values on a distorted triangle, at
    interior and extrapolated points; tolerance 1e-12 of each family's largest value (round-off)."""
    verts = np.array([[[0.0, 0.0], [0.1, 0.02], [0.03, 0.08]]])
    b, c, two_area, mu = _geometry(verts)
    C = _combination_matrix(b, c)
    for L in ([0.2, 0.5, 0.3], [1 / 3, 1 / 3, 1 / 3], [1.1, -0.05, -0.05], [0.0, 0.0, 1.0]):
        L = np.array(L)
        ref = shape_values(verts, L[None])
        out = [np.zeros(9) for _ in range(6)]
        _shape_at(C[0], mu[0], b[0] / two_area[0], c[0] / two_area[0], L, *out, np.zeros(9), np.zeros((9, 3)), np.zeros((9, 3, 3)))
        for name, got in zip(("N", "Nx", "Ny", "Nxx", "Nyy", "Nxy"), out):
            want = getattr(ref, name)[0, 0]
            assert np.abs(got - want).max() <= 1e-12 * max(1.0, np.abs(want).max()), (name, L)


# ---- projection -------------------------------------------------------------------------------
def _reference_projection(master, qm, x):
    """Closest point of x on the master's ANCF surface by scipy least_squares in each element
    (shape_values, no code shared with the kernel); returns (distance, material point) of the
    nearest solution that lies in its element, or None."""
    mesh = master.mesh
    e_all = qm.reshape(-1, 3, 3)[mesh.triangles].reshape(mesh.n_triangles, 9, 3)
    best = None
    for e, tri in enumerate(mesh.triangles):
        verts = mesh.nodes[tri]
        T = np.vstack([verts.T, np.ones(3)])  # (x, y, 1) = T L

        def area(xy):
            return np.linalg.solve(T, np.array([xy[0], xy[1], 1.0]))

        def res(xy):
            return shape_values(verts[None], area(xy)[None]).N[0, 0] @ e_all[e] - x

        def jac(xy):
            sv = shape_values(verts[None], area(xy)[None])
            return np.column_stack([sv.Nx[0, 0] @ e_all[e], sv.Ny[0, 0] @ e_all[e]])

        sol = least_squares(res, verts.mean(axis=0), jac=jac, xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if np.min(area(sol.x)) < -1e-9:
            continue
        d = float(np.linalg.norm(res(sol.x)))
        if best is None or d < best[0]:
            best = (d, sol.x)
    return best


def _point_cloud_scene(points, contact_kw=None, master_cells=(6, 3)):
    """A curved master and a 'slave plate' whose nodes are placed at arbitrary points (only the
    contact is evaluated, so the slave's own shape does not matter)."""
    n = len(points)
    master = ph.Plate(ph.rectangle_mesh(0.2, 0.1, *master_cells, origin=(-0.1, -0.05)), ph.SaintVenantKirchhoff(1e7, 0.3), H, 1000.0, name="master")
    slave = ph.Plate(ph.rectangle_mesh(0.1, 0.1, n - 1, 1, pattern="right"), ph.SaintVenantKirchhoff(1e7, 0.3), H, 1000.0, name="cloud")
    nodes = np.arange(n)  # the bottom row of nodes carries the points
    contact = PlateContact(master, plate_nodes(slave, nodes), **(contact_kw or {}))
    # The master is held (its bent shape given as Prescribe values would do as well; here only
    # the contact is evaluated) so the tangent pattern holds no (point, element) pairs.
    scene = ph.Scene([master, slave], [contact], [ph.Clamp(master, np.arange(master.mesh.n_nodes))])
    q = scene.reference.copy()
    mo, so = scene.offset(master), scene.offset(slave)
    q[mo : mo + master.n_coordinates] = _cylinder(master.mesh.nodes, R, -R)
    for k, p in enumerate(points):
        q[so + 9 * k : so + 9 * k + 3] = p
    # the other row far away (not slave points anyway)
    for k in range(n, slave.mesh.n_nodes):
        q[so + 9 * k : so + 9 * k + 3] = (0.0, 0.0, 10.0)
    return scene, master, contact, q


def _cloud(rng, n, spread_z=0.0015):
    """Points at angles within the master, heights -spread_z..+spread_z about the cylinder."""
    th = rng.uniform(-0.3, 0.3, n)  # the master spans x in [-0.1, 0.1]: th in [-0.333, 0.333]
    y = rng.uniform(-0.048, 0.048, n)
    rho = R + rng.uniform(-spread_z, spread_z, n)
    return np.stack([rho * np.sin(th), y, rho * np.cos(th) - R], 1)


@pytest.mark.slow
def test_projection_on_curved_master_matches_independent_solve_and_cylinder():
    """Closest points on the cylindrically bent master. References: (1) scipy least_squares on
    shape_values: distance and material point agree to 1e-10 m (both converge to round-off);
    (2) the analytic cylinder, which the cubic surface interpolates: gap within 2e-6 m (the
    interpolation error of 6 elements over 0.2 m at R = 0.3 m, measured ~1e-6 m)."""
    rng = np.random.default_rng(7)
    pts = _cloud(rng, 12)
    scene, master, contact, q = _point_cloud_scene(pts, dict(max_penetration=0.01))
    extras = scene.with_history(EvaluationContext(scene, q, None, 0.0))
    ev = contact._run(EvaluationContext(scene, q, None, 0.0, 1.0, extras), extras[contact.history_key], False, None)
    mo = scene.offset(master)
    qm = q[mo : mo + master.n_coordinates]
    offset = H  # half of each thickness
    X = master.mesh.nodes[master.mesh.triangles]
    for p, x in enumerate(pts):
        assert ev.elements[p] >= 0, p
        ref = _reference_projection(master, qm, x)
        assert ref is not None
        dist_ref, xy_ref = ref
        xy = ev.coords[p] @ X[ev.elements[p]]
        assert np.linalg.norm(xy - xy_ref) <= 1e-10, (p, xy, xy_ref)
        # the point lies above the surface (outside the cylinder): gap = +dist - offset when outside
        sign = 1.0 if np.linalg.norm(x - np.array([0.0, x[1], -R])) > R else -1.0
        assert abs(ev.gaps[p] - (sign * dist_ref - offset)) <= 1e-10, p
        radial = np.hypot(x[0], x[2] + R)
        assert abs(ev.gaps[p] - (radial - R - offset)) <= 2e-6, p
        # normal: radial unit vector of the cylinder (outward = side +1), to the surface's accuracy
        n_exact = np.array([x[0], 0.0, x[2] + R]) / radial
        assert np.linalg.norm(ev.normals[p] - n_exact) <= 1e-4, p


def test_projection_walks_across_elements_and_frees_points_off_the_master():
    """Warm starts in a far element walk to the right one (same results as a cold start, 1e-12 m);
    points beyond the master's edge or far above it have no contact element."""
    rng = np.random.default_rng(11)
    pts = np.vstack([_cloud(rng, 10), [[0.13, 0.0, -0.02], [0.0, 0.07, 0.0005], [0.0, 0.0, 0.05]]])
    scene, master, contact, q = _point_cloud_scene(pts, dict(max_penetration=0.01))
    extras = scene.with_history(EvaluationContext(scene, q, None, 0.0))
    h = extras[contact.history_key]
    cold = contact._run(EvaluationContext(scene, q, None, 0.0, 1.0, extras), h, False, None)
    far = replace(h, element=np.where(h.element >= 0, 0, -1), coords=np.tile([1 / 3, 1 / 3, 1 / 3], (len(pts), 1)))
    warm = contact._run(EvaluationContext(scene, q, None, 0.0, 1.0, extras), far, False, None)
    X = master.mesh.nodes[master.mesh.triangles]
    for p in range(10):
        assert cold.elements[p] >= 0 and warm.elements[p] >= 0
        xy_c = cold.coords[p] @ X[cold.elements[p]]
        xy_w = warm.coords[p] @ X[warm.elements[p]]
        assert np.linalg.norm(xy_c - xy_w) <= 1e-12
        assert abs(cold.gaps[p] - warm.gaps[p]) <= 1e-12
    assert np.all(cold.elements[10:] == -1) and np.all(warm.elements[10:] == -1)
    assert np.all(cold.states[10:] == FREE)
    assert np.all(np.isfinite(cold.forces))


@pytest.mark.slow
def test_grid_search_finds_the_same_contacts_as_brute_force():
    """Candidate grid + walking projection against projecting every point on every element:
    the same contact points, states and forces (1e-9 relative) on 300 points near a finer master."""
    rng = np.random.default_rng(5)
    pts = _cloud(rng, 300, spread_z=0.0025)
    scene, master, contact, q = _point_cloud_scene(pts, dict(max_penetration=0.003), master_cells=(12, 6))
    extras = scene.with_history(EvaluationContext(scene, q, None, 0.0))
    h = extras[contact.history_key]
    ctx = EvaluationContext(scene, q, None, 0.0, 1.0, extras)
    grid = contact._run(ctx, h, False, None, search="grid")
    brute = contact._run(ctx, h, False, None, search="brute")
    X = master.mesh.nodes[master.mesh.triangles]
    assert np.array_equal(grid.states, brute.states)
    assert np.array_equal(grid.elements >= 0, brute.elements >= 0)
    located = np.flatnonzero(grid.elements >= 0)
    assert located.size > 200
    for p in located:
        xy_g = grid.coords[p] @ X[grid.elements[p]]
        xy_b = brute.coords[p] @ X[brute.elements[p]]
        assert np.linalg.norm(xy_g - xy_b) <= 1e-10
    scale = np.abs(brute.forces).max()
    assert scale > 0.0
    assert np.abs(grid.forces - brute.forces).max() <= 1e-9 * scale
    assert np.sum(grid.states != FREE) > 50


# ---- tangent ------------------------------------------------------------------------------------
def _fd_check(scene, contact, q, v, extras, eps_q=1e-8, eps_v=1e-6):
    K, D = _dense_local(contact, scene, q, v, extras)
    cols = np.flatnonzero(np.abs(K).sum(axis=0) > 0)
    err_k = err_d = 0.0
    for j in cols:
        dq = np.zeros_like(q)
        dq[j] = eps_q
        fd = -(_forces(contact, scene, q + dq, v, extras) - _forces(contact, scene, q - dq, v, extras)) / (2 * eps_q)
        err_k = max(err_k, float(np.abs(fd - K[:, j]).max()))
        dv = np.zeros_like(q)
        dv[j] = eps_v
        fdv = -(_forces(contact, scene, q, v + dv, extras) - _forces(contact, scene, q, v - dv, extras)) / (2 * eps_v)
        err_d = max(err_d, float(np.abs(fdv - D[:, j]).max()))
    return K, D, err_k / np.abs(K).max(), err_d / np.abs(D).max(), cols.size


@pytest.mark.parametrize("regime", ["stick", "slip"])
def test_tangent_matches_central_differences_on_a_curved_master(regime):
    """-df/dq and -df/dv of slave and master coordinates against central differences (steps
    1e-8 m, 1e-6 m/s) on the curved master, with a random master velocity field: largest error
    <= 1e-6 of the largest entry (observed ~1e-9: FD truncation and round-off of O(1 N) forces)."""
    scene, master, slave, contact, q = _curved_pair()
    rng = np.random.default_rng(1)
    v = 0.01 * rng.standard_normal(q.shape)
    extras = scene.with_history(EvaluationContext(scene, q, v, 0.0))
    h = extras[contact.history_key]
    shift = 1e-7 if regime == "stick" else 2e-2  # anchors moved along the surface (area coords)
    L = h.anchor_coords + shift * rng.standard_normal(h.anchor_coords.shape) * np.array([1.0, -1.0, 0.0])
    L[:, 2] = 1.0 - L[:, 0] - L[:, 1]
    extras[contact.history_key] = replace(h, anchor_coords=L, state=np.full_like(h.state, STICK))
    ev = contact._run(EvaluationContext(scene, q, v, 0.0, 1.0, extras), extras[contact.history_key], False, None)
    want = STICK if regime == "stick" else SLIP
    assert np.all(ev.states == want), ev.states
    K, D, rel_k, rel_d, ncols = _fd_check(scene, contact, q, v, extras)
    assert ncols > 100
    assert rel_k <= 1e-6, rel_k
    assert rel_d <= 1e-6, rel_d
    # The blocks the scene scatters hold the same matrix (every pair is coupled by default).
    Ks, Ds = _dense_scene(contact, scene, q, v, extras)
    assert np.abs(Ks - K).max() <= 1e-12 * np.abs(K).max()
    assert np.abs(Ds - D).max() <= 1e-12 * np.abs(D).max()


def test_held_master_couples_only_the_slave_block():
    """With every master coordinate prescribed, the coupling holds only the slave blocks and they
    equal the slave-slave part of the full tangent (round-off)."""
    scene, master, slave, contact, q = _curved_pair()
    held = ph.Scene([master, slave], [contact], [ph.Clamp(master, np.arange(master.mesh.n_nodes))])
    extras = held.with_history(EvaluationContext(held, q, None, 0.0))
    cpl = contact.coupling(held)
    assert len(cpl) == 1 and cpl[0].shape == (slave.mesh.n_nodes, 3)
    K, _ = _dense_local(contact, held, q, None, extras)
    Ks, _ = _dense_scene(contact, held, q, None, extras)
    so = held.offset(slave)
    sl = slice(so, so + slave.n_coordinates)
    assert np.abs(Ks[sl, sl] - K[sl, sl]).max() <= 1e-12 * np.abs(K).max()


def _free_master_scene(tangent_reach=None):
    """A flexible master clamped on its boundary, a slave pressed on it and pulled into sliding."""
    mat = ph.SaintVenantKirchhoff(5e7, 0.3)
    lower = ph.Plate(ph.rectangle_mesh(0.3, 0.16, 6, 4, origin=(-0.15, -0.08)), mat, H, 1000.0, quadrature="gauss3", name="lower")
    upper = ph.Plate(ph.rectangle_mesh(0.1, 0.08, 3, 2, origin=(-0.05, -0.04)), mat, H, 1000.0, quadrature="gauss3", name="upper")
    m, area = upper.mass, upper.mesh.total_area
    N, rate = 2.0, 20.0  # [N], [N/s]: slides after 0.05 s
    c = 2.0 * np.sqrt(1e7 * area * m) / area
    contact = PlateContact(lower, upper, 1e7, mu_s=0.5, mu_k=0.3, normal_damping=c, tangential_damping=c, tangent_reach=tangent_reach)
    share = (nodal_areas(upper.mesh) / area)[:, None]
    nodes = np.arange(upper.mesh.n_nodes)
    effects = [ph.NodalForce(upper, nodes, share * np.array([0.0, 0.0, -N])), ph.NodalForce(upper, nodes, share * np.array([rate, 0.0, 0.0]), time_function=lambda t: t), contact]
    scene = ph.Scene([lower, upper], effects, [ph.Clamp(lower, lower.mesh.node_set("boundary"))])
    q0 = scene.reference.copy()
    off = scene.offset(upper)
    q0[off + 2 : off + upper.n_coordinates : 9] = H - N / (1e7 * area)
    return scene, contact, q0


def _residuals_of_one_step(scene, state, h=1e-3, iterations=6):
    """Residual norms of a step's Newton iterations: an unreachable tolerance makes it report them."""
    probe = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, rtol=0.0, atol=0.0, max_iterations=iterations))
    with pytest.raises(ph.ConvergenceError) as info:
        probe.step(state, h)
    return np.array(info.value.residual_history)


@pytest.mark.slow
def test_newton_converges_quadratically_on_a_free_master():
    """A flexible master (sagging 0.7 mm) with the slave pressed on it and sliding: 0.1 s at
    h = 1 ms with at most 3.5 Newton iterations per step on average, and the residuals of a
    sliding step fall quadratically (each at most 100 x the square of the previous, relative to
    the first, until round-off at 1e-10 N). Reference: Newton's quadratic rate with an exact
    tangent. The same step with the cross terms dropped (pairs limited to 1 mm in the reference
    configuration, which the slid slave has left) does not converge (observed: the residual grows
    from 0.2 to ~10 N in six iterations): the master part of the tangent matters."""
    scene, contact, q0 = _free_master_scene()
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-7, rtol=1e-9, atol=1e-9))
    state = ga.advance(ga.initial_state(q=q0, h=1e-3), 0.1)
    meas = contact.measurements(EvaluationContext(scene, state.q, state.v, state.t, 1.0, state.extras))
    assert meas["n_slip"] == meas["n_contact"] == 12
    assert ga.stats.iterations / ga.stats.steps <= 3.5
    assert np.all(np.isfinite(state.q))
    r = _residuals_of_one_step(scene, state)
    k = 1
    while k < len(r) and r[k] > 1e-10:
        assert r[k] / r[0] <= 100.0 * (r[k - 1] / r[0]) ** 2, r
        k += 1
    assert k <= 4, r  # round-off within three iterations
    limited, limited_contact, _ = _free_master_scene(tangent_reach=1e-3)
    r_lim = _residuals_of_one_step(limited, state)
    limited_contact.evaluate(EvaluationContext(limited, state.q, state.v, state.t, 1.0, state.extras), np.zeros(limited.n_coordinates), True)
    assert limited_contact._last_misses > 0
    assert r_lim[3] > 1e-3 * r_lim[0], r_lim


# ---- history, measurements, errors ------------------------------------------------------------
def test_slip_commit_puts_the_anchor_at_the_friction_limit():
    """After a converged slip step the anchor lies where the tangential spring alone carries the
    kinetic friction: k_T |P (r(xi*) - x_a)| = mu_k f_N (1e-6 relative; the anchor is projected
    on the curved surface, so the chord's normal part is projected out)."""
    scene, master, slave, contact, q = _curved_pair()
    extras = scene.with_history(EvaluationContext(scene, q, None, 0.0))
    h = extras[contact.history_key]
    L = h.anchor_coords.copy()
    L[:, 0] += 0.05
    L[:, 1] -= 0.05
    extras[contact.history_key] = replace(h, anchor_coords=L, state=np.full_like(h.state, STICK))
    ctx = EvaluationContext(scene, q, None, 0.0, 1.0, extras)
    new = contact.commit(ctx)[contact.history_key]
    assert np.all(new.state == SLIP)
    extras2 = dict(extras)
    extras2[contact.history_key] = new
    ctx2 = EvaluationContext(scene, q, None, 0.0, 1.0, extras2)
    ev = contact._run(ctx2, new, False, None)
    anchors = contact.anchor_positions(ctx2)
    mo = scene.offset(master)
    X = master.mesh.nodes[master.mesh.triangles]
    for p in range(contact.n_points):
        e = ev.elements[p]
        foot = shape_values(X[e][None], ev.coords[p][None]).N[0, 0] @ q[mo:][master.element_coordinates[e]].reshape(9, 3)
        n = ev.normals[p]
        d = foot - anchors[p]
        d_t = d - (d @ n) * n
        k_t = contact.tangential_stiffness * contact._areas[p]
        f_n = float(new.normal_force[p] @ n)
        assert abs(k_t * np.linalg.norm(d_t) - contact.mu_k * f_n) <= 1e-6 * contact.mu_k * f_n
        assert np.linalg.norm(new.friction_force[p]) == pytest.approx(contact.mu_k * f_n, rel=1e-12)


def test_measurements_history_and_snapshots():
    """Measurements read the converged history; a state's extras restore it exactly."""
    scene, master, slave, contact, q = _curved_pair()
    extras = scene.with_history(EvaluationContext(scene, q, None, 0.0))
    ctx = EvaluationContext(scene, q, None, 0.0, 1.0, extras)
    extras = dict(extras)
    extras.update(contact.commit(ctx))
    m = contact.measurements(EvaluationContext(scene, q, None, 0.0, 1.0, extras))
    P = contact.n_points
    assert m["normal_force"].shape == (P, 3) and m["friction_force"].shape == (P, 3) and m["state"].shape == (P,)
    assert m["n_contact"] == P and m["n_stick"] == P and m["n_slip"] == 0
    assert m["contact_area"] == pytest.approx(slave.mesh.total_area, rel=1e-12)
    # Total normal force: k_N A penetration for a uniform penetration of 0.2 mm (the slave is
    # concentric; 1e-3 relative covers the surface's interpolation error, ~1e-7 m of 2e-4 m).
    assert m["total_normal"] == pytest.approx(1e7 * slave.mesh.total_area * 2e-4, rel=1e-3)
    assert m["max_penetration"] == pytest.approx(2e-4, rel=1e-3)
    f1 = _forces(contact, scene, q, None, extras)
    f2 = _forces(contact, scene, q, None, {k: v for k, v in extras.items()})
    assert np.array_equal(f1, f2)


def test_points_far_away_are_free_and_bad_inputs_raise_typed_errors():
    scene, master, slave, contact, q = _curved_pair()
    so = scene.offset(slave)
    far = q.copy()
    far[so + 2 : so + slave.n_coordinates : 9] += 0.05  # 5 cm above
    extras = scene.with_history(EvaluationContext(scene, far, None, 0.0))
    f = _forces(contact, scene, far, None, extras)
    assert np.all(f == 0.0)
    assert np.all(extras[contact.history_key].element == -1)
    bad = q.copy()
    bad[so + 2] = np.nan
    with pytest.raises(NonFiniteStateError):
        _forces(contact, scene, bad, None, extras)
    with pytest.raises(ValueError):
        PlateContact(master, slave, mu_s=0.3, mu_k=0.5)
    with pytest.raises(ValueError):
        PlateContact(master, master)
    with pytest.raises(ValueError):
        PlateContact(master, slave, side=0)


def test_side_minus_one_contacts_from_below():
    """The same pair mirrored: the slave under the master with side=-1 gives the same gaps
    (round-off), and with side=+1 it is taken as passed through (free)."""
    scene, master, slave, contact, q = _curved_pair(penetration=2e-4)
    mo, so = scene.offset(master), scene.offset(slave)
    q2 = q.copy()
    q2[so : so + slave.n_coordinates] = _cylinder(slave.mesh.nodes, R - H + 2e-4, -R)
    below = PlateContact(master, slave, 1e7, side=-1, name="below")
    sc = ph.Scene([master, slave], [below])
    ex = sc.with_history(EvaluationContext(sc, q2, None, 0.0))
    gaps = ex[below.history_key].gap
    assert np.all(np.abs(gaps + 2e-4) <= 2e-6)
    ex_up = scene.with_history(EvaluationContext(scene, q2, None, 0.0))
    assert np.all(_forces(contact, scene, q2, None, ex_up) == 0.0)


# ---- the validation case ------------------------------------------------------------------------
def test_two_plate_friction_case_passes():
    """The registered case `two-plate-friction` (references and tolerances in the case module:
    onset within 2 % of mu_s N / rate, sliding acceleration within 2 % of (F - mu_k N)/m)."""
    result = run_case("two-plate-friction")
    failed = [f"{m.metric}: {m.value:.6g} vs {m.reference:.6g} (error {m.error:.3g} > {m.tolerance:.3g})" for m in result.metrics if not m.passed]
    assert result.metrics and not failed, failed


def test_projection_onto_a_ridge_ends_on_the_edge():
    """Two elements forming a ridge z = -|u| (u: distance from the shared diagonal, elements not
    sharing slopes): a point above the ridge has its closest point on the shared edge; each face's
    own foot lies beyond the edge, so the walk bounces and stops there (status EDGE).
    Reference: the ridge line, exactly (each element reproduces its plane exactly)."""
    from physics.effects.plate_contact import EDGE
    from physics.effects.plate_contact.projection import project
    from physics.effects.plate_contact.surface import MasterSurface, surface_point

    mesh = ph.mesh_from_arrays([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], [[0, 1, 2], [0, 2, 3]])
    master = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e7, 0.3), H, 1000.0, name="ridge")
    slave = ph.Plate(ph.rectangle_mesh(0.1, 0.1, 1, 1, pattern="right"), ph.SaintVenantKirchhoff(1e7, 0.3), H, 1000.0)
    contact = PlateContact(master, slave)
    s = 1.0 / np.sqrt(2.0)
    em = np.zeros((2, 9, 3))
    for e, tri in enumerate(mesh.triangles):
        sign = 1.0 if e == 0 else -1.0  # element 0 lies at u = (x - y)/sqrt(2) > 0
        for i, node in enumerate(tri):
            x, y = mesh.nodes[node]
            u = (x - y) * s
            em[e, 3 * i] = (x, y, -abs(u))
            em[e, 3 * i + 1] = (1.0, 0.0, -sign * s)
            em[e, 3 * i + 2] = (0.0, 1.0, sign * s)
    surface = MasterSurface(em, np.zeros_like(em), contact.geometry)
    for start in (0, 1):
        c = contact.geometry.centroid[start]
        p = surface_point()
        st, e = project(np.array([0.6, 0.6, 0.1]), start, c[0], c[1], True, surface, p)
        assert st == EDGE
        assert np.allclose(p.xy, [0.6, 0.6], atol=1e-12) and np.allclose(p.S[0], [0.6, 0.6, 0.0], atol=1e-12)
