"""Validation cases of the plate element, its materials and the static solver (docs/validation.md)."""

from __future__ import annotations

import numpy as np

import physics as ph
from physics.elements.ancf_triangle import element_mass_matrices, shape_values
from physics.validation.registry import Metric, register

# A distorted triangle (no right angles, no symmetry) used by the element checks.
_DISTORTED = np.array([[0.1, -0.2], [1.3, 0.15], [0.35, 0.9]])


def _irregular_mesh(n: int = 4, jitter: float = 0.28, seed: int = 3) -> ph.Mesh:
    """A unit-square mesh with randomly displaced interior nodes (distorted, irregular)."""
    base = ph.rectangle_mesh(1.0, 1.0, n, n, pattern="alternating")
    nodes = base.nodes.copy()
    interior = np.setdiff1d(np.arange(base.n_nodes), base.node_set("boundary"))
    rng = np.random.default_rng(seed)
    nodes[interior] += jitter / n * rng.uniform(-1.0, 1.0, (interior.size, 2))
    return ph.mesh_from_arrays(nodes, base.triangles, {"boundary": base.node_set("boundary")})


@register(
    "element-properties",
    "Specht ANCF triangle: Kronecker property, partition of unity, exact quadratics, total mass",
    "Specht 1988 in ANCF form (Dmitrochenko & Mikkola 2008), docs/formulation.md eqs. (1.3)-(1.6); mass rho h A is exact",
)
def element_properties() -> list[Metric]:
    V = _DISTORTED[None]
    s = shape_values(V, np.eye(3))
    # At vertex j: N_{3i} = delta_ij, N_{3i+1}_x = delta_ij, N_{3i+2}_y = delta_ij, other slots 0.
    kron_val = np.zeros((3, 9))
    kron_x = np.zeros((3, 9))
    kron_y = np.zeros((3, 9))
    for j in range(3):
        kron_val[j, 3 * j] = 1.0
        kron_x[j, 3 * j + 1] = 1.0
        kron_y[j, 3 * j + 2] = 1.0
    kron = max(np.abs(s.N[0] - kron_val).max(), np.abs(s.Nx[0] - kron_x).max(), np.abs(s.Ny[0] - kron_y).max())
    rng = np.random.default_rng(0)
    L = rng.dirichlet([1.0, 1.0, 1.0], size=40)
    s = shape_values(V, L)
    unity = np.abs(s.N[0][:, [0, 3, 6]].sum(axis=1) - 1.0).max()
    # Every complete quadratic f = c0 + c1 x + c2 y + c3 x^2 + c4 xy + c5 y^2 with its derivatives.
    X, Y = _DISTORTED[:, 0], _DISTORTED[:, 1]
    xp, yp = L @ X, L @ Y
    worst = 0.0
    for c in np.eye(6):
        f = lambda x, y: c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y
        fx = lambda x, y: c[1] + 2 * c[3] * x + c[4] * y
        fy = lambda x, y: c[2] + c[4] * x + 2 * c[5] * y
        e = np.array([[f(X[i], Y[i]), fx(X[i], Y[i]), fy(X[i], Y[i])] for i in range(3)]).ravel()
        errs = [
            s.N[0] @ e - f(xp, yp),
            s.Nx[0] @ e - fx(xp, yp),
            s.Ny[0] @ e - fy(xp, yp),
            s.Nxx[0] @ e - 2 * c[3],
            s.Nxy[0] @ e - c[4],
            s.Nyy[0] @ e - 2 * c[5],
        ]
        worst = max(worst, max(np.abs(v).max() for v in errs))
    rho, h = 1200.0, 0.002
    m = element_mass_matrices(V, rho * h)[0]
    area = 0.5 * abs(np.cross(np.append(_DISTORTED[1] - _DISTORTED[0], 0), np.append(_DISTORTED[2] - _DISTORTED[0], 0))[2])
    mass = m[np.ix_([0, 3, 6], [0, 3, 6])].sum()
    mesh = _irregular_mesh()
    plate = ph.Plate(mesh, ph.NeoHookean(5e5), h, rho)
    plate_mass = plate.element_mass[:, [0, 3, 6]][:, :, [0, 3, 6]].sum()
    return [
        Metric.bound("Kronecker property, max |error|", kron, 1e-12),
        Metric.bound("partition of unity, max |error|", unity, 1e-12),
        Metric.bound("quadratic reproduction incl. 1st/2nd derivatives, max |error|", worst, 1e-10),
        Metric.relative("element mass [kg] vs rho h A", mass, rho * h * area, 1e-12),
        Metric.relative("irregular plate mass [kg] vs rho h A", plate_mass, rho * h * mesh.total_area, 1e-12),
    ]


