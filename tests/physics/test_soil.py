"""Soft soil (physics.effects.soil): the pressure-sinkage law, Coulomb friction on it (a stiff
block pushed and sliding, against the Coulomb law), the tangents against central finite
differences, the history and snapshots. The loaded and unloaded plate is the validation case
soft-soil-sinkage."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.contact import plate_nodes
from physics.effects.friction import FREE, SLIP, STICK
from physics.effects.loads import Gravity, SurfaceLoad
from physics.effects.soil import BekkerSoil, RutGrid, SoftGroundContact, SoilPatch
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.materials import NeoHookean, SaintVenantKirchhoff
from physics.mesh import rectangle_mesh
from physics.scene import Scene

SOIL = BekkerSoil(modulus=2e6, exponent=1.5, unloading_stiffness=4e6, damping=3e3)


@pytest.mark.parametrize("kw, message", [({"modulus": 0.0}, "modulus"), ({"modulus": 1e6, "exponent": 0.5}, "exponent"), ({"modulus": 1e6, "unloading_stiffness": -1.0}, "unloading"), ({"modulus": 1e6, "damping": float("nan")}, "damping")])
def test_bad_soil_raises(kw, message):
    with pytest.raises(ValueError, match=message):
        BekkerSoil(**kw)


def test_the_law_loads_along_k_z_n_and_unloads_along_k_u():
    z_max = np.array([0.0, 0.004, 0.004, 0.004, 0.004])
    z = np.array([0.003, 0.005, 0.0039, 0.001, -0.001])  # loading, loading, unloading, unloaded to 0, above
    p, slope = SOIL.pressure(z, z_max)
    k, n, ku = SOIL.modulus, SOIL.exponent, SOIL.unloading_stiffness
    p_el = k * 0.004**n - ku * (0.004 - z)
    # Reference: the law of the module docstring; tolerance round-off (1e-12 relative).
    assert p_el[2] > 0.0 > p_el[3]
    np.testing.assert_allclose(p, [k * 0.003**n, k * 0.005**n, p_el[2], 0.0, 0.0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(slope, [n * k * 0.003 ** (n - 1), n * k * 0.005 ** (n - 1), ku, 0.0, 0.0], rtol=1e-12)
    assert SOIL.rut_depth(0.004) == pytest.approx(0.004 - k * 0.004**n / ku, rel=1e-12)


def _pressed(**friction):
    """A plate pressed 0.5-6 mm into SOIL with random velocities; friction: SoftGroundContact's
    friction arguments. Returns (scene, ground, q, v, extras)."""
    plate = Plate(rectangle_mesh(0.1, 0.1, 2, 2, "crossed"), NeoHookean(5e5), 0.004, 1200.0)
    ground = SoftGroundContact(plate_nodes(plate), SOIL, **friction)
    scene = Scene([plate], [ground])
    rng = np.random.default_rng(2)
    q = np.zeros((plate.mesh.n_nodes, 9))
    q[:, 0:2] = plate.mesh.nodes
    q[:, 3] = q[:, 7] = 1.0
    q[:, 2] = 0.002 - rng.uniform(0.0005, 0.006, plate.mesh.n_nodes)  # face 0.5-6 mm below the surface
    q = q.ravel()
    v = rng.uniform(-0.05, 0.05, q.size)
    # Deepest sinkages: some points loading (history shallower), some unloading (deeper).
    extras = scene.with_history(EvaluationContext(scene, q))
    h = extras[ground.history_key]
    extras[ground.history_key] = replace(h, max_sinkage=h.max_sinkage * np.where(np.arange(h.max_sinkage.size) % 2 == 0, 0.5, 1.02))
    return scene, ground, q, v, extras


def _tangent_errors(scene, ground, q, v, extras):
    """The largest differences between the blocks of -df/dq, -df/dv and central differences of
    the force (steps 1e-8 m, 1e-8 m/s), each relative to the largest entry of its block."""
    f = np.zeros(scene.n_coordinates)
    [(K, D)] = ground.evaluate(EvaluationContext(scene, q, v, 0.0, 1.0, extras), f, True)
    dofs = ground.coupling(scene)[0]

    def force(qq, vv):
        out = np.zeros(scene.n_coordinates)
        ground.evaluate(EvaluationContext(scene, qq, vv, 0.0, 1.0, extras), out, False)
        return out

    errors = []
    for block, vary_q in ((K, True), (D, False)):
        worst = 0.0
        for p in range(dofs.shape[0]):
            for j in range(dofs.shape[1]):
                h = 1e-8
                plus, minus = (q.copy(), q.copy()) if vary_q else (v.copy(), v.copy())
                plus[dofs[p, j]] += h
                minus[dofs[p, j]] -= h
                fp = force(plus, v) if vary_q else force(q, plus)
                fm = force(minus, v) if vary_q else force(q, minus)
                fd = -(fp - fm)[dofs[p]] / (2 * h)
                worst = max(worst, float(np.abs(fd - block[p, :, j]).max()))
        errors.append(worst / np.abs(block).max())
    return errors


def test_the_tangent_matches_finite_differences():
    """Without friction. Tolerance 1e-6 of the largest entry (central differences on a
    piecewise-smooth law, no point at a kink)."""
    assert max(_tangent_errors(*_pressed())) <= 1e-6


FRICTION = dict(mu_s=0.8, mu_k=0.5, tangential_damping=100.0)  # k_T: the default, SOIL's k_u = 4e6 N/m^3


@pytest.mark.parametrize("regime", ["stick", "slip"])
def test_the_friction_tangent_matches_finite_differences(regime):
    """With friction: anchors 0.1 um from the points stick (trial forces at most 8 % of mu_s f_N,
    measured), 1 cm away slip (at least 35 times mu_s f_N); in slip half the points slipped in the
    last step (mu_k threshold) and the friction force follows the sinkage and its rate. Tolerance
    1e-6 of the largest entry, as without friction (the law is smooth away from the stick/slip
    boundary and the kinks of the normal law, which no point is near)."""
    scene, ground, q, v, extras = _pressed(**FRICTION)
    h = extras[ground.history_key]
    rng = np.random.default_rng(7)
    shift = (1e-7 if regime == "stick" else 1e-2) * rng.standard_normal(h.anchor.shape)
    previous = np.where(np.arange(h.state.size) % 2 == 0, SLIP, STICK) if regime == "slip" else np.full_like(h.state, STICK)
    extras[ground.history_key] = replace(h, anchor=h.anchor + shift, state=previous)
    ctx = EvaluationContext(scene, q, v, 0.0, 1.0, extras)
    states = ground.commit(ctx)[ground.history_key].state
    loaded = states != FREE
    assert loaded.sum() >= 8 and np.all(states[loaded] == (STICK if regime == "stick" else SLIP)), states
    errors = _tangent_errors(scene, ground, q, v, extras)
    assert max(errors) <= 1e-6, errors


def test_commit_keeps_the_deepest_sinkage():
    scene, ground, q, v, extras = _pressed()
    before = extras[ground.history_key].max_sinkage
    z = ground.measurements(EvaluationContext(scene, q, v, 0.0, 1.0, extras))["sinkage"]
    after = ground.commit(EvaluationContext(scene, q, v, 0.0, 1.0, extras))[ground.history_key].max_sinkage
    np.testing.assert_array_equal(after, np.maximum(before, z))
    assert np.any(after > before) and np.any(after == before)  # the loading points deepened, the others kept theirs


# ---- a stiff block pushed on the soil: the Coulomb law --------------------------------------
G = 9.81
BLOCK_SOIL = BekkerSoil(modulus=2e6, exponent=1.5, unloading_stiffness=4e6, damping=6e3)  # the validation case's soil
BLOCK_MU_S, BLOCK_MU_K = 0.5, 0.4
BLOCK_THICKNESS, BLOCK_DENSITY, BLOCK_SIDE = 0.005, 7800.0, 0.1  # a 0.1 m steel plate, 5 mm: 383 Pa
SETTLE = 0.1  # [s] at rest on the soil before the push or the launch
STEP = 2e-3  # [s]; the stick spring's period on this block, 2 pi sqrt(rho h / k_T) = 20 ms, takes 10


def _block(push_ratio=0.0, ramp=0.1):
    """The block on BLOCK_SOIL (default k_T = k_u) under gravity, pushed along +X by push_ratio
    mu_s W, ramped in over `ramp` [s] from SETTLE on. Returns (scene, ground, integrator, q0)."""
    plate = Plate(rectangle_mesh(BLOCK_SIDE, BLOCK_SIDE, 2, 2, "crossed"), SaintVenantKirchhoff(1e9, 0.3), BLOCK_THICKNESS, BLOCK_DENSITY, "gauss6")
    ground = SoftGroundContact(plate_nodes(plate), BLOCK_SOIL, mu_s=BLOCK_MU_S, mu_k=BLOCK_MU_K)
    weight = BLOCK_DENSITY * BLOCK_THICKNESS * G  # per area [Pa]
    push = SurfaceLoad(plate, (push_ratio * BLOCK_MU_S * weight, 0.0, 0.0), time_function=lambda t: min(max((t - SETTLE) / ramp, 0.0), 1.0))
    scene = Scene([plate], [Gravity([plate], (0.0, 0.0, -G)), push, ground])
    q0 = np.zeros((plate.mesh.n_nodes, 9))
    q0[:, 0:2] = plate.mesh.nodes
    q0[:, 2] = 0.5 * BLOCK_THICKNESS - (weight / BLOCK_SOIL.modulus) ** (1.0 / BLOCK_SOIL.exponent)  # at the sinkage that carries it
    q0[:, 3] = q0[:, 7] = 1.0
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=STEP, h_min=STEP * 1e-4, rtol=1e-6, atol=1e-8))
    return scene, ground, ga, q0.ravel()


def _run(ga, ground, state, t_end):
    """Advance to t_end; returns (final state, rows (S, 5): t, mean x [m], mean x_dot [m/s], number
    of sticking and of slipping points)."""
    rows = []

    def record(s):
        states = s.extras[ground.history_key].state
        rows.append((s.t, s.q[0::9].mean(), s.v[0::9].mean(), np.sum(states == STICK), np.sum(states == SLIP)))

    return ga.advance(state, t_end, on_step=record), np.array(rows)


def _settled(ga, q0):
    return ga.advance(ga.initial_state(q=q0, h=STEP), SETTLE)


def test_a_block_pushed_below_mu_s_w_sticks():
    """Pushed by 0.95 mu_s W (above mu_k W: only static friction holds it), ramped over 0.1 s and
    held 0.2 s: every point sticks throughout and the block only stretches the stick springs.
    Reference: Coulomb, with the springs' static displacement F / (k_T A); the mean displacement
    over the hold within 5 % of it (the undamped stick spring rings about it), the largest below
    twice it (sliding at (0.95 mu_s - mu_k) g would cover 15 mm in the hold)."""
    scene, ground, ga, q0 = _block(push_ratio=0.95)
    settled = _settled(ga, q0)
    _, r = _run(ga, ground, settled, SETTLE + 0.3)
    n_points = ground.slaves.n_points
    assert np.all(r[:, 3] == n_points), r[:, 3]
    stretch = 0.95 * BLOCK_MU_S * BLOCK_DENSITY * BLOCK_THICKNESS * G / ground.tangential_stiffness
    moved = r[:, 1] - settled.q[0::9].mean()
    hold = r[:, 0] > SETTLE + 0.1
    assert np.mean(moved[hold]) == pytest.approx(stretch, rel=0.05)
    assert np.max(np.abs(moved)) < 2 * stretch


def test_a_block_pushed_above_mu_s_w_slides_at_f_over_m_minus_g_mu_k():
    """Pushed by 1.05 mu_s W: it breaks free near where the ramp passes mu_s W (SETTLE + 0.1 s /
    1.05) and slides with a = F / m - g mu_k (Coulomb; the friction is mu_k times the soil's force).
    Tolerances: the acceleration, fitted over the full push, 0.1 %; the break-free time within two
    steps; the total friction mu_k W within 0.1 %."""
    scene, ground, ga, q0 = _block(push_ratio=1.05)
    final, r = _run(ga, ground, _settled(ga, q0), SETTLE + 0.3)
    n_points = ground.slaves.n_points
    first_slip = r[np.flatnonzero(r[:, 4] > 0)[0], 0]
    assert first_slip == pytest.approx(SETTLE + 0.1 / 1.05, abs=2 * STEP)
    full = r[:, 0] > SETTLE + 0.12
    assert np.all(r[full, 4] == n_points)
    accel = np.polyfit(r[full, 0], r[full, 2], 1)[0]
    assert accel == pytest.approx((1.05 * BLOCK_MU_S - BLOCK_MU_K) * G, rel=1e-3)
    m = ground.measurements(EvaluationContext(scene, final.q, final.v, final.t, 1.0, final.extras))
    weight = BLOCK_DENSITY * BLOCK_THICKNESS * G * BLOCK_SIDE**2
    assert m["total_friction"][0] == pytest.approx(-BLOCK_MU_K * weight, rel=1e-3)
    assert m["n_slip"] == n_points


def test_a_sliding_block_decelerates_at_g_mu_k_and_stops():
    """Launched at 0.5 m/s after settling: slides with deceleration g mu_k, stops after
    v0 / (g mu_k) = 0.127 s, then sticks (Coulomb). Tolerances: the deceleration, fitted over the
    slide 10 ms clear of its ends, 0.1 %; the distance from 10 ms on (clear of the launch, where
    the unstretched stick springs start the step without friction) v^2 / (2 g mu_k) within 0.5 %
    (the springs' slip stretch mu_k W / (k_T A) = 38 um is 0.14 % of it). After the stop every
    point sticks and the block only rings on the stick springs: released from that stretch s they
    ring at up to omega s = g mu_k sqrt(rho h / k_T) = 12 mm/s, plus at most the g mu_k STEP = 8 mm/s
    the last sliding step leaves."""
    scene, ground, ga, q0 = _block()
    settled = _settled(ga, q0)
    v0 = 0.5
    launched = ga.initial_state(q=settled.q, v=np.tile([v0, 0, 0, 0, 0, 0, 0, 0, 0], ground.slaves.n_points), t=settled.t, extras=settled.extras, h=STEP)
    _, r = _run(ga, ground, launched, SETTLE + 0.25)
    decel, stop = BLOCK_MU_K * G, v0 / (BLOCK_MU_K * G)
    t = r[:, 0] - SETTLE
    sliding = (t > 0.01) & (t < stop - 0.01)
    assert np.all(r[sliding, 4] == ground.slaves.n_points)
    assert -np.polyfit(t[sliding], r[sliding, 2], 1)[0] == pytest.approx(decel, rel=1e-3)
    start = np.flatnonzero(t > 0.01)[0]
    assert r[-1, 1] - r[start, 1] == pytest.approx(r[start, 2] ** 2 / (2 * decel), rel=5e-3)
    rest = t > stop + 0.01
    assert np.all(r[rest, 3] == ground.slaves.n_points)
    ringing = decel * np.sqrt(BLOCK_DENSITY * BLOCK_THICKNESS / ground.tangential_stiffness) + decel * STEP
    assert np.max(np.abs(r[rest, 2])) < ringing


def test_a_snapshot_restores_the_soil_history_exactly():
    """Two runs from a snapshot of the sliding block are bitwise identical and leave the snapshot's
    history as it was; a run from the same state with a fresh history (anchors at the points,
    sticking) differs: the history carries the stick-slip state."""
    scene, ground, ga, q0 = _block()
    start = ga.initial_state(q=q0, v=np.tile([0.3, 0, 0, 0, 0, 0, 0, 0, 0], ground.slaves.n_points), h=STEP)
    snap = ga.advance(start, 0.03)
    kept = snap.extras[ground.history_key]
    saved = {name: np.copy(getattr(kept, name)) for name in ("max_sinkage", "anchor", "state", "normal_force", "friction_force")}
    assert np.all(kept.state == SLIP)
    a = ga.advance(snap, 0.06)
    b = ga.advance(snap, 0.06)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)
    ha, hb = a.extras[ground.history_key], b.extras[ground.history_key]
    for name in saved:
        assert np.array_equal(getattr(ha, name), getattr(hb, name)), name
        assert np.array_equal(getattr(kept, name), saved[name]), name
    fresh = {**snap.extras, **ground.initial_history(EvaluationContext(scene, snap.q, snap.v, snap.t, 1.0, snap.extras))}
    c = ga.advance(replace(snap, extras=fresh), 0.06)
    assert not np.array_equal(a.q, c.q)


def test_friction_changes_per_episode_and_mu_zero_adds_no_horizontal_force():
    """with_friction replaces mu in place (validated like the rigid ground's); at mu 0 the soil
    adds no horizontal force and no horizontal tangent entries (exactly 0)."""
    scene, ground, q, v, extras = _pressed(**FRICTION)
    ground.with_friction(0.3)
    assert (ground.mu_s, ground.mu_k) == (0.3, 0.3)
    with pytest.raises(ValueError, match="mu_k"):
        ground.with_friction(0.3, 0.4)
    rng = np.random.default_rng(5)
    h = extras[ground.history_key]
    extras[ground.history_key] = replace(h, anchor=h.anchor + 1e-3 * rng.standard_normal(h.anchor.shape))
    ctx = EvaluationContext(scene, q, v, 0.0, 1.0, extras)
    for mu, horizontal in ((0.3, True), (0.0, False)):
        ground.with_friction(mu)
        f = np.zeros(scene.n_coordinates)
        [(K, D)] = ground.evaluate(ctx, f, True)
        assert np.any(f[0::9] != 0.0) == horizontal and np.any(f[1::9] != 0.0) == horizontal
        assert np.any(K[:, 0:2, :] != 0.0) == horizontal and np.any(D[:, 0:2, :] != 0.0) == horizontal


@pytest.mark.parametrize("kw, message", [({"mu_s": -0.1}, "mu_s"), ({"mu_s": 0.5, "mu_k": 0.6}, "mu_k"), ({"mu_s": 0.5, "tangential_stiffness": 0.0}, "tangential_stiffness"), ({"tangential_damping": float("inf")}, "tangential_damping")])
def test_bad_friction_raises(kw, message):
    plate = Plate(rectangle_mesh(0.1, 0.1, 1, 1, "crossed"), NeoHookean(5e5), 0.004, 1200.0)
    with pytest.raises(ValueError, match=message):
        SoftGroundContact(plate_nodes(plate), SOIL, **kw)


def test_the_compiled_term_is_the_python_evaluation_bitwise():
    """The sliding block mid-run (every point slipping on the soil, damped): the scene's compiled
    pass (SoilTerm) against its Python loop (SoftGroundContact.evaluate): residual and weighted
    iteration matrix bitwise equal (one kernel, the same scatters in the same order)."""
    _, ground, _, q0 = _block()
    scene = Scene([ground.slaves.body], [Gravity([ground.slaves.body], (0.0, 0.0, -G)), ground])
    assert scene.compiled
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=STEP, h_min=STEP * 1e-4, rtol=1e-6, atol=1e-8))
    start = ga.initial_state(q=q0, v=np.tile([0.3, 0, 0, 0, 0, 0, 0, 0, 0], ground.slaves.n_points), h=STEP)
    state = ga.advance(start, 0.03)
    assert np.all(state.extras[ground.history_key].state == SLIP)
    ctx = EvaluationContext(scene, state.q, state.v, state.t, 1.0, state.extras)
    weights = ga.iteration_weights(STEP)
    for want_tangent in (False, True):
        ours, theirs = scene._evaluate_terms(ctx, want_tangent, weights), scene._evaluate_loop(ctx, want_tangent, weights)
        assert np.array_equal(ours.residual, theirs.residual)
        if want_tangent:
            assert np.array_equal(ours.combined, theirs.combined)


# ---- patches and ruts in the ground ----------------------------------------------------------------
def _flat(patches=None, ruts=None, friction=None):
    """The 0.1 m square plate of _pressed, flat, on SOIL laid over `patches` with `ruts`. Returns
    (scene, ground, at) with at(dx, z) the coordinates of the plate shifted by dx [m] along X and
    sunk z [m] into the surface z = 0 (every point at that sinkage)."""
    plate = Plate(rectangle_mesh(0.1, 0.1, 2, 2, "crossed"), NeoHookean(5e5), 0.004, 1200.0)
    ground = SoftGroundContact(plate_nodes(plate), SOIL, patches=patches, ruts=ruts, **(friction or {}))
    scene = Scene([plate], [ground])

    def at(dx, z):
        q = np.zeros((plate.mesh.n_nodes, 9))
        q[:, 0:2] = plate.mesh.nodes + [dx, 0.0]
        q[:, 3] = q[:, 7] = 1.0
        q[:, 2] = 0.002 - z  # the face (offset h / 2) z below the surface
        return q.ravel()

    return scene, ground, at


def _vertical(scene, ground, q, extras):
    """(P,) the soil's vertical force on each point at q [N] (statics)."""
    f = np.zeros(scene.n_coordinates)
    ground.evaluate(EvaluationContext(scene, q, None, 0.0, 1.0, extras), f, False)
    return f[ground.coupling(scene)[0][:, 2]]


def test_only_the_patches_carry_and_a_point_takes_a_new_patch_from_the_next_step():
    """Soil over x < 0.05 m only (level 0) and over x >= 0.05 m at level +1 mm, a stiffer soil:
    the points at x < 0.05 m feel the first soil at their sinkage, the others the second at 1 mm
    more (reference: the law, round-off 1e-12); moved across the boundary within a step, a point
    keeps its patch of the last converged step; committed, it takes the other. With no patch at
    all the soil adds nothing."""
    stiff = BekkerSoil(modulus=4e6, exponent=1.5, unloading_stiffness=8e6)
    scene, ground, at = _flat((SoilPatch(x_max=0.05), SoilPatch(x_min=0.05, level=0.001, soil=stiff)))
    q = at(0.0, 0.002)
    extras = scene.with_history(EvaluationContext(scene, q))
    area = ground.slaves.areas
    left = ground.slaves.body.mesh.nodes[:, 0] < 0.05
    expected = np.where(left, SOIL.modulus * 0.002**1.5, stiff.modulus * 0.003**1.5) * area
    np.testing.assert_allclose(_vertical(scene, ground, q, extras), expected, rtol=1e-12)
    moved = at(0.03, 0.002)  # the middle column crosses to x = 0.08, the left one to 0.03
    crossing = (~left) ^ (ground.slaves.body.mesh.nodes[:, 0] + 0.03 >= 0.05)
    assert crossing.any()
    np.testing.assert_allclose(_vertical(scene, ground, moved, extras), expected, rtol=1e-12)  # held over the step
    committed = {**extras, **ground.commit(EvaluationContext(scene, moved, None, 0.0, 1.0, extras))}
    now = np.where(ground.slaves.body.mesh.nodes[:, 0] + 0.03 < 0.05, SOIL.modulus * 0.002**1.5, stiff.modulus * 0.003**1.5) * area
    np.testing.assert_allclose(_vertical(scene, ground, moved, committed), now, rtol=1e-12)
    ground.set_patches(())
    bare = scene.with_history(EvaluationContext(scene, q))
    assert not np.any(_vertical(scene, ground, q, bare)) and not ground.has_soil


def test_a_rut_stays_in_the_ground_where_it_was_pressed():
    """The plate pressed 4 mm at x = 0, moved 0.2 m along X and pressed 3 mm there, then brought
    back and pressed 3.9 mm. With a RutGrid the ground keeps the ruts: at 0.2 m the 3.9 mm press
    loads fresh soil past its 3 mm rut along k z^n; back at 0 it meets the 4 mm rut's unloading
    branch k 4^n - k_u (4 - 3.9 mm). With the points keeping their own deepest sinkage (no grid)
    the plate carries its 4 mm everywhere: unloading at 0.2 m too. Reference: the law (module
    docstring), round-off 1e-12. The snapshot of the first history keeps its ruts (no in-place change)."""
    k, n, ku = SOIL.modulus, SOIL.exponent, SOIL.unloading_stiffness
    loading, unloading = k * 0.0039**n, k * 0.004**n - ku * 0.0001
    assert 0.0 < unloading < 0.5 * loading  # the two branches differ by more than a factor of 2
    for grid, at_far in ((RutGrid(-0.05, 0.35, -0.05, 0.15, cell=0.002), loading), (None, unloading)):
        scene, ground, at = _flat(ruts=grid)
        area = ground.slaves.areas
        first = scene.with_history(EvaluationContext(scene, at(0.0, 0.004)))
        kept = None if grid is None else first[ground.history_key].ruts.copy()
        far = {**first, **ground.commit(EvaluationContext(scene, at(0.2, 0.003), None, 0.0, 1.0, first))}
        np.testing.assert_allclose(_vertical(scene, ground, at(0.2, 0.0039), far), at_far * area, rtol=1e-12)
        back = {**far, **ground.commit(EvaluationContext(scene, at(0.0, 0.0039), None, 0.0, 1.0, far))}
        np.testing.assert_allclose(_vertical(scene, ground, at(0.0, 0.0039), back), unloading * area, rtol=1e-12)
        if grid is not None:
            ruts = back[ground.history_key].ruts
            assert ruts.max() == 0.004 and np.array_equal(first[ground.history_key].ruts, kept)
            np.testing.assert_array_equal(grid.depth(ruts, np.array([[0.25, 0.05], [0.05, 0.05], [0.15, 0.05]])), [0.003, 0.004, 0.0])


def test_bad_patches_and_grids_raise():
    with pytest.raises(ValueError, match="x_min < x_max"):
        SoilPatch(x_min=0.1, x_max=0.0)
    with pytest.raises(ValueError, match="level"):
        SoilPatch(level=float("inf"))
    with pytest.raises(ValueError, match="mu_k"):
        SoilPatch(mu_s=0.2, mu_k=0.3)
    with pytest.raises(ValueError, match="cell"):
        RutGrid(0.0, 1.0, 0.0, 1.0, cell=0.0)
    with pytest.raises(ValueError, match="too fine"):
        RutGrid(0.0, 10.0, 0.0, 10.0, cell=1e-4)
    plate = Plate(rectangle_mesh(0.1, 0.1, 1, 1, "crossed"), NeoHookean(5e5), 0.004, 1200.0)
    with pytest.raises(TypeError, match="SoilPatch"):
        SoftGroundContact(plate_nodes(plate), SOIL, patches=[(0.0, 1.0)])


def test_a_snapshot_restores_the_ruts_exactly():
    """The block sliding at 0.3 m/s over a soil patch that keeps its ruts in the ground: two runs
    from a snapshot are bitwise identical, their ruts too, and the snapshot's ruts are as they were
    (the grid is a new array every step); the block has ploughed a rut along its path."""
    plate = Plate(rectangle_mesh(BLOCK_SIDE, BLOCK_SIDE, 2, 2, "crossed"), SaintVenantKirchhoff(1e9, 0.3), BLOCK_THICKNESS, BLOCK_DENSITY, "gauss6")
    grid = RutGrid(-0.05, 0.3, -0.05, 0.15, cell=0.005)
    ground = SoftGroundContact(plate_nodes(plate), BLOCK_SOIL, mu_s=BLOCK_MU_S, mu_k=BLOCK_MU_K, patches=(SoilPatch(x_min=-0.05, x_max=0.3),), ruts=grid)
    scene = Scene([plate], [Gravity([plate], (0.0, 0.0, -G)), ground])
    q0 = np.zeros((plate.mesh.n_nodes, 9))
    q0[:, 0:2] = plate.mesh.nodes
    q0[:, 2] = 0.5 * BLOCK_THICKNESS - (BLOCK_DENSITY * BLOCK_THICKNESS * G / BLOCK_SOIL.modulus) ** (1.0 / BLOCK_SOIL.exponent)
    q0[:, 3] = q0[:, 7] = 1.0
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=STEP, h_min=STEP * 1e-4, rtol=1e-6, atol=1e-8))
    start = ga.initial_state(q=q0.ravel(), v=np.tile([0.3, 0, 0, 0, 0, 0, 0, 0, 0], ground.slaves.n_points), h=STEP)
    snap = ga.advance(start, 0.03)
    kept = snap.extras[ground.history_key].ruts.copy()
    a, b = ga.advance(snap, 0.06), ga.advance(snap, 0.06)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.extras[ground.history_key].ruts, b.extras[ground.history_key].ruts)
    assert np.array_equal(snap.extras[ground.history_key].ruts, kept)
    ruts = a.extras[ground.history_key].ruts
    assert np.count_nonzero(ruts) > np.count_nonzero(kept) > 0  # the rut grows along the path
