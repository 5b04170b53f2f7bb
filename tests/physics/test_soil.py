"""Soft soil (physics.effects.soil): the pressure-sinkage law, the tangent, the history. The
loaded and unloaded plate is the validation case soft-soil-sinkage."""

from __future__ import annotations

import numpy as np
import pytest

from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.contact import plate_nodes
from physics.effects.soil import BekkerSoil, SoftGroundContact
from physics.materials import NeoHookean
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


def _pressed():
    plate = Plate(rectangle_mesh(0.1, 0.1, 2, 2, "crossed"), NeoHookean(5e5), 0.004, 1200.0)
    ground = SoftGroundContact(plate_nodes(plate), SOIL)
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
    extras[ground.history_key] = type(h)(h.max_sinkage * np.where(np.arange(h.max_sinkage.size) % 2 == 0, 0.5, 1.02))
    return scene, ground, q, v, extras


def test_the_tangent_matches_finite_differences():
    scene, ground, q, v, extras = _pressed()
    f = np.zeros(scene.n_coordinates)
    [(K, D)] = ground.evaluate(EvaluationContext(scene, q, v, 0.0, 1.0, extras), f, True)
    dofs = ground.coupling(scene)[0]

    def force(qq, vv):
        out = np.zeros(scene.n_coordinates)
        ground.evaluate(EvaluationContext(scene, qq, vv, 0.0, 1.0, extras), out, False)
        return out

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
        # Tolerance 1e-6 of the largest entry (central differences on a piecewise-smooth law, no point at a kink).
        assert worst <= 1e-6 * np.abs(block).max()


def test_commit_keeps_the_deepest_sinkage():
    scene, ground, q, v, extras = _pressed()
    before = extras[ground.history_key].max_sinkage
    _, z, _ = ground._sinkage(EvaluationContext(scene, q, v, 0.0, 1.0, extras))
    after = ground.commit(EvaluationContext(scene, q, v, 0.0, 1.0, extras))[ground.history_key].max_sinkage
    np.testing.assert_array_equal(after, np.maximum(before, z))
    assert np.any(after > before) and np.any(after == before)  # the loading points deepened, the others kept theirs
