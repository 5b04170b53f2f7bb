"""The compiled Newton iterations (physics/integrators/compiled_newton.py) against the Python loop
of GeneralizedAlpha.step they stand in for: the same trajectories to round-off, the same errors,
and the Python loop kept for every scene they do not cover.

Reference for the agreement: the Python loop itself (IntegratorSettings(compiled_iterations=False)).
The two paths differ only in the triangular solves with the band factor (this module's sweeps
against LAPACK's dpbtrs, both exact to ~1e-16 relative), so over a few hundred steps of these
well-damped scenes they agree to 1e-10 of the coordinates' scale.
"""

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.contact import GroundContact, Plane, plate_edge_midpoints, plate_nodes
from physics.effects.loads import Gravity
from physics.effects.material_damping import KelvinVoigtDamping
from physics.effects.springs import MassDamping
from physics.errors import ConvergenceError
from physics.integrators.compiled_newton import CompiledIterations, stalled
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene
from physics.solvers.sparse import _band_solve


def test_band_solve_matches_lapack():
    """_band_solve against scipy's dpbtrs on a random SPD band (n 306, kl 62: the fast fin's
    shape), to 1e-12 of the solution's largest entry (both are backward stable)."""
    n, kl = 306, 62
    rng = np.random.default_rng(0)
    A = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - kl), i + 1):
            A[i, j] = A[j, i] = 0.01 * rng.standard_normal()
    A += 5.0 * np.eye(n)
    band = np.zeros((kl + 1, n), order="F")
    for j in range(n):
        for i in range(max(0, j - kl), j + 1):
            band[kl + i - j, j] = A[i, j]
    U, info = scipy.linalg.lapack.dpbtrf(band, lower=0)
    assert info == 0
    b = rng.standard_normal(n)
    x_ref, _ = scipy.linalg.lapack.dpbtrs(U, b, lower=0)
    x = b.copy()
    _band_solve(U, x)
    assert np.abs(x - x_ref).max() <= 1e-12 * np.abs(x_ref).max()
    assert np.abs(A @ x - b).max() <= 1e-12 * np.abs(b).max()


def _treadmill_scene(slaves="nodes", extra=()):
    """A rubber plate pressed 0.1 mm into a belt moving at 0.2 m/s and dragged along (its points
    free, sticking and slipping: 14 %, 68 % and 18 % of the point-steps over 0.2 s), with gravity,
    damped contact and Kelvin-Voigt damping; extra:
    callables plate -> Effect appended. 414 unknowns: above the dense-LU size (sparse.DENSE_LIMIT),
    so the iteration matrix takes banded Cholesky, the factorisation the compiled path runs on."""
    plate = Plate(rectangle_mesh(0.2, 0.1, 6, 3, "crossed"), NeoHookean(5e5), 0.002, 1200.0, "gauss3")
    points = plate_nodes(plate) if slaves == "nodes" else [plate_nodes(plate), plate_edge_midpoints(plate)]
    contact = GroundContact(Plane((0.0, 0.0, -0.0009), velocity=(0.2, 0.0, 0.0)), points, 1e6, mu_s=0.6, mu_k=0.4, normal_damping=50.0, tangential_damping=20.0)
    return Scene([plate], [Gravity([plate]), contact, KelvinVoigtDamping(plate, 0.005), *(make(plate) for make in extra)])


def _run(scene, settings, t_end):
    integ = GeneralizedAlpha(scene, settings)
    state = integ.initial_state(h=settings.h_max)
    return integ, integ.advance(state, t_end)


@pytest.mark.parametrize("newton", ["per-step", "modified"])
def test_compiled_iterations_follow_the_python_loop_on_a_treadmill(newton):
    scene = _treadmill_scene()
    settings = IntegratorSettings(rho_inf=0.8, newton=newton, h_max=2e-3, h_min=1e-6, rtol=1e-6, atol=1e-10)
    compiled, a = _run(scene, settings, 0.2)
    python, b = _run(scene, replace(settings, compiled_iterations=False), 0.2)
    # The compiled path ran on every banded factorisation: Cholesky; for slip tangents Cholesky of
    # the symmetric part with the skew correction (few slipping points) or banded LU (many).
    assert set(compiled.stats.factorization_methods) == {"banded-cholesky", "banded-cholesky+skew", "banded"}
    assert compiled.stats.compiled_iterations > compiled.stats.steps
    assert python.stats.compiled_iterations == 0
    assert compiled.stats.steps == python.stats.steps and abs(compiled.stats.iterations - python.stats.iterations) <= 2
    assert np.abs(a.q - b.q).max() <= 1e-10 * np.abs(b.q).max()
    assert np.abs(a.v - b.v).max() <= 1e-10 * np.abs(b.v).max()
    key = scene.history_effects[0].history_key
    assert np.array_equal(a.extras[key].state, b.extras[key].state)
    # The converged forces the integrator keeps for reactions are the last iterate's, as in Python.
    assert np.abs(compiled.last_residual - python.last_residual).max() <= 1e-8 * np.abs(python.last_residual).max()


