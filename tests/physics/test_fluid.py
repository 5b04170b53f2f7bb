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
