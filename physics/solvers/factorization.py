"""The linear solver of Newton steps: a factorised, Jacobi-scaled Newton matrix.

Paths (Factorization.method), tried in this order: banded Cholesky (reverse Cuthill-McKee order,
half-bandwidth up to CHOLESKY_BAND_LIMIT, any size) of a symmetric positive definite matrix, or of
the symmetric part with an exact low-rank correction of the skew part; for the others dense LU up
to DENSE_LIMIT unknowns, banded LU up to half-bandwidth BANDED_LIMIT, SuperLU otherwise. A banded factorisation also gives
its factors (Factorization.band_factor, a BandFactor) to compiled code, which solves with them by
solve_band: the triangular sweeps written here, in a fixed summation order.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.linalg.lapack
import scipy.sparse.csgraph
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

from physics.errors import NonFiniteStateError, SingularSystemError

# Which path factorises a matrix, from crossovers measured on iteration matrices of strips (one
# and four cells across), square plates and fins, 54 to 14,760 unknowns (`fufgym bench solvers`,
# docs/performance.md): banded Cholesky was the fastest path on every one of them (5-10x dense LU
# from 54 unknowns up, 1.3-3x SuperLU up to half-bandwidth 377), so it is tried first at any
# size; the LU family (a matrix Cholesky does not take: multipliers, not symmetric enough, not
# positive definite) goes dense up to DENSE_LIMIT unknowns, banded up to BANDED_LIMIT, else to
# SuperLU.
#
# Half-bandwidth (after reverse Cuthill-McKee ordering) up to which banded Cholesky is tried: the
# widest band measured (377, a 40 x 40 plate, 98 ms against SuperLU's 308 ms); its cost grows as
# n b^2, SuperLU's more slowly on 2D meshes, so beyond the measured range SuperLU.
CHOLESKY_BAND_LIMIT = 400

# LU family: up to this many unknowns dense LU. Banded LU was faster at every size measured, 1.3x
# at 54-90 unknowns and more above (3 to 54 unknowns on small banded test matrices: 2x, the
# dense path's conversion and checks dominate there), so dense LU is only taken when asked for.
DENSE_LIMIT = 0

# LU family: systems whose half-bandwidth is at most this are solved by banded LU (LAPACK gbtrf),
# the wider ones by SuperLU. Banded LU's cost grows as n b^2 and SuperLU's depends on the mesh:
# banded LU was faster on every matrix up to half-bandwidth 152 (a 16 x 16 plate: 11.5 against
# 21.9 ms) and on plates up to 287, but slower on the fins from 170 (the 10 x 8 fin: 13.9 against
# 12.1 ms; 8 x 6: 14.5 against 6.7 ms), whose SuperLU fill is small.
BANDED_LIMIT = 160

# Banded matrices that are symmetric to round-off and positive definite (the generalised-alpha
# iteration matrix of the fin while no contact point slips: mass, damping and stiffness blocks are
# symmetric) are factorised by banded Cholesky (LAPACK pbtrf: 83 us against 0.40 ms for gbtrf at
# 306 unknowns; the whole Factorization 0.25 against 0.46 ms, docs/performance.md); the others
# by banded Cholesky of the symmetric part with a low-rank correction (SKEW_RANK_FRACTION) or by
# banded LU. False: always banded LU.
CHOLESKY = True
SYMMETRY_TOL = 1e-13  # max |A - A^T| relative to max |A| (Jacobi-scaled) that counts as symmetric
# symmetric_approximation factorises the symmetric part only up to this asymmetry (the same
# measure); beyond it the exact banded LU. In the crawl's stick-slip window the slipping points'
# tangent made modified Newton need 9.13 iterations per step with the symmetric part and 7.08
# with the exact matrix; 1e-2 gives 7.08 there, and in the fast env it sends 3 % of the
# factorisations to LU with the same 3.49 iterations per step (docs/performance.md). A limit of
# 0.2 was tried (the crawl's matrices reach 0.13, so no LU at all): 10-20 % faster in the crawl's
# quiet half-period, but over a whole period 10-15 % slower, as the touch-down phase then
# rejected 39 instead of 28 steps (54 instead of 28 at rtol 1e-6); 1e-3 and 5e-2 time as 1e-2.
APPROXIMATION_ASYMMETRY = 1e-2
# Beyond the accepted asymmetry, a matrix whose skew part (A - A^T)/2 couples at most this fraction
# of the half-bandwidth's unknowns is solved exactly by the Cholesky factor of its symmetric part
# and a low-rank (Woodbury) correction (_skew_gain, method banded-cholesky+skew): k band
# solves instead of banded LU. In the crawl each slipping contact point adds its 3 coordinates
# (k = 3-24, mostly 3 or 6); the whole factorisation then took ~0.2 ms against ~0.6 ms for banded
# LU through the general path. Each unknown adds a band solve: against banded LU of the same
# matrix, the correction broke even at k ~ 18 of the half-bandwidth 62 (306 unknowns) and at
# k ~ 14 of 80 (738), so the limit keeps a margin below both (docs/performance.md, "The skew-corrected Cholesky").
SKEW_RANK_FRACTION = 0.15
SKEW_CONDITION_LIMIT = 1e10  # the correction's k x k capacitance matrix, beyond this: banded LU

# A Jacobi-scaled pivot below this (relative to the unit diagonal) means the matrix is singular
# to working precision: a free rigid-body mode, a coordinate nothing acts on, or conflicting ties.
SINGULAR_PIVOT = 1e-13

# ---- the compiled solve with band factors (solve_band: the Newton core's solve) ----------------
@njit(cache=True)
def _upper_band_solve(ab, kd, b):
    """b <- U^-1 b for U upper triangular with bandwidth kd in LAPACK band storage, U[i, j] =
    ab[kd + i - j, j]: column by column, an axpy down each contiguous column."""
    for j in range(b.size - 1, -1, -1):
        x = b[j] / ab[kd, j]
        b[j] = x
        m = min(j, kd)
        col = ab[kd - m : kd, j]
        seg = b[j - m : j]
        for k in range(m):
            seg[k] -= col[k] * x


@njit(cache=True)
def _band_solve(U, b):
    """b <- A^-1 b for A = U^T U, U upper triangular in LAPACK's upper band storage (kl + 1, n):
    U[i, j] = U_band[kl + i - j, j] for j - kl <= i <= j (the dpbtrf factor).

    Both sweeps run down contiguous columns of U: U^T y = b as dot products, U x = y as axpy
    updates (which LLVM vectorises). The dot products sum four interleaved partial sums in a fixed
    order: the independent chains run as fast as a vectorised sum, and unlike a reassociated one
    the result cannot depend on where the arrays happen to be aligned (results must be bitwise
    reproducible from run to run). The result differs from LAPACK's dpbtrs at round-off.
    """
    kl = U.shape[0] - 1
    n = b.size
    for j in range(n):  # U^T y = b
        m = min(j, kl)
        col = U[kl - m : kl, j]  # U[j - m : j, j], contiguous
        seg = b[j - m : j]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        a3 = 0.0
        m4 = m - m % 4
        for k in range(0, m4, 4):
            a0 += col[k] * seg[k]
            a1 += col[k + 1] * seg[k + 1]
            a2 += col[k + 2] * seg[k + 2]
            a3 += col[k + 3] * seg[k + 3]
        for k in range(m4, m):
            a0 += col[k] * seg[k]
        b[j] = (b[j] - ((a0 + a1) + (a2 + a3))) / U[kl, j]
    _upper_band_solve(U, kl, b)  # U x = y


@njit(cache=True)
def skew_correct(y, index, gain):
    """y <- y - gain^T y[index] (index (k,), gain (k, n)): the banded-cholesky+skew solve after the
    Cholesky solve y (_skew_gain), one axpy per row of gain; Factorization.solve and solve_band
    both apply it here."""
    t = y[index]
    for j in range(index.size):
        c = t[j]
        g = gain[j]
        for i in range(y.size):
            y[i] -= c * g[i]


@njit(cache=True)
def _band_lu_solve(ab, piv, kl, ku, b):
    """b <- A^-1 b from LAPACK's banded LU (dgbtrf's ab (2 kl + ku + 1, n), piv 0-based), as
    dgbtrs does it: the row interchanges and L's multipliers column by column, then U (bandwidth
    kl + ku) by columns; every sweep an axpy down a contiguous column (no reassociated sums)."""
    n = b.size
    kd = kl + ku
    for j in range(n - 1):
        lm = min(kl, n - j - 1)
        p = piv[j]
        if p != j:
            x = b[p]
            b[p] = b[j]
            b[j] = x
        x = b[j]
        col = ab[kd + 1 : kd + lm + 1, j]
        seg = b[j + 1 : j + lm + 1]
        for k in range(lm):
            seg[k] -= x * col[k]
    _upper_band_solve(ab, kd, b)



class BandFactor(NamedTuple):
    """The factors of a banded Factorization (Factorization.band_factor), for solve_band.

    Attributes:
        ab: banded-cholesky(+skew): the (kl + 1, n) upper band factor U (LAPACK's dpbtrf storage);
            banded LU: dgbtrf's (2 kl + ku + 1, n) factors.
        pivots: (n,) dgbtrf's row interchanges, 0-based (empty for Cholesky).
        kl, ku: band widths; ku = -1 marks Cholesky.
        order: (n,) the band (reverse Cuthill-McKee) order; scale_order: (n,) the Jacobi scale in
            that order.
        skew_index, skew_gain: (k,), (k, n) the banded-cholesky+skew correction (skew_correct);
            k = 0 without one.
    """

    ab: np.ndarray
    pivots: np.ndarray
    kl: int
    ku: int
    order: np.ndarray
    scale_order: np.ndarray
    skew_index: np.ndarray
    skew_gain: np.ndarray


@njit(cache=True)
def solve_band(factor, rhs, b, x):
    """x = A^-1 rhs (all (n,)) with A's band factors (a BandFactor); b (n,) is work.

    The same products as Factorization.solve on the banded paths (scaling in the band order, the
    sweeps, the skew correction, the scaling back); the sweeps are this module's (_band_solve,
    _band_lu_solve), which agree with LAPACK's dpbtrs/dgbtrs to round-off. Returns False if x is
    not finite."""
    order, scale = factor.order, factor.scale_order
    for k in range(order.size):
        b[k] = rhs[order[k]] * scale[k]
    if factor.ku < 0:
        _band_solve(factor.ab, b)
        if factor.skew_index.size:
            skew_correct(b, factor.skew_index, factor.skew_gain)
    else:
        _band_lu_solve(factor.ab, factor.pivots, factor.kl, factor.ku, b)
    finite = True
    for k in range(order.size):
        y = b[k] * scale[k]
        x[order[k]] = y
        if not math.isfinite(y):
            finite = False
    return finite


@njit(cache=True)
def _band_fill(indptr, indices, values, where, row0, ab):
    """ab[row0 + where[i] - where[j], where[j]] = A[i, j] for every stored entry (LAPACK band storage
    of the reordered matrix; row0 = kl + ku for gbtrf's layout with room for the pivoting fill)."""
    for i in range(indptr.size - 1):
        pi = where[i]
        for k in range(indptr[i], indptr[i + 1]):
            pj = where[indices[k]]
            ab[row0 + pi - pj, pj] = values[k]


# Outcomes of _scaled_symmetric_band.
_BAND_OK, _BAND_NONFINITE, _BAND_ZERO_DIAGONAL, _BAND_NOT_SYMMETRIC = 0, 1, 2, 3


@njit(cache=True)
def _scaled_symmetric_band(values, diagonal, rows, cols, upper, upper_slots, lower, lower_slots, tol, band, scale, drop, skew_slots, skew_values):
    """The banded Cholesky path's preparation from the CSR values of a square matrix A without
    multipliers: the finiteness and zero-diagonal checks, the Jacobi scale
    (scale_i = |A_ii|^-1/2, into `scale` (n,)) and LAPACK's upper band storage of the scaled
    matrix's symmetric part, 0.5 (upper + lower), into `band` (the (kl + 1, n)
    Fortran-ordered array, flat). The entry lists are a _BandPlan's (diagonal: -1 where none is stored).

    The skew part (A - A^T)/2 of the scaled matrix, where it exceeds drop max |A|: its entries below
    the diagonal (band order), as the band slot of their mirror (skew_slots) and the value
    (skew_values; both (lower.size,), the first `count` filled).

    Returns (outcome, count): _BAND_OK; _BAND_NONFINITE; _BAND_ZERO_DIAGONAL with the first such
    unknown as count; _BAND_NOT_SYMMETRIC if max |A - A^T| > tol max |A| (scaled). `band` holds
    the whole symmetric part after _BAND_OK and _BAND_NOT_SYMMETRIC.
    """
    for i in range(diagonal.size):
        if diagonal[i] < 0:
            return _BAND_ZERO_DIAGONAL, i
        d = abs(values[diagonal[i]])
        if not np.isfinite(d):
            return _BAND_NONFINITE, i
        if d <= 1e-300:
            return _BAND_ZERO_DIAGONAL, i
        scale[i] = 1.0 / np.sqrt(d)
    band[:] = 0.0
    big = 0.0
    for u in range(upper.size):  # the upper triangle and the diagonal
        k = upper[u]
        x = values[k] * scale[rows[k]] * scale[cols[k]]
        if not np.isfinite(x):
            return _BAND_NONFINITE, k
        band[upper_slots[u]] = x
        a = abs(x)
        if a > big:
            big = a
    diff = 0.0
    count = 0
    for u in range(lower.size):  # each lower entry meets its upper mirror
        k = lower[u]
        x = values[k] * scale[rows[k]] * scale[cols[k]]
        if not np.isfinite(x):
            return _BAND_NONFINITE, k
        s = lower_slots[u]
        t = band[s]
        d = abs(t - x)
        if d > diff:
            diff = d
        if d > drop * big:
            skew_slots[count] = s
            skew_values[count] = 0.5 * (x - t)
            count += 1
        band[s] = 0.5 * (t + x)
    if not diff <= tol * big:
        return _BAND_NOT_SYMMETRIC, count
    return _BAND_OK, count


class _BandPlan:
    """Where each stored entry of a CSR structure goes in LAPACK's band storage, in reverse
    Cuthill-McKee order; built once per structure (pattern_band_plan, _band_plan).

    Attributes:
        order, where: (n,) the RCM order and its inverse; half_band: kl.
        rows, cols: (nnz,) row and column of each stored entry; diagonal: (n,) the position of
            each diagonal entry, -1 where none is stored.
        structurally_symmetric: every stored entry has a stored mirror (SparsePattern's k x k
            blocks always do); the Cholesky preparation needs it, else the lower triangle would
            be dropped silently.
        upper, upper_slots: entries on or above the diagonal in the new order, and their flat
            index into the (kl + 1, n) Fortran-ordered band (sorted by slot: sequential writes);
        lower, lower_slots: the entries below it, each with the slot of its mirror.
    """

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, n: int):
        ones = sp.csr_matrix((np.ones(indices.size), indices, indptr), shape=(n, n))
        self.order = scipy.sparse.csgraph.reverse_cuthill_mckee(ones, symmetric_mode=True).astype(np.int64)
        self.where = np.empty(n, dtype=np.int64)
        self.where[self.order] = np.arange(n)
        self.rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
        self.cols = indices.astype(np.int64)
        pi, pj = self.where[self.rows], self.where[self.cols]
        self.half_band = kl = int(np.max(np.abs(pi - pj), initial=0))
        self.diagonal = np.full(n, -1, dtype=np.int64)
        on_diagonal = np.flatnonzero(self.rows == self.cols)
        self.diagonal[self.rows[on_diagonal]] = on_diagonal
        self.structurally_symmetric = (ones != ones.T).nnz == 0
        lo, hi = np.minimum(pi, pj), np.maximum(pi, pj)
        slots = hi * (kl + 1) + kl + lo - hi  # band row kl + i - j of column j (i <= j)
        upper = np.flatnonzero(pi <= pj)
        lower = np.flatnonzero(pi > pj)
        self.upper = upper[np.argsort(slots[upper], kind="stable")]
        self.upper_slots = slots[self.upper]
        self.lower = lower[np.argsort(slots[lower], kind="stable")]
        self.lower_slots = slots[self.lower]