def test_compiled_iterations_follow_the_python_loop_on_the_crawling_fin():
    """The fast env's scene (coarse fin, ground contact, Kelvin-Voigt, per-step Newton at rtol
    1e-2) over 0.3 s of the amplitude ramp."""
    from physics.fin import Fin, FinSpec

    fin = Fin(
        FinSpec(n_per_bay=2, ramp_periods=0.5),
        extra_effects=[lambda f: GroundContact(Plane(), plate_nodes(f.plate), 3e5, mu_s=0.6), lambda f: KelvinVoigtDamping(f.plate, 0.01)],
    )
    q0 = fin.form(0.0)
    settings = IntegratorSettings(rho_inf=0.8, newton="per-step", h_max=5e-3, h_min=1e-6, rtol=1e-2, atol=1e-8)
    runs = []
    for compiled in (True, False):
        integ = GeneralizedAlpha(fin.scene, replace(settings, compiled_iterations=compiled))
        state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=settings.h_max)
        runs.append((integ, integ.advance(state, 0.3)))
    (ci, a), (pi, b) = runs
    assert ci.stats.compiled_iterations > 0 and pi.stats.compiled_iterations == 0
    assert np.abs(a.q - b.q).max() <= 1e-10 * np.abs(b.q).max()


@pytest.mark.parametrize(
    "scene",
    [
        pytest.param(lambda: _treadmill_scene(slaves="nodes and edges"), id="two slave sets"),
        pytest.param(lambda: _treadmill_scene(extra=(lambda plate: MassDamping([plate], 1.0),)), id="an effect without a compiled kernel"),
    ],
)
def test_scenes_outside_the_compiled_kernels_keep_the_python_loop(scene):
    sc = scene()
    assert CompiledIterations.of(sc, sc.mass_matrix[sc.unknowns].tocsr()) is None
    integ, _ = _run(sc, IntegratorSettings(newton="per-step", h_max=2e-3, h_min=1e-6, rtol=1e-6), 0.01)
    assert integ.stats.compiled_iterations == 0 and integ.stats.steps > 0


def test_compiled_iterations_can_be_switched_off():
    sc = _treadmill_scene()
    assert GeneralizedAlpha(sc, IntegratorSettings(compiled_iterations=True))._compiled is not None
    assert GeneralizedAlpha(sc, IntegratorSettings(compiled_iterations=False))._compiled is None


def test_a_step_that_does_not_converge_fails_alike_in_both_paths():
    """Two iterations cannot reach rtol 1e-14: both paths raise ConvergenceError at the same time
    with the same iteration count and residual history (to 1e-8 relative)."""
    scene = _treadmill_scene()
    errors = []
    for compiled in (True, False):
        settings = IntegratorSettings(newton="per-step", h_max=2e-3, h_min=1e-3, rtol=1e-14, atol=0.0, max_iterations=2, compiled_iterations=compiled)
        integ = GeneralizedAlpha(scene, settings)
        with pytest.raises(ConvergenceError) as info:
            integ.step(integ.initial_state(h=2e-3), 2e-3)
        errors.append(info.value)
    a, b = errors
    assert str(a) == str(b) and a.iterations == b.iterations == 2 and a.time == b.time
    np.testing.assert_allclose(a.residual_history, b.residual_history, rtol=1e-8, atol=0.0)
    assert len(a.residual_history) == 3