def _materials():
    return {
        "svk": ph.SaintVenantKirchhoff(1.5e6, 0.3),
        "neo-hookean": ph.NeoHookean(5e5),
        "mooney-rivlin": ph.MooneyRivlin(4e5, 1e5),
    }


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _evaluate(scene, q, want_tangent=False):
    return scene.evaluate(ph.EvaluationContext(scene=scene, q=q), want_tangent=want_tangent)


@register(
    "rigid-motion",
    "large rigid translation + 70 deg rotation: zero strain, curvature and elastic force, each material",
    "exact: Green-Lagrange strain and the unit-normal curvature are frame invariant",
)
def rigid_motion() -> list[Metric]:
    mesh = _irregular_mesh()
    R = _rotation([1.0, 2.0, 3.0], np.deg2rad(70.0))
    shift = np.array([1.5, -2.0, 0.7])
    out = []
    for name, mat in _materials().items():
        plate = ph.Plate(mesh, mat, 0.01, 1000.0)
        scene = ph.Scene([plate])
        q = plate.reference_coordinates().reshape(-1, 3, 3)
        q = np.einsum("ij,nsj->nsi", R, q)
        q[:, 0, :] += shift
        q = q.ravel()
        eps, kappa = plate.strains(q)
        ev = _evaluate(scene, q)
        # Force scale: what a 1 % membrane strain would produce on one element (E h * strain * size).
        E, _ = mat.small_strain_modulus
        scale = E * 0.01 * 0.01 * (1.0 / 4)
        out += [
            Metric.bound(f"{name}: max |membrane strain|", np.abs(eps).max(), 1e-12),
            Metric.bound(f"{name}: max |curvature| [1/m]", np.abs(kappa).max(), 1e-10),
            Metric.bound(f"{name}: max |elastic force| / force of 1% strain", np.abs(ev.residual).max() / scale, 1e-9),
        ]
    return out