def pattern_band_plan(pattern) -> _BandPlan:
    """The _BandPlan of a SparsePattern's structure, built at the first call and kept on the
    pattern (SparsePattern.band_plan)."""
    if pattern.band_plan is None:
        pattern.band_plan = _BandPlan(pattern.indptr, pattern.indices, pattern.n)
    return pattern.band_plan


def _band_plan(csr: sp.csr_matrix) -> _BandPlan:
    """The _BandPlan of a matrix's structure: for matrices that come without a SparsePattern, the
    last few structures are cached (keyed by their index arrays' bytes)."""
    key = (csr.shape[0], csr.indptr.tobytes(), csr.indices.tobytes())
    plan = _PLAN_CACHE.get(key)
    if plan is None:
        if len(_PLAN_CACHE) >= 8:
            _PLAN_CACHE.pop(next(iter(_PLAN_CACHE)))
        plan = _PLAN_CACHE[key] = _BandPlan(csr.indptr, csr.indices, csr.shape[0])
    return plan


_PLAN_CACHE: dict = {}


def _banded_cholesky(plan: _BandPlan, data: np.ndarray, tol: float, what: str):
    """(U (kl + 1, n) upper band Cholesky factor of the Jacobi-scaled symmetric part, scale (n,),
    skew), or None where it does not apply: a zero diagonal, not positive definite, or an asymmetry
    above tol (max |A - A^T| over max |A|, scaled) whose skew part couples more than
    SKEW_RANK_FRACTION of the half-bandwidth's unknowns or gives an ill-conditioned correction.
    skew: None where the symmetric part is the factorisation (asymmetry at most tol), else
    (index (k,), gain (k, n)) of _skew_gain, which make the solve exact. data: the CSR values of
    plan's structure."""
    if not plan.structurally_symmetric:
        return None
    n, kl = plan.order.size, plan.half_band
    flat = np.empty((kl + 1) * n)
    scale = np.empty(n)
    skew_slots = np.empty(plan.lower.size, dtype=np.int64)
    skew_values = np.empty(plan.lower.size)
    outcome, count = _scaled_symmetric_band(
        data, plan.diagonal, plan.rows, plan.cols, plan.upper, plan.upper_slots, plan.lower, plan.lower_slots, tol, flat, scale, SYMMETRY_TOL, skew_slots, skew_values
    )
    if outcome == _BAND_NONFINITE:
        raise NonFiniteStateError(f"{what} contains NaN or Inf")
    if outcome == _BAND_ZERO_DIAGONAL:
        return None
    if outcome == _BAND_NOT_SYMMETRIC:
        slots, values = skew_slots[:count], skew_values[:count]
        index = np.flatnonzero(_skew_coupled(slots, kl, n))
        if index.size > min(SKEW_RANK_FRACTION * kl, n - 1):
            return None
    # A Fortran-ordered view of the band: pbtrf works on it in place, no copy.
    factor, info = scipy.linalg.lapack.dpbtrf(flat.reshape((kl + 1, n), order="F"), lower=0, overwrite_ab=True)
    if info != 0:
        return None
    if outcome == _BAND_OK:
        return factor, scale, None
    conditioned, gain = _skew_gain(factor, index, slots, values, SKEW_CONDITION_LIMIT)
    return (factor, scale, (index, gain)) if conditioned else None