def test_a_stalled_step_stops_early_alike_in_both_paths():
    """rtol 1e-14 with no atol is below the round-off floor: the residual stops falling, and the
    stall test (IntegratorSettings.stall_after = 4) stops both paths at the same iteration, long
    before max_iterations, with the same residual history (to 1e-8 relative)."""
    scene = _treadmill_scene()
    errors = []
    for compiled in (True, False):
        settings = IntegratorSettings(newton="per-step", h_max=2e-3, h_min=1e-3, rtol=1e-14, atol=0.0, max_iterations=40, stall_after=4, compiled_iterations=compiled)
        integ = GeneralizedAlpha(scene, settings)
        with pytest.raises(ConvergenceError, match="stalled") as info:
            integ.step(integ.initial_state(h=2e-3), 2e-3)
        errors.append(info.value)
    a, b = errors
    assert a.iterations == b.iterations and 4 <= a.iterations < 40 and a.time == b.time
    np.testing.assert_allclose(a.residual_history, b.residual_history, rtol=1e-8, atol=0.0)
    h = a.residual_history
    assert h[-1] > h[0] or h[-1] > 0.5 * h[-5]  # what the test stopped on


def test_the_stall_test():
    # Halving every iteration never stalls; a residual above the first, or one that fell by less
    # than half over 4 iterations, does from stall_after on; 0 switches the test off.
    halving = np.array([0.5**k for k in range(12)])
    assert not any(stalled(halving, it, 4) for it in range(12))
    slow = np.array([1.0, 0.9, 0.8, 0.7, 0.6, 0.5])  # 0.5 > 0.5 * 0.9
    assert stalled(slow, 5, 4) and not stalled(slow, 5, 6) and not stalled(slow, 5, 0)
    rising = np.array([1.0, 0.01, 0.001, 1e-4, 2.0])
    assert stalled(rising, 4, 4)
    with pytest.raises(ValueError, match="stall_after"):
        IntegratorSettings(stall_after=2)


def test_the_compiled_load_is_the_scene_gravity():
    """The constant load the compiled iterations subtract equals Gravity.add_force (bitwise)."""
    sc = _treadmill_scene()
    it = CompiledIterations.of(sc, sc.mass_matrix[sc.unknowns].tocsr())
    f = np.zeros(sc.n_coordinates)
    sc.effects[0].add_force(EvaluationContext(sc, sc.reference, None, 0.0, 1.0, {}), f)
    assert np.array_equal(it._load, f)


def test_the_compiled_tangent_pass_is_the_scene_evaluation_bitwise():
    """CompiledIterations.tangent_evaluation against Scene.evaluate with the integrator's weights,
    on the treadmill scene mid-run (points free, sticking and slipping): residual, iteration matrix
    and strain energy bitwise equal (the same kernels, scatters and sums in the same order)."""
    scene = _treadmill_scene()
    settings = IntegratorSettings(rho_inf=0.8, newton="per-step", h_max=2e-3, h_min=1e-6, rtol=1e-6, atol=1e-10)
    integ, state = _run(scene, settings, 0.09)
    states = np.bincount(state.extras[scene.history_effects[0].history_key].state, minlength=3)
    assert states[1] > 0 and states[2] > 0  # sticking and slipping points
    weights = integ.iteration_weights(2e-3)
    ours = integ._compiled.tangent_evaluation(state.q, state.v, state.t, state.extras, weights)
    theirs = scene.evaluate(EvaluationContext(scene, state.q, state.v, state.t, 1.0, state.extras), True, tangent_weights=weights)
    assert np.array_equal(ours.residual, theirs.residual)
    assert np.array_equal(ours.combined, theirs.combined)
    assert ours.strain_energy == theirs.strain_energy


def test_band_lu_solve_matches_lapack():
    """_band_lu_solve against scipy's dgbtrs on a random non-symmetric band that needs pivoting
    (n 306, kl = ku = 62), to 1e-12 of the solution's largest entry (both backward stable)."""
    from physics.solvers.sparse import _band_lu_solve

    n, kl = 306, 62
    rng = np.random.default_rng(1)
    A = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + kl + 1)):
            A[i, j] = rng.standard_normal()
    A += 2.0 * np.eye(n)
    ab = np.zeros((3 * kl + 1, n))
    for j in range(n):
        for i in range(max(0, j - kl), min(n, j + kl + 1)):
            ab[2 * kl + i - j, j] = A[i, j]
    lub, piv, info = scipy.linalg.lapack.dgbtrf(ab, kl, kl)
    assert info == 0 and np.any(piv != np.arange(n))  # rows were interchanged
    b = rng.standard_normal(n)
    x_ref, _ = scipy.linalg.lapack.dgbtrs(lub, kl, kl, b, piv)
    x = b.copy()
    _band_lu_solve(lub, piv, kl, kl, x)
    assert np.abs(x - x_ref).max() <= 1e-12 * np.abs(x_ref).max()
