"""The Newton core (physics/integrators/newton.py) and the compiled force pass it and
Scene.evaluate share (physics/force_terms.py).

References: LAPACK's banded solves (dpbtrs, dgbtrs) for the compiled sweeps; the requested path
(IntegratorSettings(compiled_iterations=False): every evaluation through Scene.evaluate, every
solve through Factorization.solve with LAPACK) for the compiled one, the same iterations whose
solves differ at round-off; the Python loop of Scene.evaluate for the compiled force pass, which
sums in the same order (bitwise). Trajectories against aad4058's: test_golden_trajectories.py.
"""

from dataclasses import replace

import numba
import numpy as np
import pytest
import scipy.linalg

from physics.bodies.plate import ElementFailureError, Plate
from physics.compiled_call import CompiledCall
from physics.effects.base import EvaluationContext
from physics.effects.contact import GroundContact, Plane, plate_edge_midpoints, plate_nodes
from physics.effects.loads import Gravity, NodalForce
from physics.effects.material_damping import KelvinVoigtDamping
from physics.effects.springs import MassDamping
from physics.errors import ConvergenceError
from physics.force_terms import ConstantForce
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.integrators.newton import stalled
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene
from physics.solvers.factorization import EMPTY_BAND_FACTOR, Factorization, _band_lu_solve, _band_solve, solve_band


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


def test_band_lu_solve_matches_lapack():
    """_band_lu_solve against scipy's dgbtrs on a random non-symmetric band that needs pivoting
    (n 306, kl = ku = 62), to 1e-12 of the solution's largest entry (both backward stable)."""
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


def _treadmill_scene(slaves="nodes", extra=()):
    """A rubber plate pressed 0.1 mm into a belt moving at 0.2 m/s and dragged along (its points
    free, sticking and slipping), with gravity, damped contact and Kelvin-Voigt damping; extra:
    callables plate -> Effect appended. 414 unknowns: above the dense-LU size, so the iteration
    matrix takes the banded paths, which the core solves with itself."""
    plate = Plate(rectangle_mesh(0.2, 0.1, 6, 3, "crossed"), NeoHookean(5e5), 0.002, 1200.0, "gauss3")
    points = plate_nodes(plate) if slaves == "nodes" else [plate_nodes(plate), plate_edge_midpoints(plate)]
    # Stick recovery off: it holds every point of this scene stuck by 0.09 s, and the tests here need
    # free, sticking and slipping points at once (the recovery has its own tests in test_contact.py).
    contact = GroundContact(Plane((0.0, 0.0, -0.0009), velocity=(0.2, 0.0, 0.0)), points, 1e6, mu_s=0.6, mu_k=0.4, normal_damping=50.0, tangential_damping=20.0, stick_recovery=0.0)
    return Scene([plate], [Gravity([plate]), contact, KelvinVoigtDamping(plate, 0.005), *(make(plate) for make in extra)])


def _run(scene, settings, t_end):
    integ = GeneralizedAlpha(scene, settings)
    state = integ.initial_state(h=settings.h_max)
    return integ, integ.advance(state, t_end)


def test_every_banded_factor_has_the_bound_argument_types():
    """The core is a CompiledCall: every BandFactor it gets must have EMPTY_BAND_FACTOR's numba
    types (Cholesky, Cholesky with the skew correction, LU alike), else its arrays would be misread."""
    from tests.physics.test_static import _slipping_matrix, _values, _wide_band_pattern

    n, kl = 400, 40
    pattern = _wide_band_pattern(n, kl)
    expected = numba.typeof(EMPTY_BAND_FACTOR)
    methods = set()
    for nodes, approximate in (((), True), ((30, 200), True), (tuple(range(30, 300, 9)), False)):
        f = Factorization.of_pattern(pattern, _values(pattern, _slipping_matrix(n, kl, nodes)), symmetric_approximation=approximate)
        methods.add(f.method)
        assert numba.typeof(f.band_factor()) == expected
    assert methods == {"banded-cholesky", "banded-cholesky+skew", "banded"}