@register(
    "patch-test",
    "constant membrane strain (nonlinear, every material) and constant curvature (linearised) on an irregular mesh",
    "exact: Specht's functions reproduce complete quadratics; interior nodes must match the imposed field",
)
def patch_test() -> list[Metric]:
    mesh = _irregular_mesh()
    boundary = mesh.node_set("boundary")
    interior = np.setdiff1d(np.arange(mesh.n_nodes), boundary)
    out = []
    # Membrane: a homogeneous deformation r = F X + c (stretch, shear and rotation out of plane).
    # Both principal stretches exceed 1 (1.39, 1.06): a compressed thin patch held at its edges
    # could buckle out of plane, and a buckled interior is also an equilibrium.
    F = _rotation([0.3, -1.0, 0.5], 0.6) @ np.array([[1.3, 0.2], [0.1, 1.15], [0.0, 0.0]])
    exact = np.zeros((mesh.n_nodes, 3, 3))
    exact[:, 0] = mesh.nodes @ F.T + np.array([0.2, -0.1, 0.3])
    exact[:, 1] = F[:, 0]
    exact[:, 2] = F[:, 1]
    exact = exact.reshape(mesh.n_nodes, 9)
    for name, mat in _materials().items():
        plate = ph.Plate(mesh, mat, 0.01, 1000.0)
        scene = ph.Scene([plate], [], [ph.Prescribe(plate, boundary, range(9), exact[boundary])])
        # Start from the exact field with the interior nodes displaced by up to 5 % of a cell, so
        # the solve must find the interior by itself (ramping the boundary linearly from the flat
        # reference would crush the membrane on the way: interpolated rotations shorten slopes).
        start = exact.copy()
        start[interior, :3] += 0.05 / 4 * np.random.default_rng(5).uniform(-1, 1, (interior.size, 3))
        sol = ph.solve_static(scene, load_steps=1, q_start=start.ravel())
        q = sol.body_coordinates(plate).reshape(mesh.n_nodes, 9)
        err = np.abs(q[interior] - exact[interior]).max()
        eps, _ = plate.strains(sol.body_coordinates(plate))
        C = F.T @ F
        eps_exact = np.array([0.5 * (C[0, 0] - 1), 0.5 * (C[1, 1] - 1), C[0, 1]])
        out += [
            Metric.bound(f"membrane {name}: interior coordinates max |error|", err, 1e-9),
            Metric.bound(f"membrane {name}: strain max |error|", np.abs(eps - eps_exact).max(), 1e-9),
        ]
    # Bending: w = 1/2 (a x^2 + 2 b x y + c y^2) on the linearised (flat-reference) problem.
    a, b, c = 0.8, -0.3, 0.5
    w = 0.5 * (a * mesh.nodes[:, 0] ** 2 + 2 * b * mesh.nodes[:, 0] * mesh.nodes[:, 1] + c * mesh.nodes[:, 1] ** 2)
    wx = a * mesh.nodes[:, 0] + b * mesh.nodes[:, 1]
    wy = b * mesh.nodes[:, 0] + c * mesh.nodes[:, 1]
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e6, 0.3), 0.01, 1000.0)
    scene = ph.Scene([plate])
    q0 = plate.reference_coordinates()
    K = scene.pattern.matrix(_evaluate(scene, q0, True).tangent).toarray()
    u = np.zeros((mesh.n_nodes, 9))
    u[:, 2], u[:, 5], u[:, 8] = w, wx, wy  # z, z_x, z_y
    u = u.ravel()
    zdofs = np.concatenate([9 * np.arange(mesh.n_nodes)[:, None] + [2, 5, 8]]).ravel()
    bset = np.isin(zdofs // 9, boundary)
    ib, ii = zdofs[bset], zdofs[~bset]
    ui = np.linalg.solve(K[np.ix_(ii, ii)], -K[np.ix_(ii, ib)] @ u[ib])
    out.append(Metric.bound("bending (linear): interior w, w_x, w_y max |error|", np.abs(ui - u[ii]).max(), 1e-10))
    q = q0 + u
    q[ii] = q0[ii] + ui
    _, kappa = plate.strains(q)
    # The unit-normal curvature of the small field equals (a, c, 2b) to first order: |w'|^2 ~ 1 here,
    # so compare the curvature of the linear solution by its own definition in the limit: scale down.
    s = 1e-6
    _, kappa_small = plate.strains(q0 + s * (q - q0))
    # kappa(s u) = s kappa_lin + O(s^3): with s = 1e-6 the scaled error is O(1e-12).
    out.append(Metric.bound("bending: curvature / scale vs (a, c, 2b), max |error| [1/m]", np.abs(kappa_small / s - [a, c, 2 * b]).max(), 1e-9))
    return out


@register(
    "tangent-fd",
    "analytic tangent against central finite differences of the elastic force on random large-deformation states",
    "consistency check; relative error max|K - K_fd| / max|K| <= 1e-6",
)
def tangent_fd() -> list[Metric]:
    mesh = ph.mesh_from_arrays(np.array([[0.0, 0.0], [1.0, 0.1], [0.3, 0.8], [1.2, 1.0]]), np.array([[0, 1, 2], [1, 3, 2]]))
    out = []
    rng = np.random.default_rng(11)
    for name, mat in _materials().items():
        plate = ph.Plate(mesh, mat, 0.05, 1000.0)
        scene = ph.Scene([plate])
        q = plate.reference_coordinates() + 0.15 * rng.standard_normal(plate.n_coordinates)
        K = scene.pattern.matrix(_evaluate(scene, q, True).tangent).toarray()
        h = 1e-6
        Kfd = np.empty_like(K)
        for i in range(q.size):
            dq = np.zeros(q.size)
            dq[i] = h
            Kfd[:, i] = (_evaluate(scene, q + dq).residual - _evaluate(scene, q - dq).residual) / (2 * h)
        out.append(Metric.bound(f"{name}: max|K - K_fd| / max|K|", np.abs(K - Kfd).max() / np.abs(K).max(), 1e-6))
    return out


def _cantilever(nx: int, ny: int, load: float, steps: int):
    """The Sze-Liu-Lo strip: L = 10, b = 1, t = 0.1, E = 1.2e6, nu = 0, clamped at x = 0, end shear."""
    mesh = ph.rectangle_mesh(10.0, 1.0, nx, ny, pattern="right")
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1.2e6, 0.0), 0.1, 1.0)
    tip = mesh.node_set("right")
    scene = ph.Scene([plate], [ph.LineLoad(plate, tip, total_force=(0.0, 0.0, load))], [ph.Clamp(plate, mesh.node_set("left"))])
    sol = ph.solve_static(scene, load_steps=steps)
    tips = [sol.positions(plate, tip, st).mean(axis=0) for st in sol.states]
    return np.array([[10.0 - p[0], p[2]] for p in tips])  # (-U, W) per level


