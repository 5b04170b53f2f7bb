"""Ground contact: the point law, tangents against finite differences, slave sets, history.

References: the formulas of docs/formulation.md, eqs. (7.1)-(7.5) (penalty, return map, consistent tangent) and
central finite differences of the forces for the tangents.
"""

from dataclasses import replace

import numpy as np
import pytest

from physics.bodies.plate import Plate
from physics.bodies.reference_node import PointMass, ReferenceNode
from physics.effects.base import EvaluationContext
from physics.effects.contact import ContactHistory, GroundContact, Plane, body_points, nodal_areas, plate_edge_midpoints, plate_nodes
from physics.effects.friction import FREE, SLIP, STICK
from physics.effects.loads import Gravity
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene


def _plate(nx=3, ny=2):
    return Plate(rectangle_mesh(0.2, 0.1, nx, ny, "crossed"), NeoHookean(5e5), 0.002, 1200.0, "gauss3")


def _assembled_tangent(scene, contact, ctx):
    """Dense (n, n) -df/dq and -df/dv of one contact effect from its blocks."""
    n = scene.n_coordinates
    K = np.zeros((n, n))
    D = np.zeros((n, n))
    for dofs, (Kb, Db) in zip(contact.coupling(scene), contact.evaluate(ctx, np.zeros(scene.n_coordinates), True)):
        for p in range(dofs.shape[0]):
            K[np.ix_(dofs[p], dofs[p])] += Kb[p]
            if Db is not None:
                D[np.ix_(dofs[p], dofs[p])] += Db[p]
    return K, D


def _force(contact, scene, q, v, extras):
    f = np.zeros(scene.n_coordinates)
    contact.evaluate(EvaluationContext(scene, q, v, 0.3, 1.0, extras), f, False)
    return f