def test_solve_band_matches_factorization_solve():
    """solve_band (the core's solve) against Factorization.solve (LAPACK's sweeps) on the three
    banded paths: equal to 1e-12 of the solution's largest entry."""
    from tests.physics.test_static import _slipping_matrix, _values, _wide_band_pattern

    n, kl = 400, 40
    pattern = _wide_band_pattern(n, kl)
    b = np.random.default_rng(2).standard_normal(n)
    for nodes, approximate in (((), True), ((30, 200), True), (tuple(range(30, 300, 9)), False)):
        f = Factorization.of_pattern(pattern, _values(pattern, _slipping_matrix(n, kl, nodes)), symmetric_approximation=approximate)
        x = np.empty(n)
        assert solve_band(f.band_factor(), b, np.empty(n), x)
        reference = f.solve(b)
        assert np.abs(x - reference).max() <= 1e-12 * np.abs(reference).max()


@pytest.mark.parametrize("newton", ["per-step", "modified", "full"])
def test_compiled_and_requested_paths_give_the_same_trajectory(newton):
    """The treadmill over 0.2 s (0.06 s in full Newton) with the core evaluating and solving
    itself against every evaluation and solve requested from Python (LAPACK's solves): the same
    steps, iterations within 2, coordinates and velocities within 1e-10 of their scale (the
    solves differ at round-off, ~1e-16 relative per solve, amplified by the stick-slip switches),
    the same contact states, and last_residual (the converged forces) within 1e-8."""
    scene = _treadmill_scene()
    settings = IntegratorSettings(rho_inf=0.8, newton=newton, h_max=2e-3, h_min=1e-6, rtol=1e-6, atol=1e-10)
    t_end = 0.06 if newton == "full" else 0.2
    compiled, a = _run(scene, settings, t_end)
    requested, b = _run(scene, replace(settings, compiled_iterations=False), t_end)
    # The core ran on every banded factorisation path and evaluated the forces itself.
    assert set(compiled.stats.factorization_methods) == {"banded-cholesky", "banded-cholesky+skew", "banded"}
    assert compiled.stats.compiled_iterations > compiled.stats.steps and compiled.stats.solve_seconds == 0.0
    assert requested.stats.compiled_iterations == 0 and requested.stats.solve_seconds > 0.0
    assert compiled.stats.steps == requested.stats.steps and abs(compiled.stats.iterations - requested.stats.iterations) <= 2
    assert np.abs(a.q - b.q).max() <= 1e-10 * np.abs(b.q).max()
    assert np.abs(a.v - b.v).max() <= 1e-10 * np.abs(b.v).max()
    key = scene.history_effects[0].history_key
    assert np.array_equal(a.extras[key].state, b.extras[key].state)
    assert np.abs(compiled.last_residual - requested.last_residual).max() <= 1e-8 * np.abs(requested.last_residual).max()


def test_compiled_and_requested_paths_agree_on_the_crawling_fin():
    """The fast env's scene (coarse fin, ground contact, Kelvin-Voigt, per-step Newton at rtol
    1e-2) over 0.3 s of the amplitude ramp: coordinates within 1e-10 of their scale."""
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


def test_a_scene_with_an_effect_without_a_compiled_term_runs_the_same_loop():
    """Mass damping has no compiled term: the scene's forces come from the Python loop, the core
    asks for them every iteration (no compiled force passes) and still solves with the band
    factors itself; two slave sets are two compiled terms of one contact (no type list)."""
    python_forces = _treadmill_scene(extra=(lambda plate: MassDamping([plate], 1.0),))
    two_sets = _treadmill_scene(slaves="nodes and edges")
    assert not python_forces.compiled and two_sets.compiled
    settings = IntegratorSettings(newton="per-step", h_max=2e-3, h_min=1e-6, rtol=1e-6)
    integ, _ = _run(python_forces, settings, 0.01)
    assert integ.stats.compiled_iterations == 0 and integ.stats.steps > 0 and integ.stats.solve_seconds == 0.0
    integ, _ = _run(two_sets, settings, 0.01)
    assert integ.stats.compiled_iterations > integ.stats.steps