@register(
    "cantilever-linear",
    "small end load on a clamped strip: tip deflection against P L^3 / (3 E I)",
    "Euler-Bernoulli beam theory (nu = 0, P L^2/EI = 1e-3)",
)
def cantilever_linear() -> list[Metric]:
    P = 1e-3  # P L^2 / EI = 1e-3: geometric nonlinearity changes W by ~1e-7 relative
    W = _cantilever(16, 1, P, 1)[-1, 1]
    return [Metric.relative("tip deflection W [m]", W, P * 10.0**3 / (3.0 * 100.0), 0.01)]


# Sze, Liu & Lo (2004) section 3.1 (ABAQUS S4R), P/P_max = 0.05 ... 1.00: (-U, W).
SZE_REFERENCE = np.array(
    [
        (0.026, 0.663), (0.103, 1.309), (0.224, 1.922), (0.381, 2.493), (0.563, 3.015),
        (0.763, 3.488), (0.971, 3.912), (1.184, 4.292), (1.396, 4.631), (1.604, 4.933),
        (1.807, 5.202), (2.002, 5.444), (2.190, 5.660), (2.370, 5.855), (2.541, 6.031),
        (2.705, 6.190), (2.861, 6.335), (3.010, 6.467), (3.151, 6.588), (3.286, 6.698),
    ]
)
SZE_MESH = (32, 1)


@register(
    "sze-cantilever",
    f"large-deflection end-shear cantilever, 20 load levels, mesh {SZE_MESH[0]}x{SZE_MESH[1]} cells; refinement 8..64",
    "Sze, Liu & Lo, Finite Elem. Anal. Des. 40 (2004) 1551, section 3.1 (ABAQUS S4R); tolerance max(1 %, 0.005)",
)
def sze_cantilever() -> list[Metric]:
    res = _cantilever(*SZE_MESH, 4.0, 20)
    out = []
    for k, ((u, w), (u_ref, w_ref)) in enumerate(zip(res, SZE_REFERENCE)):
        level = 0.05 * (k + 1)
        out.append(Metric.absolute(f"P/Pmax={level:.2f}: -U", u, u_ref, max(0.01 * u_ref, 0.005)))
        out.append(Metric.absolute(f"P/Pmax={level:.2f}: W", w, w_ref, max(0.01 * w_ref, 0.005)))
    # Mesh refinement (8, 16, 32, 64 cells along the strip): self-convergence of the tip W at P_max.
    tips = {n: _cantilever(n, 1, 4.0, 20)[-1, 1] for n in (8, 16, 32, 64)}
    d1, d2 = abs(tips[16] - tips[8]), abs(tips[32] - tips[16])
    d3 = abs(tips[64] - tips[32])
    rate_coarse, rate_fine = np.log2(d1 / d2), np.log2(d2 / d3)
    for n, w in tips.items():
        out.append(Metric.absolute(f"refinement {n}x1: W at Pmax", w, SZE_REFERENCE[-1, 1], max(0.01 * SZE_REFERENCE[-1, 1], 0.005) if n >= 32 else np.inf))
    # The element is quadratic-complete: displacement errors O(h^2) at least.
    out.append(Metric.at_least("observed convergence rate of W, 16/32/64 cells", rate_fine, 2.0))
    out.append(Metric.at_least("observed convergence rate of W, 8/16/32 cells", rate_coarse, 2.0))
    return out


