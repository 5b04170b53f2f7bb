"""The solver benchmark's path forcing and the factorisation rule it checks (no timing asserted)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from benchmarks import bench_solvers
from physics.solvers import factorization


def test_each_path_is_forced_and_the_rule_picks_banded_paths_for_a_strip():
    pattern, data = bench_solvers._plate_matrix(4, 1, 10.0, 1.0, "right")
    limits = (factorization.DENSE_LIMIT, factorization.BANDED_LIMIT, factorization.CHOLESKY_BAND_LIMIT, factorization.CHOLESKY)
    m = bench_solvers.measure_matrix(pattern, data)  # raises if forcing a path gave another method
    assert set(bench_solvers.PATHS) <= set(m) and all(m[p] > 0.0 for p in bench_solvers.PATHS)
    assert m["pick cholesky family"] == "banded-cholesky"  # 72 unknowns, symmetric positive definite
    assert m["pick LU family"] == "banded"  # dense LU only when asked for (DENSE_LIMIT = 0)
    assert (factorization.DENSE_LIMIT, factorization.BANDED_LIMIT, factorization.CHOLESKY_BAND_LIMIT, factorization.CHOLESKY) == limits  # restored


def _band_matrix(n: int, half_band: int, symmetric: bool) -> sp.csr_matrix:
    """A diagonally dominant band matrix (reverse Cuthill-McKee keeps its band), n x n."""
    rng = np.random.default_rng(1)
    dense = np.zeros((n, n))
    for k in range(1, half_band + 1):
        upper = rng.uniform(-1.0, 1.0, n - k)
        dense += np.diag(upper, k) + np.diag(upper if symmetric else rng.uniform(-1.0, 1.0, n - k), -k)
    dense += np.diag(np.full(n, 4.0 * half_band))
    return sp.csr_matrix(dense)


def test_the_rule_by_family_and_band():
    assert factorization.Factorization(_band_matrix(8, 2, True)).method == "banded-cholesky"  # any size
    assert factorization.Factorization(_band_matrix(8, 2, False)).method == "banded"  # LU family, small
    wide = _band_matrix(2 * factorization.BANDED_LIMIT + 40, factorization.BANDED_LIMIT + 20, False)
    assert factorization.Factorization(wide).method == "sparse"
    # The solutions agree with a dense solve to round-off (diagonally dominant: well conditioned).
    for matrix in (_band_matrix(8, 2, True), _band_matrix(8, 2, False), wide):
        b = np.arange(matrix.shape[0], dtype=float)
        x = factorization.Factorization(matrix).solve(b)
        np.testing.assert_allclose(x, np.linalg.solve(matrix.toarray(), b), rtol=1e-12, atol=1e-14)
