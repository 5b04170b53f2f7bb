"""The resistive water effect (physics.effects.fluid): bad input, a dry plate, buoyancy, and a
plate sinking to its terminal speed under the integrator. The closed-form drags, the tangent
against finite differences and the swimming fin are validation cases (drag-plate-translation,
drag-plate-rotation, drag-tangent, swimming-sanity)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.fluid import ResistiveDrag, Water
from physics.effects.loads import Gravity
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene

L, B, H, RHO_PLATE = 0.2, 0.1, 0.002, 1200.0


def _plate():
    return Plate(rectangle_mesh(L, B, 4, 2, pattern="crossed"), NeoHookean(5e5), H, RHO_PLATE)


def _flat(plate):
    q = np.zeros((plate.mesh.n_nodes, 9))
    q[:, 0:2] = plate.mesh.nodes
    q[:, 3] = q[:, 7] = 1.0
    return q.ravel()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda p: ResistiveDrag(p, {"density": 1000}), "Water"),
        (lambda p: ResistiveDrag(p, Water(), normal_coefficient=0.0), "normal_coefficient"),
        (lambda p: ResistiveDrag(p, Water(), tangential_coefficient=-1.0), "tangential_coefficient"),
        (lambda p: Water(density=-1.0), "density"),
        (lambda p: Water(level=float("nan")), "level"),
        (lambda p: Water(current=(1.0, 0.0)), "current"),
        (lambda p: ResistiveDrag(p, Water(), added_mass=-1.0), "added_mass"),
        (lambda p: ResistiveDrag(p, Water(), added_mass=float("inf")), "added_mass"),
    ],
)
def test_bad_input_raises_clear_errors(make, message):
    with pytest.raises((TypeError, ValueError), match=message):
        make(_plate())


def test_a_plate_above_the_level_feels_nothing():
    plate = _plate()
    scene = Scene([plate])
    drag = ResistiveDrag(plate, Water(level=-0.01), buoyancy=True)
    q = _flat(plate)
    v = np.random.default_rng(0).uniform(-1, 1, q.size)
    f = np.zeros(scene.n_coordinates)
    [(K, D)] = drag.evaluate(EvaluationContext(scene, q, v), f, True)
    assert not f.any() and not K.any() and not D.any()
    assert drag.measurements(EvaluationContext(scene, q, v))["wetted_fraction"] == 0.0


def test_buoyancy_of_a_submerged_plate_at_rest_is_the_displaced_weight():
    plate = _plate()
    scene = Scene([plate])
    drag = ResistiveDrag(plate, Water(density=1000.0, gravity=9.81), buoyancy=True)
    force = drag.measurements(EvaluationContext(scene, _flat(plate), np.zeros(plate.n_coordinates)))["force"]
    # Archimedes: rho g h A upward; exact for the flat plate (round-off tolerance 1e-12 relative).
    np.testing.assert_allclose(force, [0.0, 0.0, 1000.0 * 9.81 * H * L * B], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_a_plate_sinks_flat_at_its_terminal_speed():
    # Falling flat (a rigid translation), the plate settles where 1/2 rho C_n v^2 A = m g - buoyancy:
    # v = sqrt(2 (rho_p - rho_w) g h / (rho_w C_n)) = 0.0626 m/s. Tolerance 0.5 % (the integrator's
    # Newton tolerance and the 3 s approach: the speed's e-folding time is ~0.1 s).
    plate = _plate()
    water = Water(density=1000.0, gravity=9.81)
    scene = Scene([plate], [Gravity([plate], (0.0, 0.0, -9.81)), ResistiveDrag(plate, water, normal_coefficient=2.0, buoyancy=True)])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=5e-3, h_min=1e-6))
    state = ga.advance(ga.initial_state(q=_flat(plate), h=5e-3), 3.0)
    vz = state.v.reshape(-1, 9)[:, 2]
    terminal = math.sqrt(2.0 * (RHO_PLATE - 1000.0) * 9.81 * H / (1000.0 * 2.0))
    assert np.all(np.abs(-vz / terminal - 1.0) < 5e-3)


# ---- a free surface that is not z = level (Water.up) -------------------------------------------
def _rotation_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@pytest.mark.parametrize("up", [(0.0, 0.0, 0.0), (0.0, 0.0, float("nan")), (1.0, 0.0)])
def test_a_bad_up_direction_raises(up):
    with pytest.raises(ValueError, match="up must be a finite, nonzero 3-vector"):
        Water(up=up)


def test_up_is_normalised_and_the_default_is_the_vertical():
    # Exact: (0, 0, 2) / 2 and 3-4-5 are exactly representable.
    assert Water().up == (0.0, 0.0, 1.0) and Water().vertical
    assert Water(up=(0.0, 0.0, 2.0)).vertical
    assert Water(up=(3.0, 0.0, 4.0)).up == (0.6, 0.0, 0.8) and not Water(up=(3.0, 0.0, 4.0)).vertical


def test_a_tilted_surface_wets_the_points_below_it():
    # The flat plate z = 0 spans x in [0, 0.2] in four element columns; the surface up . x = level
    # with up = (sin a, 0, cos a) and level = 0.1 sin a crosses the plate at x = 0.1, an element
    # edge: exactly the half x < 0.1 is wetted (the share of the quadrature weights: round-off,
    # 1e-12). Vertical water at the same level (0.1 sin a > 0) wets all of it.
    plate = _plate()
    scene = Scene([plate])
    a = math.radians(20.0)
    ctx = EvaluationContext(scene, _flat(plate), np.zeros(plate.n_coordinates))
    tilted = ResistiveDrag(plate, Water(level=0.1 * math.sin(a), up=(math.sin(a), 0.0, math.cos(a))), buoyancy=True)
    assert tilted.measurements(ctx)["wetted_fraction"] == pytest.approx(0.5, abs=1e-12)
    vertical = ResistiveDrag(plate, Water(level=0.1 * math.sin(a)), buoyancy=True)
    assert vertical.measurements(ctx)["wetted_fraction"] == 1.0


def test_buoyancy_acts_along_up():
    # Archimedes along the world's up: rho g h A (sin a, 0, cos a) for the submerged flat plate at
    # rest (no drag at rest); tolerance 1e-12 relative (round-off).
    plate = _plate()
    scene = Scene([plate])
    a = math.radians(15.0)
    drag = ResistiveDrag(plate, Water(up=(math.sin(a), 0.0, math.cos(a))), buoyancy=True)
    force = drag.measurements(EvaluationContext(scene, _flat(plate), np.zeros(plate.n_coordinates)))["force"]
    np.testing.assert_allclose(force, 1000.0 * 9.81 * H * L * B * np.array([math.sin(a), 0.0, math.cos(a)]), rtol=1e-12, atol=1e-15)


def test_a_tilted_frame_gives_the_rotated_forces_of_the_vertical_one():
    # One scene seen from two frames: frame W is the world's (up = +Z), frame T is tilted by R
    # (x_W = R x_T), its up R^T e_z. The same bent, moving plate, partly submerged, with a current,
    # must feel the same force: Q_W = R Q_T per node slot (the generalised forces of positions and
    # slopes transform as vectors), the same wetted share. Reference: frame invariance of the drag
    # law; tolerance 1e-12 of the largest force (round-off of the rotations).
    plate = _plate()
    scene = Scene([plate])
    rng = np.random.default_rng(7)
    nodes = plate.mesh.nodes
    q_t = np.zeros((nodes.shape[0], 9))
    q_t[:, 0:2] = nodes
    q_t[:, 2] = 0.05 * nodes[:, 0] ** 2 / L
    q_t[:, 3] = 1.0
    q_t[:, 5] = 0.1 * nodes[:, 0] / L
    q_t[:, 7] = 1.0
    q_t += 1e-3 * rng.standard_normal(q_t.shape)
    v_t = rng.uniform(-0.5, 0.5, q_t.shape)
    R = _rotation_y(math.radians(25.0))
    current_t = np.array([0.1, -0.05, 0.02])
    level = -0.04  # the plate spans world heights -0.085 to 0.01 m: the surface crosses it
    up_t = R.T @ np.array([0.0, 0.0, 1.0])

    def rotate(x):  # (n, 9) node coordinates, each 3-block rotated by R
        return (x.reshape(-1, 3, 3) @ R.T).reshape(-1, 9)

    tilted = ResistiveDrag(plate, Water(level=level, current=tuple(current_t), up=tuple(up_t)), 2.0, 0.05, buoyancy=True)
    world = ResistiveDrag(plate, Water(level=level, current=tuple(R @ current_t)), 2.0, 0.05, buoyancy=True)
    ctx_t = EvaluationContext(scene, q_t.ravel(), v_t.ravel())
    ctx_w = EvaluationContext(scene, rotate(q_t).ravel(), rotate(v_t).ravel())
    f_t, f_w = np.zeros(scene.n_coordinates), np.zeros(scene.n_coordinates)
    tilted.evaluate(ctx_t, f_t, False)
    world.evaluate(ctx_w, f_w, False)
    wet = tilted.measurements(ctx_t)["wetted_fraction"]
    assert 0.2 < wet < 0.8  # the surface crosses the plate
    assert world.measurements(ctx_w)["wetted_fraction"] == wet
    np.testing.assert_allclose(rotate(f_t.reshape(-1, 9)).ravel(), f_w, rtol=0.0, atol=1e-12 * np.abs(f_w).max())


def test_the_tangent_with_a_tilted_surface_matches_finite_differences():
    # As the drag-tangent validation case, with the surface tilted: -dQ/dq and -dQ/dv against
    # central differences (step 1e-6); tolerance 1e-6 of the largest entry (the case measures
    # ~1e-9 for the vertical surface).
    plate = _plate()
    scene = Scene([plate])
    a = math.radians(10.0)
    drag = ResistiveDrag(plate, Water(level=0.01, current=(0.1, 0.0, -0.05), up=(math.sin(a), 0.0, math.cos(a))), 2.0, 0.05, buoyancy=True)
    rng = np.random.default_rng(5)
    q = _flat(plate).reshape(-1, 9)
    q[:, 2] = 0.04 * plate.mesh.nodes[:, 0] / L
    q = q.ravel() + 1e-4 * rng.standard_normal(q.size)
    v = rng.uniform(-0.5, 0.5, q.size)
    [(K, D)] = drag.evaluate(EvaluationContext(scene, q, v), np.zeros(scene.n_coordinates), True)
    assert 0.0 < drag.measurements(EvaluationContext(scene, q, v))["wetted_fraction"] < 1.0
    dofs = drag.coupling(scene)[0]
    E = dofs.shape[0]
    e, ed = q[dofs].reshape(E, 9, 3), v[dofs].reshape(E, 9, 3)
    for block, vary_q in ((K, True), (D, False)):
        fd = np.empty_like(block)
        for k in range(27):
            slot, c = divmod(k, 3)
            base = e if vary_q else ed
            plus, minus = base.copy(), base.copy()
            plus[:, slot, c] += 1e-6
            minus[:, slot, c] -= 1e-6
            Qp = drag.element_forces(plus, ed) if vary_q else drag.element_forces(e, plus)
            Qm = drag.element_forces(minus, ed) if vary_q else drag.element_forces(e, minus)
            fd[:, :, k] = -(Qp - Qm) / 2e-6
        assert np.abs(fd - block).max() < 1e-6 * np.abs(block).max()


# ---- added mass ---------------------------------------------------------------------------------
M_A = 40.0  # [kg/m^2]


def _kinetic(blocks, dofs, v):
    """v^T M v of (E, 27, 27) blocks on (E, 27) coordinates."""
    ve = v[dofs]
    return float(np.einsum("ei,eij,ej->", ve, blocks, ve))


def test_added_mass_is_the_water_moving_with_the_normal_motion():
    """On the flat plate (normal e_z): a translation normal to it carries m_a A, one along it
    nothing, an oblique one the normal share; with the level across the plate only the wetted
    quadrature points count. Reference: m_a |U . n|^2 A (the blocks integrate exactly: the
    plate's shape functions sum to one); tolerance 1e-12 relative."""
    plate = _plate()
    scene = Scene([plate])
    q = _flat(plate)
    dofs = plate.element_coordinates
    for level, share in ((math.inf, 1.0), (-0.01, 0.0)):
        drag = ResistiveDrag(plate, Water(level=level), added_mass=M_A)
        [M] = drag.mass_blocks(EvaluationContext(scene, q))
        for U, normal in (((0.0, 0.0, 1.0), 1.0), ((1.0, 0.0, 0.0), 0.0), ((0.6, 0.0, 0.8), 0.8)):
            v = np.zeros((plate.mesh.n_nodes, 9))
            v[:, 0:3] = U
            assert _kinetic(M, dofs, v.ravel()) == pytest.approx(share * M_A * L * B * normal**2, rel=1e-12, abs=1e-12)
    # Tilted about Y by 30 deg: the normal turns with it, so a vertical translation carries cos^2.
    c, s_ = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    tilted = np.zeros((plate.mesh.n_nodes, 9))
    tilted[:, 0], tilted[:, 1], tilted[:, 2] = c * plate.mesh.nodes[:, 0], plate.mesh.nodes[:, 1], s_ * plate.mesh.nodes[:, 0]
    tilted[:, 3:6], tilted[:, 7] = (c, 0.0, s_), 1.0
    [M] = ResistiveDrag(plate, Water(), added_mass=M_A).mass_blocks(EvaluationContext(scene, tilted.ravel()))
    v = np.zeros((plate.mesh.n_nodes, 9))
    v[:, 2] = 1.0
    assert _kinetic(M, dofs, v.ravel()) == pytest.approx(M_A * L * B * c**2, rel=1e-12)


def test_a_scene_without_added_mass_keeps_its_constant_mass():
    """Drag without added mass adds no inertia: the scene has no mass effects, so its mass is
    never refreshed, and an integrator's steps are those of before (the dry and plain-drag paths
    are unchanged)."""
    plate = _plate()
    plain = Scene([plate], [ResistiveDrag(plate, Water())])
    assert plain.mass_effects == [] and not plain.refresh_mass(EvaluationContext(plain, _flat(plate)))
    heavy = Scene([plate], [ResistiveDrag(plate, Water(), added_mass=M_A)])
    assert len(heavy.mass_effects) == 1
    before = heavy.mass_data.copy()
    assert heavy.refresh_mass(EvaluationContext(heavy, _flat(plate)))
    assert heavy.mass_data.sum() > before.sum()
    # Out of the water again, the mass is the plate's own.
    dry = _flat(plate).reshape(-1, 9)
    dry[:, 2] = 1.0
    heavy_dry = Scene([plate], [ResistiveDrag(plate, Water(level=0.5), added_mass=M_A)])
    heavy_dry.refresh_mass(EvaluationContext(heavy_dry, dry.ravel()))
    assert np.array_equal(heavy_dry.mass_data, before) and (heavy_dry.mass_matrix != plain.mass_matrix).nnz == 0