def _strip(material) -> list[Metric]:
    """Uniaxial tension of a strip (1 x 0.2 m, 2 mm) to lambda = 3 under end tractions, lateral edges free.

    Both ends carry a consistent line load (a dead nominal traction), so the homogeneous state is
    the exact discrete solution: a prescribed end displacement would not be, since the free end
    slopes would then lack the traction's consistent moments. Rigid motion is removed on the
    centre line (x of the centre node, y of every centre-line node), where the exact solution has
    no reaction.
    """
    L, b, h = 1.0, 0.2, 0.002
    mesh = ph.rectangle_mesh(L, b, 4, 2, pattern="alternating")
    plate = ph.Plate(mesh, material, h, 1000.0)
    centre_line = mesh.select(lambda x, y: np.abs(y - 0.5 * b) < 1e-12)
    centre = mesh.nodes_near((0.5 * L, 0.5 * b))
    stretches = np.array([1.5, 2.0, 2.5, 3.0])
    stresses = np.array([material.nominal_uniaxial_stress(lam) for lam in stretches])
    force = stresses[-1] * b * h
    supports = [
        ph.Fix(plate, centre, ["x"]),
        ph.Fix(plate, centre_line, ["y"]),
        # Keep it a membrane problem: out-of-plane coordinates held flat.
        ph.Fix(plate, np.arange(mesh.n_nodes), ["z", "z_x", "z_y"]),
    ]
    loads = [
        ph.LineLoad(plate, mesh.node_set("right"), total_force=(force, 0.0, 0.0)),
        ph.LineLoad(plate, mesh.node_set("left"), total_force=(-force, 0.0, 0.0)),
    ]
    scene = ph.Scene([plate], loads, supports)
    sol = ph.solve_static(scene, load_factors=stresses / stresses[-1])
    out = []
    for st, lam_expected, applied in zip(sol.states, stretches, stresses):
        r = sol.positions(plate, state=st)
        lam = (r[mesh.node_set("right"), 0].mean() - r[mesh.node_set("left"), 0].mean()) / L
        out.append(Metric.relative(f"nominal stress at lambda={lam_expected:.1f}: P(measured lambda) [Pa]", material.nominal_uniaxial_stress(lam), applied, 0.005))
    width = r[mesh.node_set("top"), 1].mean() - r[mesh.node_set("bottom"), 1].mean()
    out.append(Metric.relative("lateral stretch at lambda=3 vs lambda^-1/2", width / b, lam**-0.5, 0.005))
    return out


@register(
    "neo-hookean-strip",
    "uniaxial tension of an incompressible neo-Hookean strip to lambda = 3, lateral edges free",
    "analytic: P = mu (lambda - lambda^-2) (docs/formulation.md, eq. (2.11))",
)
def neo_hookean_strip() -> list[Metric]:
    return _strip(ph.NeoHookean(5e5))


@register(
    "mooney-rivlin-strip",
    "uniaxial tension of an incompressible Mooney-Rivlin strip to lambda = 3, lateral edges free",
    "analytic: P = 2 (lambda - lambda^-2)(c1 + c2/lambda) from sigma = 2 (lambda^2 - 1/lambda)(c1 + c2/lambda)",
)
def mooney_rivlin_strip() -> list[Metric]:
    return _strip(ph.MooneyRivlin(4e5, 1e5))


def _end_moment_strip(nx: int, follower: bool, pattern: str = "crossed"):
    """A clamped strip (L = 1 m, b = 0.1 m, t = 0.01 m, E = 1.2 MPa, nu = 0, `pattern` diagonals)
    under a follower or fixed-direction end moment 2 pi EI / L about -Y along its free edge, in 8 load steps: (load factors, tip positions
    (levels, 2, 3) of the two tip nodes, tip nodes' reference y)."""
    L, b, t, E = 1.0, 0.1, 0.01, 1.2e6
    mesh = ph.rectangle_mesh(L, b, nx, 1, pattern=pattern)
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(E, 0.0), t, 1000.0)
    tip = mesh.node_set("right")
    EI = E * b * t**3 / 12.0
    load = ph.EdgeMoment(plate, tip, total_moment=(0.0, -2.0 * np.pi * EI / L, 0.0), follower=follower)
    sol = ph.solve_static(ph.Scene([plate], [load], [ph.Clamp(plate, mesh.node_set("left"))]), load_steps=8)
    levels = np.array([st.load_factor for st in sol.states])
    return levels, np.array([sol.positions(plate, tip, st) for st in sol.states]), mesh.nodes[tip, 1]