@pytest.mark.parametrize("regime", ["stick", "slip"])
def test_tangent_matches_finite_differences(regime):
    """Consistent tangent vs central FD of the force, error <= 1e-6 of the largest entry (FD steps
    1e-9 m and 1e-5 m/s: the forces are O(10 N), so round-off stays below 1e-7 of the entries)."""
    plate = _plate()
    slaves = [plate_nodes(plate), plate_edge_midpoints(plate)]
    contact = GroundContact(Plane(velocity=(0.1, 0.05, 0.0)), slaves, 1e7, 5e6, mu_s=0.8, mu_k=0.5, normal_damping=300.0, tangential_damping=200.0)
    scene = Scene([plate], [contact])
    rng = np.random.default_rng(3)
    q = scene.reference.copy()
    q[2::9] = -0.0005 + 0.0003 * rng.standard_normal(q[2::9].shape)  # nodes 0.5 mm into the ground (face at -1.5 mm)
    v = 0.01 * rng.standard_normal(q.shape)
    extras = scene.with_history(EvaluationContext(scene, q, v, 0.3))
    h = extras[contact.history_key]
    # Anchors displaced tangentially: small offsets stick, large ones slip.
    shift = (1e-7 if regime == "stick" else 3e-2) * rng.standard_normal(h.anchor.shape)
    shift[:, 2] = 0.0
    extras[contact.history_key] = replace(h, anchor=h.anchor + shift, state=np.full_like(h.state, STICK))
    ctx = EvaluationContext(scene, q, v, 0.3, 1.0, extras)
    f = np.zeros(scene.n_coordinates)
    contact.evaluate(ctx, f, False)
    states = np.concatenate([contact._run(ctx, extras[contact.history_key], False, None)[0]])
    assert np.sum(states == (STICK if regime == "stick" else SLIP)) >= 5, states
    K, D = _assembled_tangent(scene, contact, ctx)
    eps = 1e-9
    active = np.flatnonzero(np.abs(K).sum(axis=0) > 0)
    for j in active[:: max(1, active.size // 40)]:
        dq = np.zeros_like(q)
        dq[j] = eps
        fd_q = -(_force(contact, scene, q + dq, v, extras) - _force(contact, scene, q - dq, v, extras)) / (2 * eps)
        dv = dq * (1e-5 / eps)
        fd_v = -(_force(contact, scene, q, v + dv, extras) - _force(contact, scene, q, v - dv, extras)) / 2e-5
        scale = np.abs(K).max()
        assert np.abs(fd_q - K[:, j]).max() <= 1e-6 * scale, j
        assert np.abs(fd_v - D[:, j]).max() <= 1e-6 * np.abs(D).max(), j


def test_point_law_never_pulls_and_caps_friction():
    """No normal force out of contact or when the damping would pull; |f_T| <= mu f_N exactly."""
    body = PointMass(1.0, position=(0.0, 0.0, -1e-4))
    contact = GroundContact(Plane(), body_points(body, None, 0.01), 1e7, mu_s=0.5, normal_damping=1e5)
    scene = Scene([body], [contact])
    extras = scene.with_history(EvaluationContext(scene, scene.reference.copy()))
    # Separating fast: the damping term exceeds the spring: no force at all.
    f = _force(contact, scene, np.array([0.0, 0.0, -1e-4]), np.array([0.0, 0.0, 1.0]), extras)
    assert np.all(f == 0.0)
    # Above the ground: nothing.
    f = _force(contact, scene, np.array([0.0, 0.0, 1e-4]), np.zeros(3), extras)
    assert np.all(f == 0.0)
    # Far from the anchor: sliding, friction exactly mu times the normal force (rel 1e-14).
    f = _force(contact, scene, np.array([0.3, 0.1, -1e-4]), np.zeros(3), extras)
    assert f[2] == pytest.approx(1e7 * 0.01 * 1e-4, rel=1e-14)
    assert np.hypot(f[0], f[1]) == pytest.approx(0.5 * f[2], rel=1e-14)
    assert np.dot(f[:2], [0.3, 0.1]) < 0  # opposes the displacement from the anchor


def test_nodal_areas_sum_to_the_plate_area_and_edge_points_keep_it():
    plate = _plate(4, 3)
    area = nodal_areas(plate.mesh)
    assert area.sum() == pytest.approx(plate.mesh.total_area, rel=1e-13)
    edges = plate_edge_midpoints(plate)
    # Each boundary node gives a quarter of its area to each of its two boundary edges.
    assert edges.areas.sum() == pytest.approx(0.5 * area[np.unique(plate.mesh.boundary_edges())].sum(), rel=1e-13)
    # Midpoints of a flat reference plate lie midway between the edge's nodes (exact interpolation).
    q = plate.reference_coordinates()
    x = np.einsum("pb,pbc->pc", edges.weights, q[edges.blocks[:, :, None] + np.arange(3)])
    ends = plate.mesh.nodes[plate.mesh.boundary_edges()]
    assert np.allclose(x[:, :2], ends.mean(axis=1), atol=1e-14)


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="tangentially"):
        Plane(velocity=(0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="normal"):
        Plane(normal=(0.0, 0.0, 0.0))
    body = PointMass(1.0)
    with pytest.raises(ValueError, match="mu_k"):
        GroundContact(Plane(), body_points(body, None, 0.01), mu_s=0.3, mu_k=0.5)
    with pytest.raises(ValueError, match="normal_stiffness"):
        GroundContact(Plane(), body_points(body, None, 0.01), normal_stiffness=-1.0)
    with pytest.raises(ValueError, match="area"):
        body_points(body, None, 0.0)
    node = ReferenceNode("gradient-deficient", mass=1.0, inertia=np.diag([1e-3, 1e-3, 2e-3]))
    with pytest.raises(ValueError, match="u3"):
        body_points(node, [[0.0, 0.0, 0.1]], 0.01)


def _dropped_plate_scene(mu=0.6):
    plate = _plate(4, 2)
    contact = GroundContact(Plane(), plate_nodes(plate), 1e7, mu_s=mu, normal_damping=50.0)
    return Scene([plate], [Gravity([plate]), contact]), plate, contact


def test_snapshot_restores_contact_history_exactly():
    """Integrating from a snapshot twice gives bitwise-identical states (history in the state)."""
    scene, plate, contact = _dropped_plate_scene()
    q = scene.reference.copy()
    q[2::9] += 0.0005  # flat, 0.5 mm above the face contact
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-7))
    state = ga.initial_state(q=q, v=np.tile([0.05, 0, -0.05, 0, 0, 0, 0, 0, 0], plate.mesh.n_nodes), h=1e-3)
    state = ga.advance(state, 0.05)
    snap = state
    a = GeneralizedAlpha(scene, ga.settings).advance(snap, 0.1)
    b = GeneralizedAlpha(scene, ga.settings).advance(snap, 0.1)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)
    ha, hb = a.extras[contact.history_key], b.extras[contact.history_key]
    assert np.array_equal(ha.anchor, hb.anchor) and np.array_equal(ha.state, hb.state)
    # The snapshot's own history was not modified by either run.
    assert snap.extras[contact.history_key].t == pytest.approx(0.05)


def test_measurements_totals_match_points():
    scene, plate, contact = _dropped_plate_scene()
    q = scene.reference.copy()
    q[2::9] = 0.0  # mid-surface on the ground: every face 1 mm deep
    extras = scene.with_history(EvaluationContext(scene, q))
    m = scene.measurements(EvaluationContext(scene, q, None, 0.0, 1.0, extras))
    assert m["ground/n_contact"] == plate.mesh.n_nodes
    assert m["ground/total_normal"] == pytest.approx(1e7 * 0.001 * plate.mesh.total_area, rel=1e-12)
    assert m["ground/contact_area"] == pytest.approx(plate.mesh.total_area, rel=1e-12)
    assert np.allclose(m["ground/total_friction"], 0.0)
    assert isinstance(extras[contact.history_key], ContactHistory)
    assert np.all(extras[contact.history_key].state != FREE)


