"""Unit tests of the static Newton solver (physics.solvers.static) and its failure modes.

Meshes are kept at <= ~100 unknowns; one problem compares the linear-solver paths (each forced
by the factorisation module's limits) on the same cantilever. References: analytic where stated (uniaxial
St. Venant-Kirchhoff strip with nu = 0), otherwise the solver's own convergence tolerance
(NewtonSettings: |r| <= 1e-9 (|lambda f| + |reactions|) + 1e-12).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import physics.solvers.factorization as factorization_module
import physics.solvers.static as static_module
from physics import (
    Clamp,
    ConstraintConflictError,
    ConvergenceError,
    Fix,
    NewtonSettings,
    NodalForce,
    PhysicsError,
    Pin,
    Plate,
    Prescribe,
    SaintVenantKirchhoff,
    Scene,
    SingularSystemError,
    rectangle_mesh,
    solve_static,
)
from physics.errors import NonFiniteStateError
from physics.solvers.assembly import SparsePattern

# Moderately nonlinear cantilever: L = 1 m, b = 0.2 m, t = 0.01 m, E = 1e6 Pa, nu = 0 on a 4x1
# mesh (72 unknowns). Tip load P = 2 EI / L^2: tip rotation ~1 rad, deflection ~0.44 L.
CANTILEVER = dict(L=1.0, b=0.2, t=0.01, E=1.0e6)
EI = CANTILEVER["E"] * CANTILEVER["b"] * CANTILEVER["t"] ** 3 / 12.0


def cantilever(P=2.0 * EI, nx=4, ny=1, L=CANTILEVER["L"], b=CANTILEVER["b"]):
    mesh = rectangle_mesh(L, b, nx, ny, pattern="right")
    plate = Plate(mesh, SaintVenantKirchhoff(CANTILEVER["E"], 0.0), CANTILEVER["t"], 1000.0)
    tip = mesh.node_set("right")
    load = NodalForce(plate, tip, (0.0, 0.0, P / len(tip)))
    scene = Scene([plate], [load], [Clamp(plate, mesh.node_set("left"))])
    return scene, plate, tip


def tip_deflection(solution, plate, tip, state=None) -> float:
    return float(solution.positions(plate, tip, state)[:, 2].mean())


def assert_finite_states(solution):
    for state in solution.states:
        assert np.all(np.isfinite(state.q))
        assert np.all(np.isfinite(state.reactions))
        assert np.isfinite(state.residual_norm) and np.isfinite(state.strain_energy)


# ---------------------------------------------------------------------------------------------
# Failure modes
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("nx, ny, path", [(2, 1, "dense"), (2, 1, "default"), (12, 2, "sparse"), (12, 2, "default")])
def test_unsupported_plate_under_load_is_singular(nx, ny, path, monkeypatch):
    # An unsupported plate's stiffness is singular (rigid modes): every path must raise, none return.
    if path == "dense":
        monkeypatch.setattr(factorization_module, "CHOLESKY", False)
        monkeypatch.setattr(factorization_module, "DENSE_LIMIT", 10**6)
    elif path == "sparse":
        monkeypatch.setattr(factorization_module, "CHOLESKY", False)
        monkeypatch.setattr(factorization_module, "BANDED_LIMIT", -1)
    mesh = rectangle_mesh(1.0, 0.25, nx, ny, pattern="right")
    plate = Plate(mesh, SaintVenantKirchhoff(1.0e6, 0.3), 0.01, 1000.0)
    scene = Scene([plate], [NodalForce(plate, mesh.node_set("right"), (0.0, 0.0, 1.0e-3))])
    with pytest.raises(SingularSystemError, match="(?i)singular") as info:
        solve_static(scene, load_steps=1)
    assert isinstance(info.value, PhysicsError)


def test_conflicting_prescriptions_raise_constraint_conflict():
    mesh = rectangle_mesh(1.0, 0.25, 2, 1, pattern="right")
    plate = Plate(mesh, SaintVenantKirchhoff(1.0e6, 0.3), 0.01, 1000.0)
    a = Prescribe(plate, [2], ["x"], 1.0)
    b = Prescribe(plate, [2], [0], 1.2)
    with pytest.raises(ConstraintConflictError) as info:
        Scene([plate], [], [a, b])
    assert isinstance(info.value, PhysicsError)
    assert "conflict" in str(info.value)


def test_agreeing_supports_on_the_same_coordinates_do_not_conflict():
    mesh = rectangle_mesh(1.0, 0.25, 2, 1, pattern="right")
    plate = Plate(mesh, SaintVenantKirchhoff(1.0e6, 0.3), 0.01, 1000.0)
    left = mesh.node_set("left")
    scene = Scene([plate], [], [Clamp(plate, left), Pin(plate, left), Prescribe(plate, left, ["z"], 0.0)])
    # Each held coordinate appears once: 9 per clamped node.
    assert scene.prescribed.size == 9 * left.size
    assert np.unique(scene.prescribed).size == scene.prescribed.size


def test_convergence_error_carries_load_factor_iterations_and_history():
    scene, _, _ = cantilever()
    with pytest.raises(ConvergenceError) as info:
        solve_static(scene, load_steps=1, settings=NewtonSettings(max_iterations=1, max_cuts=0))
    err = info.value
    assert isinstance(err, PhysicsError)
    assert err.load_factor == pytest.approx(1.0, abs=1e-15)
    assert err.iterations == 1
    # The initial residual plus one after each correction.
    assert len(err.residual_history) == err.iterations + 1
    assert all(np.isfinite(r) and r > 0.0 for r in err.residual_history)
    assert "load factor" in str(err)
    # With step cutting allowed the same problem converges: the failure is the settings'.
    solution = solve_static(scene, load_steps=1)
    assert_finite_states(solution)


def test_convergence_error_history_has_one_residual_per_iteration():
    scene, _, _ = cantilever()
    with pytest.raises(ConvergenceError) as info:
        solve_static(scene, load_steps=2, settings=NewtonSettings(max_iterations=3, max_cuts=0))
    err = info.value
    assert err.iterations == 3
    # The initial residual plus one after each of the 3 corrections.
    assert len(err.residual_history) == 4
    assert 0.0 < err.load_factor <= 0.5 + 1e-15


def test_solve_that_needs_exactly_max_iterations_converges():
    scene, _, _ = cantilever(P=0.3 * EI)
    reference = solve_static(scene, load_steps=1)
    assert reference.substeps == 1
    k = reference.final.iterations  # Newton corrections the converged sub-step needed
    assert k >= 2
    again = solve_static(scene, load_steps=1, settings=NewtonSettings(max_iterations=k, max_cuts=0))
    np.testing.assert_array_equal(again.final.q, reference.final.q)


def test_invalid_load_stepping_arguments():
    scene, _, _ = cantilever()
    for steps in (0, -1, 2.5):
        with pytest.raises(ValueError, match="load_steps"):
            solve_static(scene, load_steps=steps)
    for levels in ([0.5, 0.2, 1.0], [0.0, 1.0], [0.5, 1.5], []):
        with pytest.raises(ValueError, match="load_factors"):
            solve_static(scene, load_factors=levels)


# ---------------------------------------------------------------------------------------------
# Load stepping and path independence
# ---------------------------------------------------------------------------------------------


def test_load_stepping_returns_one_state_per_level():
    scene, plate, tip = cantilever()
    solution = solve_static(scene, load_steps=3)
    assert [s.load_factor for s in solution.states] == pytest.approx([1 / 3, 2 / 3, 1.0], abs=1e-14)
    assert_finite_states(solution)
    w = [tip_deflection(solution, plate, tip, s) for s in solution.states]
    assert 0.0 < w[0] < w[1] < w[2]  # the tip rises monotonically with the load
    levels = [0.1, 0.25, 0.7, 1.0]
    solution = solve_static(scene, load_factors=levels)
    assert [s.load_factor for s in solution.states] == pytest.approx(levels, abs=1e-14)
    assert_finite_states(solution)
    # Energy grows with the load; converged residuals are tiny against the load (|P| ~ 0.033 N).
    energies = [s.strain_energy for s in solution.states]
    assert all(e1 < e2 for e1, e2 in zip(energies, energies[1:]))
    assert all(s.residual_norm <= 1e-8 for s in solution.states)


def test_solution_does_not_depend_on_the_number_of_load_steps():
    scene, plate, tip = cantilever()
    one = solve_static(scene, load_steps=1)
    eight = solve_static(scene, load_steps=8)
    assert len(one.states) == 1 and len(eight.states) == 8
    assert_finite_states(one)
    assert_finite_states(eight)
    # The problem is genuinely nonlinear: the tip deflection is far (> 10 %) from the linear P L^3/(3 EI).
    linear = 2.0 * EI * CANTILEVER["L"] ** 3 / (3.0 * EI)
    assert abs(tip_deflection(one, plate, tip) - linear) > 0.1 * linear
    # Path-independent elastic problem with a unique equilibrium on this branch: both solves end at
    # the same state. Both residuals satisfy |r| <= ~1e-11 N; with the smallest stiffness of the
    # problem (~EI/L^3 ~ 1e-2 N/m) that bounds the coordinate difference at ~1e-9 (observed 5e-14).
    np.testing.assert_allclose(one.final.q, eight.final.q, rtol=0, atol=1e-9)
    assert one.final.strain_energy == pytest.approx(eight.final.strain_energy, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# Prescribed motion and reactions
# ---------------------------------------------------------------------------------------------


def test_stretched_strip_reactions_equal_and_opposite_and_analytic():
    # SVK strip, nu = 0, ends driven apart to stretch lambda by Prescribe on x (and x_y = 0 so that
    # the ends stay straight); lateral y free except on the left end, z held at both ends.
    # Exact solution (in the element space): r = (lambda x, y, 0), S_xx = E h (lambda^2 - 1)/2,
    # end force = lambda S_xx b (first Piola-Kirchhoff resultant).
    L, b, h, E, lam = 2.0, 0.5, 0.01, 1.0e6, 1.1
    mesh = rectangle_mesh(L, b, 4, 1, pattern="right")
    plate = Plate(mesh, SaintVenantKirchhoff(E, 0.0), h, 1000.0)
    left, right = mesh.node_set("left"), mesh.node_set("right")
    supports = [
        Prescribe(plate, left, ["x", "x_y"], 0.0),
        Prescribe(plate, right, ["x", "x_y"], [lam * L, 0.0]),
        Fix(plate, left, ["y", "z"]),
        Fix(plate, right, ["z"]),
    ]
    scene = Scene([plate], [], supports)
    solution = solve_static(scene, load_steps=2)
    assert_finite_states(solution)
    node, comp = scene.prescribed // 9, scene.prescribed % 9

    def end_force(state, nodes):
        return float(state.reactions[np.isin(node, nodes) & (comp == 0)].sum())

    expected = lam * E * h * (lam**2 - 1) / 2 * b  # 577.5 N
    for state, factor in zip(solution.states, (0.5, 1.0)):
        # Prescribed values move linearly with the load factor (to 1e-12 m: they are set, not solved).
        np.testing.assert_allclose(solution.positions(plate, right, state)[:, 0], L * (1 + factor * (lam - 1)), rtol=0, atol=1e-12)
    final = solution.final
    f_left, f_right = end_force(final, left), end_force(final, right)
    # Equal and opposite (internal forces are translation invariant and no load acts): their sum
    # is bounded by the residual tolerance, 1e-9 (|f| + |reactions|) ~ 1e-6 N, i.e. 2e-9 relative.
    assert abs(f_left + f_right) <= 1e-8 * abs(f_right)
    # Analytic magnitude; 1e-8 relative: the exact field is in the element space, the residual
    # tolerance and round-off limit the agreement (observed 2e-10).
    assert f_right == pytest.approx(expected, rel=1e-8)
    # The computed field is the homogeneous one (1e-9 m: residual tolerance over a ~1e4 N/m stiffness).
    np.testing.assert_allclose(solution.positions(plate)[:, 0], lam * mesh.nodes[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(solution.positions(plate)[:, 1], mesh.nodes[:, 1], rtol=0, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# Dense and sparse linear-solver paths
# ---------------------------------------------------------------------------------------------


def test_dense_banded_and_sparse_paths_agree(monkeypatch):
    # 12x2 cantilever: 39 nodes, 324 unknowns, a narrow band and a symmetric positive definite
    # tangent: the solver takes banded Cholesky by default; CHOLESKY = False forces banded LU,
    # BANDED_LIMIT = 0 SuperLU and a large DENSE_LIMIT dense LU on the same problem.
    scene, plate, tip = cantilever(P=0.5 * EI, nx=12, ny=2)
    used = []

    class Recording(factorization_module.Factorization):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            used.append(self.method)

    monkeypatch.setattr(static_module, "Factorization", Recording)
    solutions = {}
    for method, patch in (("banded-cholesky", {}), ("banded", {"CHOLESKY": False}), ("sparse", {"BANDED_LIMIT": 0}), ("dense", {"DENSE_LIMIT": 10**6})):
        for name, value in patch.items():
            monkeypatch.setattr(factorization_module, name, value)
        used.clear()
        solutions[method] = solve_static(scene, load_steps=1)
        assert used and set(used) == {method}
        assert_finite_states(solutions[method])
    # All converge to the residual tolerance (~1e-12 N here) on a well-conditioned (Jacobi-scaled)
    # system: the states agree to 1e-9 (m and dimensionless slopes; observed ~1e-13).
    for method in ("banded-cholesky", "banded", "sparse"):
        np.testing.assert_allclose(solutions[method].final.q, solutions["dense"].final.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(solutions[method].final.reactions, solutions["dense"].final.reactions, rtol=1e-7, atol=1e-9)


def test_banded_paths_report_a_singular_matrix(monkeypatch):
    # A free rigid mode in a banded system: a chain of 400 unit springs between neighbours with no
    # support is singular (the constant vector is a null vector); both banded paths must say so.
    n = 400
    main = np.full(n, 2.0)
    main[[0, -1]] = 1.0
    A = sp.diags([-np.ones(n - 1), main, -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    supported = A + sp.csr_matrix(([1.0], ([0], [0])), shape=(n, n))  # one end held by a spring
    for cholesky, method in ((True, "banded-cholesky"), (False, "banded")):
        monkeypatch.setattr(factorization_module, "CHOLESKY", cholesky)
        assert factorization_module.Factorization(supported).method == method
        with pytest.raises(SingularSystemError, match="singular"):
            factorization_module.Factorization(A)


def test_non_symmetric_banded_matrix_takes_banded_lu():
    # A slipping friction point makes the iteration matrix non-symmetric: banded LU, not Cholesky,
    # and the solution is exact to round-off (tolerance 1e-10 on a well-conditioned system).
    n = 400
    A = sp.diags([-np.ones(n - 1), np.full(n, 4.0), -np.ones(n - 1)], [-1, 0, 1]).tolil()
    A[10, 11] = -2.0  # the transpose entry stays -1
    A = A.tocsr()
    f = factorization_module.Factorization(A)
    assert f.method == "banded"
    b = np.linspace(-1.0, 1.0, n)
    np.testing.assert_allclose(A @ f.solve(b), b, rtol=0, atol=1e-10)


def _wide_band_pattern(n: int = 400, half_band: int = 20) -> SparsePattern:
    """A SparsePattern over n unknowns whose blocks are runs of half_band + 1 neighbours."""
    blocks = np.arange(half_band + 1)[None, :] + np.arange(n - half_band)[:, None]
    return SparsePattern(np.arange(n), [blocks])


def _slipping_matrix(n: int, half_band: int, nodes, seed: int = 5) -> sp.csr_matrix:
    """A symmetric positive definite band (off-diagonals in [-1, 0], a dominant diagonal of
    2 half_band + 5 to + 6) plus, at each "node" i of `nodes` (unknowns i, i + 1, i + 2), the
    one-sided block of a slipping friction point: the tangential rows depend on the normal
    coordinate, mu k_N t n^T, not the other way round."""
    rng = np.random.default_rng(seed)
    offsets = list(range(1, half_band + 1))
    lower = sp.diags([rng.uniform(-1, 0, n - d) for d in offsets], [-d for d in offsets])
    A = (lower + lower.T + sp.diags(rng.uniform(2 * half_band + 5.0, 2 * half_band + 6.0, n))).tolil()
    for i in nodes:
        A[i, i + 2] += 3.0  # the x friction force against the normal gap (z)
        A[i + 1, i + 2] -= 2.0  # y
    return A.tocsr()


def test_few_skew_unknowns_take_cholesky_with_an_exact_low_rank_correction():
    # Two slipping points (6 unknowns, at most SKEW_RANK_FRACTION = 0.15 of the half-bandwidth 40):
    # the Cholesky factor of the symmetric part with the Woodbury correction. That solve is exact
    # (tolerance 1e-10 on the residual of a well-conditioned system; observed ~1e-15) with or
    # without symmetric_approximation, because the asymmetry (~0.035 scaled) exceeds what that
    # accepts (1e-2).
    from physics.solvers.factorization import solve_band

    n, kl = 400, 40
    pattern = _wide_band_pattern(n, kl)
    A = _slipping_matrix(n, kl, nodes=(30, 200))
    b = np.random.default_rng(1).standard_normal(n)
    for approximate in (False, True):
        fast = factorization_module.Factorization.of_pattern(pattern, _values(pattern, A), symmetric_approximation=approximate)
        general = factorization_module.Factorization(A, symmetric_approximation=approximate)
        for f in (fast, general):
            assert f.method == "banded-cholesky+skew"
            np.testing.assert_allclose(A @ f.solve(b), b, rtol=0, atol=1e-10)
        assert np.array_equal(fast.solve(b), general.solve(b))
    # The Newton core's solve (solve_band): the band sweeps, then the correction; LAPACK's sweeps
    # in Factorization.solve differ at round-off (1e-12 of a solution of order 1e-2).
    factor = fast.band_factor()
    assert factor.ku == -1 and factor.skew_index.size == 6 and factor.skew_gain.shape == (6, n)
    compiled = np.empty(n)
    assert solve_band(factor, b, np.empty(n), compiled)
    np.testing.assert_allclose(compiled, fast.solve(b), rtol=0, atol=1e-12)


def test_skew_correction_is_exact_under_a_reordering():
    # A 2D grid of 3-coordinate nodes (reverse Cuthill-McKee reorders it: the band positions are
    # not the unknowns' numbers) with one-sided blocks at random nodes, pointing either way across
    # the diagonal, in 20 random draws: whatever path each takes, the solve matches SuperLU's
    # (scipy.sparse.linalg.spsolve) to 1e-9 relative, and the corrected path ran.
    import scipy.sparse.linalg as spla

    nx, ny = 14, 9
    node = np.arange(nx * ny).reshape(nx, ny)
    quads = np.stack([node[:-1, :-1], node[1:, :-1], node[:-1, 1:], node[1:, 1:]], axis=-1).reshape(-1, 4)
    blocks = (3 * quads[:, :, None] + np.arange(3)).reshape(-1, 12)
    n = 3 * nx * ny
    pattern = SparsePattern(np.arange(n), [blocks])
    rows = np.repeat(np.arange(n), np.diff(pattern.indptr))
    rng = np.random.default_rng(11)
    methods = set()
    for _ in range(20):
        off = rng.uniform(-1.0, 0.0, rows.size)
        A = sp.csr_matrix((off, pattern.indices, pattern.indptr), shape=(n, n))
        A = (A + A.T).tolil()
        A.setdiag(np.abs(A).sum(axis=1).A.ravel() + rng.uniform(1.0, 2.0, n))  # diagonally dominant
        for i in 3 * rng.choice(nx * ny, 2, replace=False):
            sign = rng.choice([-1.0, 1.0])
            A[i, i + 2] += sign * 0.3 * A[i, i]  # the friction rows follow the normal coordinate
            A[i + 2, i + 1] -= sign * 0.2 * A[i + 2, i + 2]  # ... and the other way across
        A = A.tocsr()
        b = rng.standard_normal(n)
        f = factorization_module.Factorization.of_pattern(pattern, _values(pattern, A), symmetric_approximation=True)
        methods.add(f.method)
        reference = spla.spsolve(A.tocsc(), b)
        np.testing.assert_allclose(f.solve(b), reference, rtol=0, atol=1e-9 * np.abs(reference).max())
    assert "banded-cholesky+skew" in methods


def test_many_skew_unknowns_or_an_ill_conditioned_correction_take_banded_lu(monkeypatch):
    # Four slipping points couple 12 unknowns, more than SKEW_RANK_FRACTION of the half-bandwidth 40:
    # banded LU.
    # And a correction whose capacitance matrix is ill-conditioned (limit forced to 0) is never
    # used. Both solves exact (tolerance as above).
    n, kl = 400, 40
    b = np.linspace(-1.0, 1.0, n)
    A = _slipping_matrix(n, kl, nodes=(30, 100, 200, 300))
    f = factorization_module.Factorization(A, symmetric_approximation=True)
    assert f.method == "banded"
    np.testing.assert_allclose(A @ f.solve(b), b, rtol=0, atol=1e-10)
    monkeypatch.setattr(factorization_module, "SKEW_CONDITION_LIMIT", 0.0)
    A = _slipping_matrix(n, kl, nodes=(30,))
    f = factorization_module.Factorization(A, symmetric_approximation=True)
    assert f.method == "banded"
    np.testing.assert_allclose(A @ f.solve(b), b, rtol=0, atol=1e-10)


def _band_test_pattern(n: int = 400) -> SparsePattern:
    """A SparsePattern over n unknowns whose blocks are neighbouring triples (half-bandwidth 2)."""
    blocks = np.stack([np.arange(n - 2), np.arange(1, n - 1), np.arange(2, n)], axis=1)
    return SparsePattern(np.arange(n), [blocks])


def _values(pattern: SparsePattern, A: sp.spmatrix) -> np.ndarray:
    """A's entries at the pattern's stored positions (CSR order)."""
    return np.asarray(sp.csr_matrix(A)[np.repeat(np.arange(pattern.n), np.diff(pattern.indptr)), pattern.indices]).ravel()


def test_factorization_of_pattern_equals_the_general_constructor():
    # of_pattern is a faster way to the same factorisation: its band, scale and solutions must be
    # bitwise equal to Factorization(pattern.matrix(data)) (tolerance: none).
    n = 400
    pattern = _band_test_pattern(n)
    rng = np.random.default_rng(3)
    lower = sp.diags([rng.uniform(-1, 0, n - 2), rng.uniform(-1, 0, n - 1)], [-2, -1])
    spd = lower + lower.T + sp.diags(rng.uniform(5.0, 6.0, n))
    b = rng.standard_normal(n)
    # 0.03 off the mirror on a diagonal of 5-6: a scaled asymmetry of ~5e-3, below APPROXIMATION_ASYMMETRY.
    for approximate, A in ((False, spd), (True, spd + sp.csr_matrix(([0.03], ([10], [11])), shape=(n, n)))):
        data = _values(pattern, A)
        fast = factorization_module.Factorization.of_pattern(pattern, data, symmetric_approximation=approximate)
        general = factorization_module.Factorization(pattern.matrix(data), symmetric_approximation=approximate)
        assert fast.method == general.method == "banded-cholesky"
        assert np.array_equal(fast.scale, general.scale) and np.array_equal(fast._lu[0], general._lu[0])
        assert np.array_equal(fast.solve(b), general.solve(b))
    # Not symmetric and no approximation asked, or an asymmetry (0.3: ~5e-2 scaled) beyond what the
    # approximation accepts: banded LU through the general path, exact solve.
    A = (spd + sp.csr_matrix(([0.3], ([10], [11])), shape=(n, n))).tocsr()
    for approximate in (False, True):
        f = factorization_module.Factorization.of_pattern(pattern, _values(pattern, A), symmetric_approximation=approximate)
        assert f.method == "banded"
        np.testing.assert_allclose(A @ f.solve(b), b, rtol=0, atol=1e-10)


def test_factorization_of_pattern_reports_bad_matrices():
    n = 400
    pattern = _band_test_pattern(n)
    A = sp.diags([-np.ones(n - 1), np.full(n, 2.0), -np.ones(n - 1)], [-1, 0, 1])
    data = _values(pattern, A)
    data[7] = np.nan
    with pytest.raises(NonFiniteStateError, match="NaN or Inf"):
        factorization_module.Factorization.of_pattern(pattern, data)
    data = _values(pattern, A)
    data[pattern.diagonal_positions[5]] = 0.0
    with pytest.raises(SingularSystemError, match="unknown 5 has a zero diagonal"):
        factorization_module.Factorization.of_pattern(pattern, data)
    # The free chain of unit springs (a rigid mode): Cholesky meets a zero pivot, LU says singular.
    main = np.full(n, 2.0)
    main[[0, -1]] = 1.0
    singular = sp.diags([-np.ones(n - 1), main, -np.ones(n - 1)], [-1, 0, 1])
    with pytest.raises(SingularSystemError, match="singular"):
        factorization_module.Factorization.of_pattern(pattern, _values(pattern, singular))