def end_moment_arc(levels, L=1.0, t=0.01):
    """(levels, 2) exact (x, z) of the tip of a strip of length L [m] and thickness t [m] under
    the end moment levels x 2 pi EI / L (nu = 0), in this plate model.

    Pure bending: the tangent angle theta(x) grows uniformly and the stretch lambda is uniform.
    The energy per length 1/2 EA eps^2 + 1/2 EI kappa^2 with eps = (lambda^2 - 1)/2 and the
    curvature kappa = n^.r_xx = lambda theta' makes stationarity give EI lambda^2 theta' = M and
    EA eps lambda + EI lambda theta'^2 = 0, i.e. eps = -(t^2 / 12) theta'^2 (a shortening of 3e-4
    at the closed circle: the tip then overshoots the root by 6e-4 L). Solved by fixed point; the
    arc has the angle theta' L and the radius lambda / theta'.
    """
    levels = np.asarray(levels, dtype=float)
    rate = 2.0 * np.pi * levels / L
    stretch = np.ones_like(levels)
    for _ in range(50):
        rate = 2.0 * np.pi * levels / L / stretch**2
        stretch = np.sqrt(1.0 - (t * rate) ** 2 / 6.0)
    angle, radius = rate * L, stretch / rate
    return np.column_stack([radius * np.sin(angle), radius * (1.0 - np.cos(angle))])


def _arc_tip_error(levels, tips):
    """(levels,) distance [m] of the mean tip position from the exact arc (end_moment_arc)."""
    exact = end_moment_arc(levels)
    mean = tips.mean(axis=1)
    return np.hypot(mean[:, 0] - exact[:, 0], mean[:, 2] - exact[:, 1])


@register(
    "moment-load",
    "end moment on a clamped strip (EdgeMoment, follower and fixed direction): circular arcs up to the closed circle, 32x1 crossed cells; refinement 16/32",
    "analytic: pure bending rolls the strip into a circular arc, closing near M = 2 pi EI/L (nu = 0: no anticlastic curvature; the model's stretch-bending coupling shortens it by t^2 kappa^2/12, end_moment_arc); tolerance 1e-3 L, above the 32-cell discretisation error (6.8e-4 L) whose refinement rate is checked",
)
def moment_load() -> list[Metric]:
    levels, tips, y_ref = _end_moment_strip(32, follower=True)
    _, tips_fixed, _ = _end_moment_strip(32, follower=False)
    errors = _arc_tip_error(levels, tips)
    out = [Metric.bound(f"follower, M/M_circle={lam:.3f}: tip distance from the arc / L", err, 1e-3) for lam, err in zip(levels, errors)]
    # The rotation axis stays fixed in the continuum (planar bending), so both variants are the
    # same load there; the discrete node frames tilt by the discretisation error only.
    out.append(Metric.bound("fixed direction: max tip distance from the arc / L", _arc_tip_error(levels, tips_fixed).max(), 1e-3))
    # A symmetric (crossed) mesh keeps the strip in its plane: no sideways drift, no twist.
    out.append(Metric.bound("max sideways drift of the tip centre / L", np.abs(tips[:, :, 1].mean(axis=1) - y_ref.mean()).max(), 1e-9))
    out.append(Metric.bound("max twist of the tip edge (z difference / b)", np.abs(tips[:, 0, 2] - tips[:, 1, 2]).max() / 0.1, 1e-9))
    coarse = _arc_tip_error(*_end_moment_strip(16, follower=True)[:2])
    rate = np.log2(coarse[-1] / errors[-1])
    out.append(Metric.at_least("observed convergence rate of the closed-circle tip error, 16/32 cells", rate, 2.0))
    return out