# ---- stick recovery: a body that stops stays at its stop ------------------------------------------
def test_a_stopped_body_rests_at_its_coulomb_stop():
    """The incline slider (1 kg, 15 deg, mu 0.6, launched up at 2.5 m/s; default k_T, h = 1 ms,
    critical dampers) against the exact Coulomb stop 0.3800 m up the slope (s = v^2 / (2 g
    (sin + mu cos))): at rest 1 s after the stop within 1 um with the default stick recovery;
    without it the stick spring's reloading leaves it (mu f_N + m g sin) / k_T = 82 um lower."""
    from physics.validation.cases.contact import stop_accuracy

    on = stop_accuracy()
    assert abs(on["final_error"]) <= 1e-6
    assert abs(on["final_error"] - on["interpolated_stop_error"]) <= 1e-8  # it rests where its velocity reversed
    off = stop_accuracy(stick_recovery=0.0)
    assert off["final_error"] == pytest.approx(-82.25e-6, abs=0.05e-6)


def test_stick_recovery_gain_scales_with_the_mass():
    """beta = kappa c_T h / m keeps the recovery stable for a heavier point (a fixed beta of 0.05
    diverges for 100 kg at h = 1 ms): 2 s after the stop the 100 kg slider rests within 1 um of
    the exact stop (without recovery: 8.2 mm lower)."""
    from physics.validation.cases.contact import stop_accuracy

    r = stop_accuracy(mass=100.0, t_end=2.3)
    assert abs(r["final_error"]) <= 1e-6


def _undamped_slider(recovery):
    from physics.validation.cases.contact import AREA, MASS, PENALTY, SLOPE, SPEED

    plane = Plane.incline(SLOPE)
    a = np.radians(SLOPE)
    tangent = np.array([np.cos(a), 0.0, np.sin(a)])
    start = -MASS * 9.81 * np.cos(a) / (PENALTY * AREA) * np.asarray(plane.normal)
    body = PointMass(MASS, position=tuple(start))
    contact = GroundContact(plane, body_points(body, None, AREA), PENALTY, mu_s=0.6, normal_damping=2.0 * np.sqrt(PENALTY * AREA * MASS) / AREA, stick_recovery=recovery)
    scene = Scene([body], [Gravity([body]), contact])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-7))
    return ga.advance(ga.initial_state(v=SPEED * tangent, h=1e-3), 0.5), contact


def test_without_a_tangential_damper_there_is_no_recovery():
    """The recovery's gain is kappa c_T h / m: with c_T = 0 it is off, and the contact is the plain
    stick spring bitwise (the fin's contact has no dampers)."""
    a, contact = _undamped_slider(0.25)
    b, _ = _undamped_slider(0.0)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)
    ha, hb = a.extras[contact.history_key], b.extras[contact.history_key]
    assert np.array_equal(ha.anchor, hb.anchor) and ha.stick_point is None


def test_stick_recovery_history_restores_from_a_snapshot():
    """The stops live in the contact history: two runs from one snapshot taken after the stop
    are bitwise equal, and the snapshot's stop is the one the point keeps."""
    from physics.validation.cases.contact import AREA, MASS, PENALTY, SLOPE, SPEED, _critical

    plane = Plane.incline(SLOPE)
    a = np.radians(SLOPE)
    tangent = np.array([np.cos(a), 0.0, np.sin(a)])
    body = PointMass(MASS, position=tuple(-MASS * 9.81 * np.cos(a) / (PENALTY * AREA) * np.asarray(plane.normal)))
    c = _critical(MASS, AREA)
    contact = GroundContact(plane, body_points(body, None, AREA), PENALTY, mu_s=0.6, normal_damping=c, tangential_damping=c)
    scene = Scene([body], [Gravity([body]), contact])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-7))
    snap = ga.advance(ga.initial_state(v=SPEED * tangent, h=1e-3), 0.31)  # 6 ms after the stop
    h = snap.extras[contact.history_key]
    assert h.state[0] == STICK and h.stick_fixed[0]
    runs = [GeneralizedAlpha(scene, ga.settings).advance(snap, 0.6) for _ in range(2)]
    assert np.array_equal(runs[0].q, runs[1].q) and np.array_equal(runs[0].v, runs[1].v)
    for key in ("anchor", "stick_point", "stick_fixed", "position", "velocity"):
        assert np.array_equal(getattr(runs[0].extras[contact.history_key], key), getattr(runs[1].extras[contact.history_key], key)), key
    assert np.array_equal(runs[0].extras[contact.history_key].stick_point, h.stick_point)


def test_stick_recovery_must_be_a_gain_in_0_1():
    body = PointMass(1.0)
    for bad in (-0.1, 1.5, True, float("nan"), "0.2"):
        with pytest.raises(ValueError, match="stick_recovery"):
            GroundContact(Plane(), body_points(body, None, 0.01), stick_recovery=bad)