@njit(cache=True)
def _skew_position(slot, kl):
    """(row, column), row > column, in band order of the skew entry whose mirror sits at `slot` of
    the (kl + 1, n) upper band (_BandPlan: slot = row (kl + 1) + kl + column - row)."""
    row = slot // (kl + 1)
    return row, row + slot % (kl + 1) - kl


@njit(cache=True)
def _skew_coupled(slots, kl, n):
    """(n,) mask of the unknowns (band order) that the skew entries at `slots` couple."""
    coupled = np.zeros(n, dtype=np.bool_)
    for s in slots:
        row, column = _skew_position(s, kl)
        coupled[row] = True
        coupled[column] = True
    return coupled


@njit(cache=True)
def _skew_gain(U, index, slots, values, condition_limit):
    """The low-rank correction that turns the Cholesky factor U ((kl + 1, n) upper band) of the
    symmetric part S of a scaled matrix A = S + N (N = (A - A^T)/2, nonzero only on the k unknowns
    `index`, band order) into A's exact inverse (Sherman-Morrison-Woodbury): with N = E N_k E^T
    (E the n x k columns of the identity at `index`), Y = S^-1 E and C = I + (E^T Y) N_k,

        A^-1 b = y - Z y[index],   y = S^-1 b,   Z = Y N_k C^-1 (n x k),

    since A (y - Y N_k z) = b + E N_k (y[index] - C z) = b for z = C^-1 y[index]; C is singular
    exactly when A is. Costs k band solves and O(n k^2), against banded LU's ~4x Cholesky's work.

    slots, values: the skew entries below the diagonal (_scaled_symmetric_band). Returns
    (conditioned, gain = Z^T (k, n)); conditioned False (gain not computed) if cond(C) >
    condition_limit: the general path's LU then decides."""
    kl = U.shape[0] - 1
    n = U.shape[1]
    k = index.size
    at = np.full(n, -1, dtype=np.int64)
    for j in range(k):
        at[index[j]] = j
    N_k = np.zeros((k, k))
    for e in range(slots.size):
        row, column = _skew_position(slots[e], kl)
        N_k[at[row], at[column]] += values[e]
        N_k[at[column], at[row]] -= values[e]
    Yt = np.zeros((k, n))  # Yt[j] = S^-1 e_index[j]
    for j in range(k):
        Yt[j, index[j]] = 1.0
        _band_solve(U, Yt[j])
    C = np.eye(k)
    Pt = np.zeros((k, n))
    for i in range(k):
        for j in range(k):
            c = 0.0
            for l in range(k):
                c += Yt[l, index[i]] * N_k[l, j]  # (E^T Y N_k)[i, j], Y[index[i], l] = Yt[l, index[i]]
            C[i, j] += c
            nji = N_k[j, i]
            if nji != 0.0:
                for m in range(n):
                    Pt[i, m] += nji * Yt[j, m]  # P^T[i] = sum_j N_k[j, i] Y[:, j]
    if not np.linalg.cond(C) <= condition_limit:
        return False, Pt
    return True, np.linalg.solve(C.T, Pt)  # Z^T = C^-T P^T