@pytest.mark.parametrize(
    "scene, t", [pytest.param(lambda: _treadmill_scene(), 0.09, id="treadmill"), pytest.param(lambda: _treadmill_scene(slaves="nodes and edges"), 0.056, id="two slave sets")]
)
def test_the_compiled_pass_is_the_python_loop_bitwise(scene, t):
    """Scene.evaluate's compiled pass against its Python loop on the treadmill mid-run (points
    free, sticking and slipping): residual, weighted iteration matrix and strain energy bitwise
    equal (the same kernels, scatters and sums in the same order), forces alone and with the
    tangent, the integrator's weights."""
    sc = scene()
    settings = IntegratorSettings(rho_inf=0.8, newton="per-step", h_max=2e-3, h_min=1e-6, rtol=1e-6, atol=1e-10)
    integ, state = _run(sc, settings, t)
    states = np.bincount(state.extras[sc.history_effects[0].history_key].state, minlength=3)
    assert states[1] > 0 and states[2] > 0  # sticking and slipping points
    ctx = EvaluationContext(sc, state.q, state.v, state.t, 1.0, state.extras)
    weights = integ.iteration_weights(2e-3)
    for want_tangent in (False, True):
        ours = sc._evaluate_terms(ctx, want_tangent, weights)
        theirs = sc._evaluate_loop(ctx, want_tangent, weights)
        assert np.array_equal(ours.residual, theirs.residual)
        assert ours.strain_energy == theirs.strain_energy
        if want_tangent:
            assert np.array_equal(ours.combined, theirs.combined)


def test_constant_force_terms_are_the_loads_bitwise():
    """Gravity's and a nodal load's compiled terms add what their evaluate adds, bitwise, at load
    factor 0.3 (statics)."""
    plate = Plate(rectangle_mesh(0.2, 0.1, 2, 1, "right"), NeoHookean(5e5), 0.002, 1200.0, "gauss3")
    effects = [Gravity([plate]), NodalForce(plate, [1, 2], [0.5, -0.2, 1.0])]
    sc = Scene([plate], effects)
    assert sc.compiled
    ctx = EvaluationContext(sc, sc.reference, None, 0.0, 0.3, {})
    assert np.array_equal(sc._evaluate_terms(ctx, False, None).residual, sc._evaluate_loop(ctx, False, None).residual)
    for eff in effects:
        term = eff.compiled_term(sc)
        assert isinstance(term, ConstantForce)
        f, g = np.zeros(sc.n_coordinates), np.zeros(sc.n_coordinates)
        eff.evaluate(ctx, f, False)
        np.add.at(g, term.index, 0.3 * term.values)
        assert np.array_equal(f, g)


def test_a_folded_element_raises_the_plate_error_from_the_compiled_pass():
    """An element whose nodes coincide (normal zero): Scene.evaluate's compiled pass and the core's
    own force pass raise the plate's ElementFailureError, as the Python loop does."""
    plate = Plate(rectangle_mesh(0.2, 0.1, 4, 2), NeoHookean(5e5), 0.002, 1200.0, "gauss3")
    sc = Scene([plate], [Gravity([plate])])
    q = sc.reference.copy()
    for node in plate.mesh.triangles[3]:
        q[9 * node : 9 * node + 3] = 0.0
    ctx = EvaluationContext(sc, q, np.zeros_like(q), 0.0, 1.0, {})
    for evaluate in (sc.evaluate, sc._evaluate_loop):
        with pytest.raises(ElementFailureError, match="element"):
            evaluate(ctx, False, None)
    integ = GeneralizedAlpha(sc, IntegratorSettings(h_max=1e-4, compiled_iterations=True))
    assert integ.compiled_forces
    state = replace(integ.initial_state(), q=q)
    with pytest.raises(ElementFailureError, match="element"):
        integ.step(state, 1e-4)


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


def test_a_bound_call_rejects_arguments_of_other_types():
    """CompiledCall binds to its first call's argument types; with CHECK_TYPES (the test suite
    sets it) a call with another type raises instead of misreading the array."""
    call = CompiledCall(numba.njit(lambda x, y: x[0] + y))
    assert call(np.ones(2), 1.0) == 2.0
    assert call(np.full(3, 2.0), 0.5) == 2.5  # same types, other values: fine
    with pytest.raises(TypeError, match="argument 0"):
        call(np.ones(2, dtype=np.int32), 1.0)
