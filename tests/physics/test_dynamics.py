"""Unit tests of generalised-alpha time integration, reference nodes, ties and spring-dampers.

References are analytic where stated (free fall, Euler's equations, spring forces), otherwise the
integrator's own Newton tolerance (IntegratorSettings rtol/atol/constraint_tol, set per test).
Every tolerance is stated with its reason next to the assertion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import physics as ph
from physics.bodies.reference_node import PointMass, ReferenceNode
from physics.effects.base import EvaluationContext
from physics.effects.springs import MassDamping, SpringDamper
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings, State
from physics.ties import Tie
from physics.validation.cases.dynamics import WRAPPED_METHODS, CallCounter, effect_classes, oscillator_scene

G = np.array([0.0, 0.0, -9.81])


def skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = skew(axis)
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def state_arrays(s: State):
    return {name: getattr(s, name).copy() for name in ("q", "v", "a", "qdd", "lam")}


# ---------------------------------------------------------------------------------------------
# Consistent initial accelerations
# ---------------------------------------------------------------------------------------------
def test_initial_state_free_fall_point_mass():
    pm = PointMass(0.7, (0.1, -0.2, 0.3))
    scene = ph.Scene([pm], [ph.Gravity(pm)])
    s = GeneralizedAlpha(scene).initial_state()
    # Exact: qdd = g (m g / m), to round-off.
    np.testing.assert_allclose(s.qdd, G, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(s.a, s.qdd)  # the algorithmic acceleration starts at qdd
    assert s.lam.size == 0


def test_initial_state_free_fall_offset_rigid_body():
    # A free body with its centre away from the node falls without rotating: r'' = g, r_a'' = 0,
    # no constraint force (exact, round-off tolerance).
    node = ReferenceNode("full", mass=1.2, centre=(0.1, -0.05, 0.02), inertia=np.diag([0.01, 0.02, 0.025]), axes=rotation([1, 2, 3], 0.7))
    scene = ph.Scene([node], [ph.Gravity(node)])
    s = GeneralizedAlpha(scene).initial_state()
    np.testing.assert_allclose(s.qdd[:3], G, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.qdd[3:], 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.lam, 0.0, rtol=0, atol=1e-12)


def test_initial_state_spring_pendulum():
    # A point mass hanging on a stretched, damped spring, moving: qdd = g + F/m with
    # F = -(k (L - L0) + c n.v) n (Hooke + linear dashpot along the spring); round-off tolerance.
    m, k, c, L0 = 0.5, 80.0, 1.5, 0.4
    x0, v0 = np.array([0.3, 0.1, -0.4]), np.array([0.2, -0.5, 0.1])
    pm = PointMass(m, x0)
    spring = SpringDamper(pm, None, k, c, anchor=(0.0, 0.0, 0.0), rest_length=L0)
    scene = ph.Scene([pm], [ph.Gravity(pm), spring])
    s = GeneralizedAlpha(scene).initial_state(v=v0)
    L = np.linalg.norm(x0)
    n = x0 / L
    F = -(k * (L - L0) + c * (n @ v0)) * n
    np.testing.assert_allclose(s.qdd, G + F / m, rtol=1e-13, atol=1e-13)


def test_initial_state_spinning_body_matches_euler():
    # Torque-free body spinning at omega: r_a'' = omega x (omega x r_a) + omega_dot x r_a with
    # I omega_dot = -omega x I omega (Euler's equations), r'' = 0. Tolerance 1e-12 (round-off of
    # the 18x18 constrained solve).
    I = np.diag([0.02, 0.05, 0.06])
    w = np.array([2.0, 0.5, 6.0])
    node = ReferenceNode("full", mass=1.5, inertia=I)
    scene = ph.Scene([node])
    q0 = scene.reference.copy()
    v0 = np.concatenate([np.zeros(3)] + [np.cross(w, q0[3 * i : 3 * i + 3]) for i in (1, 2, 3)])
    s = GeneralizedAlpha(scene).initial_state(v=v0)
    wdot = np.linalg.solve(I, -np.cross(w, I @ w))
    expected = np.concatenate([np.zeros(3)] + [np.cross(w, np.cross(w, e)) + np.cross(wdot, e) for e in np.eye(3)])
    np.testing.assert_allclose(s.qdd, expected, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# States are values: no mutation, determinism, landing on t_end
# ---------------------------------------------------------------------------------------------
def tied_scene(omega=(0.0, 0.0, 0.0), E=1e6, spring=True):
    """A small plate whose left edge is clamped to a free full reference node; gravity on both.

    Returns the scene, plate, node, tie and a rigid-motion initial velocity with angular
    velocity `omega` about the origin (consistent with every constraint: rigid fields are).
    """
    mesh = ph.rectangle_mesh(0.2, 0.1, 2, 1, pattern="right")
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(E, 0.3), 0.002, 1000.0)
    node = ReferenceNode("full", mass=0.5, centre=(-0.02, 0.0, 0.0), inertia=np.diag([1e-3, 1.2e-3, 1.5e-3]), position=(0.0, 0.05, 0.0))
    tie = Tie(plate, mesh.node_set("left"), node, "clamped")
    effects = [ph.Gravity([plate, node])]
    if spring:
        effects.append(SpringDamper(plate, int(mesh.node_set("corner_upper_right")[0]), 5.0, 0.1, anchor=(0.3, 0.2, 0.1)))
    scene = ph.Scene([plate, node], effects, ties=[tie])
    q0 = scene.reference.copy()
    W = skew(np.asarray(omega, float))
    v0 = (q0.reshape(-1, 3) @ W.T).ravel()  # omega x (every position and every slope/axis)
    return scene, plate, node, tie, v0


def test_step_returns_new_state_and_leaves_input_untouched():
    scene, _, _, _, v0 = tied_scene(omega=(0.3, -0.2, 1.0))
    ga = GeneralizedAlpha(scene, IntegratorSettings(h_max=1e-3))
    s0 = ga.initial_state(v=v0, extras={"tag": 1})
    s0 = ga.step(s0, 1e-3)  # a state with a != qdd and non-zero multipliers
    before = state_arrays(s0)
    extras_before = dict(s0.extras)
    t_before, h_before = s0.t, s0.h
    s1 = ga.step(s0, 1e-3)
    assert isinstance(s1, State) and s1 is not s0
    assert s1.t == t_before + 1e-3
    for name, arr in before.items():
        np.testing.assert_array_equal(getattr(s0, name), arr, err_msg=f"step mutated the input state's {name}")
        assert not np.shares_memory(getattr(s1, name), getattr(s0, name)), f"new state's {name} aliases the input's"
    assert s0.t == t_before and s0.h == h_before and s0.extras == extras_before
    assert not np.array_equal(s1.q, s0.q)  # it did move


def run_tied(n_steps=15):
    scene, _, _, _, v0 = tied_scene(omega=(0.3, -0.2, 1.0))
    ga = GeneralizedAlpha(scene, IntegratorSettings(h_max=2e-3))
    s = ga.initial_state(v=v0)
    out = [s]
    for _ in range(n_steps):
        s = ga.step(s, 2e-3)
        out.append(s)
    return out


def test_determinism_bitwise():
    a, b = run_tied(), run_tied()
    for sa, sb in zip(a, b):
        assert sa.t == sb.t
        for name in ("q", "v", "a", "qdd", "lam"):
            assert np.array_equal(getattr(sa, name), getattr(sb, name)), name


def test_advance_lands_on_t_end_when_the_last_step_is_shortened():
    scene, _ = oscillator_scene()
    ga = GeneralizedAlpha(scene, IntegratorSettings(h_min=1e-9, h_max=0.003))
    s = ga.advance(ga.initial_state(h=0.003), 0.01)  # 3 steps of 0.003 and one of 0.001
    assert s.t == 0.01
    s = ga.advance(s, 0.0234)
    assert s.t == 0.0234


def test_advance_lands_exactly_on_t_end_after_many_equal_steps():
    scene, _ = oscillator_scene()
    ga = GeneralizedAlpha(scene, IntegratorSettings(h_min=1e-9, h_max=0.005))
    s = ga.advance(ga.initial_state(h=0.005), 2.0)
    assert s.t == 2.0


# ---------------------------------------------------------------------------------------------
# Newton variants and failure
# ---------------------------------------------------------------------------------------------
def spring_pendulum():
    """Nonlinear: a point mass swinging on a stretched spring (rest length 0.4 m) under gravity."""
    pm = PointMass(0.5, (0.3, 0.0, -0.45))
    scene = ph.Scene([pm], [ph.Gravity(pm), SpringDamper(pm, None, 200.0, 0.5, anchor=(0.0, 0.0, 0.0), rest_length=0.4)])
    return scene, np.array([0.0, 0.8, 0.0])


@pytest.mark.parametrize("problem", ["oscillator", "spring-pendulum"])
def test_modified_and_per_step_newton_match_full_newton(problem):
    if problem == "oscillator":
        scene, _ = oscillator_scene()
        v0 = None
    else:
        scene, v0 = spring_pendulum()
    traj, stats = {}, {}
    for mode in ("full", "modified", "per-step"):
        ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, newton=mode, rtol=1e-12, atol=1e-14, h_min=1e-6, h_max=5e-3))
        rows = []
        ga.advance(ga.initial_state(v=v0, h=5e-3), 1.0, on_step=lambda s: rows.append(s.q.copy()))
        traj[mode], stats[mode] = np.array(rows), ga.stats
    # All solve the same step equations to rtol 1e-12: trajectories agree within 1e-8 relative.
    for mode in ("modified", "per-step"):
        err = np.abs(traj[mode] - traj["full"]).max() / np.abs(traj["full"]).max()
        assert err <= 1e-8, mode
    # Modified Newton reused its factorisation across steps; per-step factorised at least once per
    # step (the first iteration's tangent at the predicted state) and at most as often as full Newton
    # (as often on the linear oscillator, which converges in one iteration).
    assert stats["modified"].factorizations < stats["per-step"].factorizations <= stats["full"].factorizations
    assert stats["per-step"].factorizations >= stats["per-step"].steps


def test_unknown_newton_mode_is_rejected():
    with pytest.raises(ValueError, match="per-step"):
        IntegratorSettings(newton="quasi")


def stiff_spring():
    pm = PointMass(1.0, (0.6, 0.3, 0.0))
    scene = ph.Scene([pm], [SpringDamper(pm, None, 1e6, anchor=(0.0, 0.0, 0.0), rest_length=0.5)])
    return scene, np.array([0.0, 0.0, 20.0])  # out of the spring's plane: a turning direction


def test_non_convergent_step_raises_convergence_error_from_step():
    scene, v0 = stiff_spring()
    h = 1e-3
    ga = GeneralizedAlpha(scene, IntegratorSettings(max_iterations=1, h_min=h, h_max=h))
    s = ga.initial_state(v=v0, h=h)
    with pytest.raises(ph.ConvergenceError) as info:
        ga.step(s, h)
    err = info.value
    assert err.time == pytest.approx(h, rel=1e-15) and err.step_size == h
    assert len(err.residual_history) == 2 and all(np.isfinite(err.residual_history))
    assert err.residual_history[-1] > 0.0


def test_non_convergent_advance_raises_convergence_error_with_context():
    scene, v0 = stiff_spring()
    h = 1e-3
    ga = GeneralizedAlpha(scene, IntegratorSettings(max_iterations=1, h_min=h, h_max=h))
    s = ga.initial_state(v=v0, h=h)
    with pytest.raises(ph.ConvergenceError) as info:
        ga.advance(s, 0.01)
    err = info.value
    # The first step fails; halving it would go below h_min, so advance gives up at once.
    assert err.time == pytest.approx(h, rel=1e-15)
    assert err.step_size == h
    assert isinstance(err.residual_history, list) and len(err.residual_history) >= 1
    assert all(np.isfinite(err.residual_history))
    assert ga.stats.rejected == 1


# ---------------------------------------------------------------------------------------------
# Ties to free and driven reference nodes
# ---------------------------------------------------------------------------------------------
def translation_vectors(scene):
    """(3, n) generalised coordinates of a unit rigid translation along X, Y, Z."""
    out = np.zeros((3, scene.n_coordinates))
    for b in scene.bodies:
        off = scene.offset(b)
        if hasattr(b, "mesh"):
            pos = off + b.node_coordinates(np.arange(b.mesh.n_nodes), slots=(0,))
        else:
            pos = off + np.arange(3)[None, :]
        for d in range(3):
            out[d, pos[:, d]] = 1.0
    return out


def test_clamped_tie_to_free_node_free_fall():
    # Only gravity acts (no spring): the centre of mass falls with g exactly while the plate,
    # tied to the spinning body, whirls. Ties are linear and rigidity quadratic: both hold to the
    # constraint tolerance 1e-12 (bound 1e-9); a_cm = g within 1e-6 relative (Newton rtol 1e-10).
    scene, plate, node, tie, v0 = tied_scene(omega=(0.5, -0.3, 2.0), spring=False)
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, rtol=1e-10, atol=1e-12, constraint_tol=1e-12, h_max=2e-3))
    s = ga.initial_state(v=v0, h=2e-3)
    Tr = translation_vectors(scene)
    M = scene.mass_matrix
    mass = Tr @ (M @ Tr.T)  # (3, 3): m_total I
    assert mass[0, 0] == pytest.approx(plate.mass + node.mass, rel=1e-12)
    x_cm0 = (Tr @ (M @ s.q)) / np.diag(mass)
    v_cm0 = (Tr @ (M @ s.v)) / np.diag(mass)
    checks = []

    def on_step(st):
        a_cm = (Tr @ (M @ st.qdd)) / np.diag(mass)
        viol = max(float(np.abs(c.evaluate(st.q, st.t)).max()) for c in scene.constraints)
        x_cm = (Tr @ (M @ st.q)) / np.diag(mass)
        checks.append((np.abs(a_cm - G).max() / 9.81, viol, np.abs(x_cm - (x_cm0 + v_cm0 * st.t + 0.5 * G * st.t**2)).max()))

    s = ga.advance(s, 0.1, on_step=on_step)
    checks = np.array(checks)
    assert checks[:, 0].max() <= 1e-6
    assert checks[:, 1].max() <= 1e-9
    # Generalised-alpha integrates a constant acceleration exactly: x_cm(t) = x0 + v0 t + g t^2/2
    # (tolerance 1e-9 m against a fall of 0.05 m; Newton tolerance only).
    assert checks[:, 2].max() <= 1e-9
    # The tied nodes sit on the body: r_k = r_R + u_k1 r_R1 + u_k2 r_R2 + u_k3 r_R3 (1e-9 m).
    e = s.q[scene.body_slice(node)].reshape(4, 3)
    u = (plate.mesh.nodes[tie.nodes] - np.array([0.0, 0.05]))
    expected = e[0] + u[:, :1] * e[1] + u[:, 1:2] * e[2]
    actual = plate.positions(s.q[scene.body_slice(plate)], tie.nodes)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-9)
    # It really rotated (the check is not trivial): the node's first axis moved by > 0.1.
    assert np.linalg.norm(e[1] - np.array([1.0, 0.0, 0.0])) > 0.1


def driven_pose(t, extras=None):
    """r(t) = (0.1 t^2, 0, 0.05 sin 3t), axes R = Rz(phi), phi = 0.4 sin 2t; with rates."""
    phi, dphi, ddphi = 0.4 * math.sin(2 * t), 0.8 * math.cos(2 * t), -1.6 * math.sin(2 * t)
    r = np.array([0.1 * t * t, 0.0, 0.05 * math.sin(3 * t)])
    dr = np.array([0.2 * t, 0.0, 0.15 * math.cos(3 * t)])
    ddr = np.array([0.2, 0.0, -0.45 * math.sin(3 * t)])
    K = skew([0.0, 0.0, 1.0])
    R = rotation([0.0, 0.0, 1.0], phi)
    dR = dphi * K @ R
    ddR = ddphi * K @ R + dphi * dphi * K @ K @ R
    pack = lambda p, A: np.concatenate([p, A[:, 0], A[:, 1], A[:, 2]])
    return pack(r, R), pack(dr, dR), pack(ddr, ddR)


def test_driven_node_moves_clamped_plate_nodes_as_prescribed():
    mesh = ph.rectangle_mesh(0.2, 0.1, 2, 1, pattern="right")
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e6, 0.3), 0.002, 1000.0)
    node = ReferenceNode("full", pose=driven_pose, name="driver")
    tie = Tie(plate, mesh.node_set("left"), node, "clamped")
    scene = ph.Scene([plate, node], [ph.Gravity(plate)], ties=[tie])
    u = np.column_stack([mesh.nodes[tie.nodes], np.zeros(tie.nodes.size)])  # body points (node at origin)
    idx = scene.offset(plate) + tie.local_plate_coordinates  # (n, 9): r, r_x, r_y of each tied node
    worst = []

    def check(st):
        e, ed, edd = driven_pose(st.t)
        for x, y in ((st.q, e), (st.v, ed), (st.qdd, edd)):
            y = y.reshape(4, 3)
            # r_k = r + u1 r1 + u2 r2; r_k,x = r1; r_k,y = r2 (the plate's x, y are the node's axes)
            pos = y[0] + u[:, :1] * y[1] + u[:, 1:2] * y[2]
            want = np.hstack([pos, np.broadcast_to(y[1], pos.shape), np.broadcast_to(y[2], pos.shape)])
            worst.append(np.abs(x[idx] - want).max())

    ga = GeneralizedAlpha(scene, IntegratorSettings(h_max=2e-3))
    s = ga.initial_state(h=2e-3)
    check(s)
    s = ga.advance(s, 0.1, on_step=check)
    # Prescribed coordinates are set from the pose, never solved for: round-off only (1e-14).
    assert max(worst) <= 1e-14
    # The node itself follows the pose exactly too.
    np.testing.assert_allclose(s.q[scene.body_slice(node)], driven_pose(s.t)[0], rtol=0, atol=1e-15)
    # And the free part of the plate moved (the scene did something): the tip left its start.
    tip = int(mesh.node_set("corner_upper_right")[0])
    assert np.linalg.norm(plate.positions(s.q[scene.body_slice(plate)], [tip])[0] - [0.2, 0.1, 0.0]) > 1e-3


# ---------------------------------------------------------------------------------------------
# Spring-damper tangent and mass damping
# ---------------------------------------------------------------------------------------------
def applied_force(scene, effect, q, v):
    f = np.zeros(scene.n_coordinates)
    assert effect.evaluate(EvaluationContext(scene, q, v, 0.0), f, False) is None
    return f


@pytest.mark.parametrize("rest_length", [0.0, 0.35])
def test_spring_damper_tangent_against_finite_differences(rest_length):
    node = ReferenceNode("full", mass=1.0, inertia=np.diag([0.01, 0.02, 0.025]), position=(0.1, 0.2, -0.1), axes=rotation([1, -1, 2], 0.8))
    pm = PointMass(0.3, (0.6, -0.1, 0.3))
    spring = SpringDamper(node, (0.05, -0.03, 0.02), 150.0, 4.0, body_b=pm, rest_length=rest_length)
    scene = ph.Scene([node, pm], [spring])
    rng = np.random.default_rng(7)
    q = scene.reference + 0.05 * rng.standard_normal(scene.n_coordinates)
    v = rng.standard_normal(scene.n_coordinates)
    [[dofs]] = spring.coupling(scene)  # one block array of one row
    [(K, D)] = spring.evaluate(EvaluationContext(scene, q, v, 0.0), np.zeros(scene.n_coordinates), True)
    eps = 1e-6
    Kfd = np.zeros((dofs.size, dofs.size))
    Dfd = np.zeros_like(Kfd)
    for j, g in enumerate(dofs):
        dq = np.zeros(scene.n_coordinates)
        dq[g] = eps
        Kfd[:, j] = -(applied_force(scene, spring, q + dq, v) - applied_force(scene, spring, q - dq, v))[dofs] / (2 * eps)
        Dfd[:, j] = -(applied_force(scene, spring, q, v + dq) - applied_force(scene, spring, q, v - dq))[dofs] / (2 * eps)
    # Central differences: truncation O(eps^2) and round-off O(1e-16/eps): relative 1e-6 leaves both far below it.
    assert np.abs(K[0] - Kfd).max() / np.abs(K[0]).max() <= 1e-6
    assert D is not None and np.abs(D[0] - Dfd).max() / np.abs(D[0]).max() <= 1e-6


def test_spring_damper_measurements_and_no_damping_block():
    pm = PointMass(0.3, (0.6, -0.1, 0.3))
    spring = SpringDamper(pm, None, 150.0, 0.0, anchor=(0.0, 0.0, 0.0), rest_length=0.5)
    scene = ph.Scene([pm], [spring])
    q = np.array([0.3, 0.4, 0.0])  # L = 0.5 + 0.0: at rest length
    meas = spring.measurements(EvaluationContext(scene, q, np.ones(3), 0.0))
    assert meas["energy"] == pytest.approx(0.0, abs=1e-15) and meas["damping_power"] == 0.0
    assert spring.evaluate(EvaluationContext(scene, q, np.ones(3), 0.0), np.zeros(3), True)[0][1] is None


def test_mass_damping_power_and_force():
    mesh = ph.rectangle_mesh(0.2, 0.1, 2, 2)
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e6, 0.3), 0.002, 1000.0)
    alpha = 0.7
    damping = MassDamping(plate, alpha)
    scene = ph.Scene([plate], [damping], [ph.Clamp(plate, mesh.node_set("left"))])
    v = np.random.default_rng(3).standard_normal(scene.n_coordinates)
    ctx = EvaluationContext(scene, scene.reference.copy(), v, 0.0)
    M = scene.mass_matrix
    expected = alpha * float(v @ (M @ v))
    # Same quadratic form summed per element vs the assembled matrix: round-off (1e-12 relative).
    assert damping.measurements(ctx)["power"] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(applied_force(scene, damping, ctx.q, v), -alpha * (M @ v), rtol=0, atol=1e-12 * np.abs(M @ v).max())


def test_mass_damping_on_rigid_bodies():
    a = ReferenceNode("full", mass=1.0, inertia=np.diag([0.01, 0.02, 0.025]))
    b = ReferenceNode("full", mass=2.0, centre=(0.1, 0.0, 0.0), inertia=np.diag([0.02, 0.02, 0.03]), position=(1.0, 0.0, 0.0))
    damping = MassDamping([a, b], 0.3)
    scene = ph.Scene([a, b], [damping])
    v = np.random.default_rng(4).standard_normal(scene.n_coordinates)
    ctx = EvaluationContext(scene, scene.reference.copy(), v, 0.0)
    assert damping.measurements(ctx)["power"] == pytest.approx(0.3 * float(v @ (scene.mass_matrix @ v)), rel=1e-12)


# ---------------------------------------------------------------------------------------------
# The call counter of the effects-only case is a working instrument
# ---------------------------------------------------------------------------------------------
def test_call_counter_sees_listed_effects_and_restores_methods():
    originals = {(c, n): c.__dict__.get(n) for c in effect_classes() for n in WRAPPED_METHODS}
    scene, v0 = spring_pendulum()
    with CallCounter() as counter:
        ga = GeneralizedAlpha(scene, IntegratorSettings(h_max=1e-3))
        ga.step(ga.initial_state(v=v0), 1e-3)
    assert counter.calls("SpringDamper", "evaluate") >= 2  # forces, and forces with the tangent
    assert counter.calls(exclude="Gravity") > 0  # what effects-only asserts to be 0 can be non-zero
    assert {(c, n): c.__dict__.get(n) for c in effect_classes() for n in WRAPPED_METHODS} == originals


# ---------------------------------------------------------------------------------------------
# Input validation of reference nodes
# ---------------------------------------------------------------------------------------------
def test_reference_node_rejects_impossible_inertia():
    with pytest.raises(ValueError):
        ReferenceNode("full", mass=1.5, inertia=np.diag([0.02, 0.05, 0.08]))



def test_prescribed_motion_of_pose_groups_equals_each_nodes_own_pose():
    """Scene.prescribed_motion asks a PoseGroup once for all its members: with members out of node
    order (no single block of columns) and a node with its own pose callable between them, the
    result equals each node's own pose callable, bitwise (the same values, only gathered)."""
    from physics.bodies.reference_node import PoseGroup
    from physics.scene import Scene

    def poses(t, extras):
        P = np.empty((2, 3, 12))
        P[:, 0] = np.arange(24.0).reshape(2, 12) * t
        P[:, 1] = 1.0 + t
        P[:, 2] = 2.0 * t
        return P

    group = PoseGroup(poses, 2)
    own = lambda t, extras: (np.full(12, 3.0 * t), np.full(12, 4.0), np.full(12, 5.0 * t))  # noqa: E731
    nodes = [ReferenceNode("full", pose=group.member(1), name="a"), ReferenceNode("full", pose=own, name="b"), ReferenceNode("full", pose=group.member(0), name="c")]
    scene = Scene(nodes, [])
    q, v, a = scene.prescribed_motion(0.5, {})
    expected = np.zeros((3, scene.n_coordinates))
    for node in nodes:
        expected[:, scene.offset(node) + np.arange(12)] = np.array(node.pose(0.5, {}))
    order = scene.prescribed
    assert np.array_equal(q, expected[0, order]) and np.array_equal(v, expected[1, order]) and np.array_equal(a, expected[2, order])