_NO_PIVOTS = np.zeros(0, dtype=np.int32)
_NO_INDEX = np.zeros(0, dtype=np.int64)
_NO_GAIN = np.zeros((0, 0))


# A BandFactor of the argument types every band_factor() has, for compiled callers that have none
# (never solved with).
EMPTY_BAND_FACTOR = BandFactor(np.zeros((2, 2), order="F"), _NO_PIVOTS, 1, -1, np.zeros(2, dtype=np.int64), np.ones(2), _NO_INDEX, _NO_GAIN)


class Factorization:
    """A factorised Newton matrix, Jacobi-scaled. Banded Cholesky first (a narrow enough band,
    no multipliers): of the matrix if it is symmetric positive definite, or of its symmetric part
    with an exact low-rank correction if the skew part couples few unknowns and the symmetric part
    is positive definite (_skew_gain); else dense LU up to DENSE_LIMIT unknowns, banded LU for
    narrow bands, SuperLU otherwise. `method` names the path: banded-cholesky,
    banded-cholesky+skew, dense, banded or sparse.

    symmetric_approximation: on the banded path, factorise the symmetric part (A + A^T)/2 by
    Cholesky even when A is not symmetric (if it is positive definite and its asymmetry is at most
    APPROXIMATION_ASYMMETRY), so solve() applies an approximate inverse. For iterations that only need an approximate Newton matrix (modified and
    per-step Newton test convergence on the true residual): the fin's iteration matrix is
    non-symmetric only through the slipping friction points' tangent, and with the symmetric part
    per-step Newton took 3.66 instead of 3.63 iterations per step for a 1.9x cheaper factorisation.

    Raises SingularSystemError if the matrix is singular to working precision, with `what`
    describing the likely cause in the message.
    """

    def __init__(self, matrix: sp.csr_matrix, what: str = "the Newton matrix", n_multipliers: int = 0, symmetric_approximation: bool = False):
        n = matrix.shape[0]
        if not np.all(np.isfinite(matrix.data)):
            raise NonFiniteStateError(f"{what} contains NaN or Inf")
        n_q = n - n_multipliers
        absd = np.abs(matrix.diagonal()[:n_q])
        zero = np.flatnonzero(absd <= 1e-300)
        if zero.size:
            raise SingularSystemError(
                f"{what} is singular: unknown {int(zero[0])} has a zero diagonal (nothing acts on it; "
                f"{zero.size} such unknowns); fix or load it"
            )
        self.scale = np.ones(n)
        self.scale[:n_q] = 1.0 / np.sqrt(absd)
        if n_multipliers:
            # Multiplier rows (zero diagonal): scale so each scaled constraint row has unit norm.
            rows = (matrix[n_q:, :n_q] @ sp.diags(self.scale[:n_q])).tocsr()
            norms = np.sqrt(np.asarray(rows.multiply(rows).sum(axis=1)).ravel())
            empty = np.flatnonzero(norms <= 1e-300)
            if empty.size:
                raise SingularSystemError(f"{what} is singular: constraint equation {int(empty[0])} involves no unknown (conflicting constraints)")
            self.scale[n_q:] = 1.0 / norms
        # Scale the CSR values directly (two sparse products with diagonal matrices cost a fixed
        # ~0.4 ms, most of a small dense solve: docs/performance.md).
        csr = matrix.tocsr()
        rows = np.repeat(np.arange(n), np.diff(csr.indptr))
        values = csr.data * self.scale[rows] * self.scale[csr.indices]
        plan = _band_plan(csr)
        cholesky = None
        if CHOLESKY and not n_multipliers and plan.half_band <= CHOLESKY_BAND_LIMIT:  # a saddle-point matrix [H C^T; C 0] is never definite
            tol = APPROXIMATION_ASYMMETRY if symmetric_approximation else SYMMETRY_TOL
            cholesky = _banded_cholesky(plan, csr.data, tol, what)
        if cholesky is not None:
            self.method = "banded-cholesky"
        elif n <= DENSE_LIMIT:
            self.method = "dense"
        else:
            self.method = "banded" if plan.half_band <= BANDED_LIMIT else "sparse"
        self.dense = self.method == "dense"
        self._skew = None
        if self.dense:
            scaled = sp.csr_matrix((values, csr.indices, csr.indptr), shape=csr.shape)
            self._lu = scipy.linalg.lu_factor(scaled.toarray(), check_finite=False)
            pivots = np.abs(np.diag(self._lu[0]))
        elif self.method.startswith("banded"):
            self._order = plan.order
            self._scale_order = self.scale[plan.order]
            kl = ku = plan.half_band
            if cholesky is not None:
                self._set_cholesky(cholesky)
                pivots = cholesky[0][kl] ** 2  # A = U^T U: LU's pivots without pivoting are U_ii^2
            else:
                # LAPACK band storage with room for the pivoting fill: row kl + ku + i - j holds
                # A[i, j] (i, j in the reordered numbering).
                ab = np.zeros((2 * kl + ku + 1, n))
                _band_fill(csr.indptr, csr.indices, values, plan.where, kl + ku, ab)
                lub, piv, info = scipy.linalg.lapack.dgbtrf(ab, kl, ku, overwrite_ab=True)
                if info > 0:
                    raise SingularSystemError(f"{what} is singular (zero pivot {info} in banded LU): free rigid-body modes or conflicting constraints")
                self._lu = (lub, piv, kl, ku)
                pivots = np.abs(lub[kl + ku])
        else:
            scaled = sp.csr_matrix((values, csr.indices, csr.indptr), shape=csr.shape)
            try:
                self._lu = spla.splu(scaled.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1)
            except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
                raise SingularSystemError(f"{what} is singular ({exc}): free rigid-body modes or conflicting constraints") from None
            pivots = np.abs(self._lu.U.diagonal())
        self._check_pivots(pivots, what)

    @classmethod
    def of_pattern(cls, pattern: SparsePattern, data: np.ndarray, what: str = "the Newton matrix", n_multipliers: int = 0, symmetric_approximation: bool = False) -> "Factorization":
        """The Factorization of the matrix with `pattern`'s structure and values `data` (pattern.nnz,).

        The same result as Factorization(pattern.matrix(data), ...), bitwise (both factorise by
        _banded_cholesky). Where banded Cholesky applies (no multipliers, a narrow band, symmetric
        or symmetric_approximation, positive definite) it skips the general constructor's
        scipy.sparse and numpy work: the pattern's band plan, and the checks, the Jacobi scaling
        and the band storage in one compiled pass. That path cost
        ~0.25 ms around an 83 us pbtrf at 306 unknowns in the general constructor, most of it
        scipy.sparse and numpy calls (docs/performance.md).
        """
        if CHOLESKY and not n_multipliers:
            plan = pattern_band_plan(pattern)
            if plan.half_band <= CHOLESKY_BAND_LIMIT:
                tol = APPROXIMATION_ASYMMETRY if symmetric_approximation else SYMMETRY_TOL
                cholesky = _banded_cholesky(plan, data, tol, what)
                if cholesky is not None:
                    self = cls.__new__(cls)
                    self.scale = cholesky[1]
                    self.dense = False
                    self._order = plan.order
                    self._scale_order = self.scale[plan.order]
                    self._set_cholesky(cholesky)
                    self._check_pivots(cholesky[0][plan.half_band] ** 2, what)
                    return self
        # A zero diagonal (the general constructor words that error), not symmetric, not positive
        # definite, a wide band, multipliers: the general path.
        return cls(pattern.matrix(data), what, n_multipliers, symmetric_approximation)

    def _set_cholesky(self, cholesky) -> None:
        """Take _banded_cholesky's (U, scale, skew): banded-cholesky, or banded-cholesky+skew with
        the skew part's exact low-rank correction."""
        self._lu = (cholesky[0],)
        self._skew = cholesky[2]
        self.method = "banded-cholesky" if self._skew is None else "banded-cholesky+skew"

    def band_factor(self) -> BandFactor | None:
        """The factors of a banded factorisation for compiled solves (solve_band), else None.

        Compiled callers bind to one argument type (physics.compiled_call): every BandFactor has
        the arrays of EMPTY_BAND_FACTOR's types, the band factor in Fortran order (LAPACK's) and
        the rest C-contiguous; a band of one row, both C- and F-contiguous, gives None (the
        caller then solves through `solve`)."""
        return self._band_factors

    @functools.cached_property
    def _band_factors(self) -> BandFactor | None:
        """band_factor's value, built at its first call."""
        if not self.method.startswith("banded"):
            return None
        index, gain = (_NO_INDEX, _NO_GAIN) if self._skew is None else self._skew
        if self.method == "banded":
            ab, piv, kl, ku = self._lu
        else:
            ab, piv, kl, ku = self._lu[0], _NO_PIVOTS, self._lu[0].shape[0] - 1, -1
        if not (ab.flags.f_contiguous and not ab.flags.c_contiguous):
            return None
        return BandFactor(ab, np.ascontiguousarray(piv, dtype=np.int32), int(kl), int(ku), self._order, self._scale_order, np.ascontiguousarray(index, dtype=np.int64), np.ascontiguousarray(gain, dtype=float))

    @staticmethod
    def _check_pivots(pivots: np.ndarray, what: str) -> None:
        worst = float(pivots.min()) if pivots.size else 1.0
        if not worst > SINGULAR_PIVOT:
            raise SingularSystemError(
                f"{what} is singular to working precision (smallest scaled pivot {worst:.2e}): "
                "rigid-body modes left free (add supports), or conflicting constraints"
            )

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        if self.method.startswith("banded"):
            # Scaling in the band order: the same products as scaling before and after permuting.
            b = rhs[self._order] * self._scale_order
            if self.method.startswith("banded-cholesky"):
                yp, _ = scipy.linalg.lapack.dpbtrs(self._lu[0], b, lower=0)
                if self._skew is not None:
                    skew_correct(yp, *self._skew)
            else:
                lub, piv, kl, ku = self._lu
                yp, _ = scipy.linalg.lapack.dgbtrs(lub, kl, ku, b, piv)
            x = np.empty_like(yp)
            x[self._order] = yp * self._scale_order
        else:
            b = rhs * self.scale
            y = scipy.linalg.lu_solve(self._lu, b, check_finite=False) if self.dense else self._lu.solve(b)
            x = y * self.scale
        # x . x is finite when every x is (one pass); only if not, look closer (it may overflow).
        if not math.isfinite(x.dot(x)) and not np.all(np.isfinite(x)):
            raise NonFiniteStateError("the linear solve of a Newton step produced NaN or Inf")
        return x

