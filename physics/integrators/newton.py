"""The Newton iterations of a generalised-alpha step: one compiled loop for every scene.

docs/formulation.md section 'Generalised-alpha'. Each iteration, on the unknowns u and the
Arnold-Bruls scaled multipliers lambda_s = beta h^2 lambda:

    forces     f_int - f_ext at (q, v, t), with the tangent when a factorisation is due
    residual   r = M qdd + C_q^T lambda + f_int - f_ext over u (unscaled), |r|, and the scale
               |M qdd| + |f_int - f_ext| (+ |C_q^T lambda|) it is measured against
    verdict    converged if |r| <= rtol scale + atol and |C| <= constraint_tol (from the second
               iteration on); not converged at max_iterations; stalled (`stalled`)
    matrix     S = beta h^2 (beta' M + gamma' D + K) (+ the constraint blocks), factorised, when
               no factorisation is in use
    solve      [dq; dlambda_s] = S^-1 [beta h^2 r; C]
    update     q -= dq, v -= gamma' dq, qdd -= beta' dq, lambda_s -= dlambda_s
    reuse      an iteration on a reused factorisation that reduced |r| by less than
               refactor_contraction drops it: the next iteration refactorises

`newton_iterations` runs this loop and returns to its caller only for what compiled code cannot
do, with a request: the forces of a scene without compiled force terms (or with constraints),
the factorisation, the solve with a factorisation that is not banded (dense LU, SuperLU). The
caller (GeneralizedAlpha.step) fills the request's buffers and calls again; the loop resumes at
the phase it stopped in (work.cursor). A scene whose force terms are all compiled, on a banded
factorisation, returns once per factorisation.

The solve with a band factor uses physics.solvers.factorization.solve_band, whose sweeps agree
with LAPACK's (Factorization.solve, the requested solve) to round-off, not bitwise; each path is
bitwise reproducible from run to run.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from physics.force_terms import scene_pass
from physics.solvers.factorization import solve_band

# Outcomes of newton_iterations (final) ...
CONVERGED, NOT_CONVERGED, STALLED, NONFINITE_RESIDUAL, NONFINITE_SOLVE, TERM_FAILURE = 0, 1, 2, 3, 4, 5
# ... and requests (the caller answers, then calls again).
NEEDS_FORCES, NEEDS_TANGENT, NEEDS_FACTORISATION, NEEDS_SOLVE = 10, 11, 12, 13

# The stall test (IntegratorSettings.stall_after): the residual norm must halve every STALL_SPAN
# iterations.
STALL_SPAN = 4
STALL_RATIO = 0.5

# work.cursor: the loop's place and flags, kept between calls (int64).
IT = 0  # the iteration
PHASE = 1  # where the loop resumes (EVALUATE, RESIDUAL, MATRIX, SOLVE, UPDATE)
FACTOR_IN_USE = 2  # a factorisation is in use (set by the caller at the step's start and after factorising)
BANDED = 3  # the factorisation in use has band factors (the `factor` argument)
KEEP_FACTOR = 4  # the factorisation stays in use after the iteration that made it (not full Newton)
REUSED = 5  # this iteration solves with a factorisation made before it
TANGENT_READY = 6  # work.combined holds the iteration matrix at this iterate
COMPILED_FORCES = 7  # the loop evaluates the forces itself (compiled scene, no constraints)
COMPILED_SOLVES = 8  # the loop solves with band factors itself
WANT_TANGENT = 9  # NEEDS_FORCES: with the tangent
FAILED_TERM = 10  # TERM_FAILURE: the index of the force term that failed
DROPPED = 11  # the contraction test dropped the factorisation (the caller forgets it)
FORCE_PASSES = 12  # iterations whose forces the loop evaluated (statistics)
CURSOR_SIZE = 13

EVALUATE, RESIDUAL, MATRIX, SOLVE, UPDATE = 0, 1, 2, 3, 4


class NewtonControl(NamedTuple):
    """The iteration's tolerances and limits (IntegratorSettings): rtol [-], atol [N],
    constraint_tol, max_iterations, stall_after, refactor_contraction [-]."""

    rtol: float
    atol: float
    constraint_tol: float
    max_iterations: int
    stall_after: int
    refactor_contraction: float


class StepCoefficients(NamedTuple):
    """The step's generalised-alpha coefficients: beta' = (1 - am)/(beta h^2 (1 - af)) [1/s^2],
    gamma' = gamma/(beta h) [1/s], scale_rows = beta h^2 [s^2], and the weights (a, b, c) =
    (beta h^2, gamma h, (1 - am)/(1 - af)) of K, D and M in the scaled iteration matrix."""

    beta_p: float
    gamma_p: float
    scale_rows: float
    a: float
    b: float
    c: float


class Iterate(NamedTuple):
    """The Newton iterate, updated in place: q, v, qdd (n_global,), lam_s (n_multipliers,) the
    scaled multipliers beta h^2 lambda."""

    q: np.ndarray
    v: np.ndarray
    qdd: np.ndarray
    lam_s: np.ndarray


class MassRows(NamedTuple):
    """The constant mass matrix: its unknown rows in CSR (indptr, indices, data) for M qdd, and its
    values on the Newton pattern (values) for the iteration matrix."""

    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray
    values: np.ndarray


class NewtonWork(NamedTuple):
    """The loop's buffers, owned by the integrator.

    Attributes:
        residual, applied: (n_global,) f_int - f_ext and f_ext (the forces' pass).
        combined: (pattern.nnz,) the iteration matrix's values (the loop's own force pass).
        inertia, r, cforce: (n_u,) (M qdd)[u], the residual, (C_q^T lambda)[u].
        g: (n_multipliers,) the constraint values C(q).
        rhs, dx, band: (n_u + n_multipliers,) the solve's right-hand side, solution and work.
        history: (max_iterations + 1,) |r| of each iteration of the attempt.
        cursor: (CURSOR_SIZE,) int64, see the slot names above.
    """

    residual: np.ndarray
    applied: np.ndarray
    combined: np.ndarray
    inertia: np.ndarray
    r: np.ndarray
    cforce: np.ndarray
    g: np.ndarray
    rhs: np.ndarray
    dx: np.ndarray
    band: np.ndarray
    history: np.ndarray
    cursor: np.ndarray


@njit(cache=True)
def stalled(history, it, stall_after):
    """The stall test at iteration it (history (>= it + 1,): the residual norm of each iteration
    of the attempt): from iteration stall_after on (0: never), a norm above the first
    iteration's, or above STALL_RATIO times the one STALL_SPAN iterations earlier."""
    return stall_after > 0 and it >= stall_after and (history[it] > history[0] or history[it] > STALL_RATIO * history[it - STALL_SPAN])


@njit(cache=True)
def dynamic_residual(indptr, indices, data, qdd, residual, unknowns, inertia, r):
    """inertia = (M qdd)[u] (M's unknown rows, CSR, each row summed in storage order) and
    r = inertia + residual[u], in one pass; returns (r.r, inertia.inertia, residual[u].residual[u]).
    A diverging iterate can make the sums overflow to inf, which the caller tests (numba raises
    no floating-point warnings)."""
    rr = 0.0
    ii = 0.0
    ff = 0.0
    for k in range(unknowns.size):
        acc = 0.0
        for j in range(indptr[k], indptr[k + 1]):
            acc += data[j] * qdd[indices[j]]
        f = residual[unknowns[k]]
        x = acc + f
        inertia[k] = acc
        r[k] = x
        rr += x * x
        ii += acc * acc
        ff += f * f
    return rr, ii, ff


@njit(cache=True)
def newton_iterations(terms, unknowns, t, mass, control, coefficients, iterate, factor, work):
    """Run the step's Newton iterations from work.cursor's phase (module docstring) until an
    outcome or a request; returns it.

    terms: the scene's bound force terms (physics.force_terms; read only with
    cursor[COMPILED_FORCES]); unknowns (n_u,); t: the step's end time [s]; mass: MassRows;
    control: NewtonControl; coefficients: StepCoefficients; iterate: Iterate; factor: the
    BandFactor in use (read only with cursor[BANDED]); work: NewtonWork.
    """
    cursor, history = work.cursor, work.history
    r, g, dx = work.r, work.g, work.dx
    n_u = unknowns.size
    while True:
        it = cursor[IT]
        phase = cursor[PHASE]
        if phase == EVALUATE:
            # Forces at the iterate, with the iteration matrix when a factorisation is due here.
            cursor[REUSED] = cursor[FACTOR_IN_USE]
            due = cursor[FACTOR_IN_USE] == 0
            cursor[PHASE] = RESIDUAL
            if cursor[COMPILED_FORCES] == 0:
                # The caller evaluates; at a later iterate it tests convergence on the forces
                # before it forms a tangent (NEEDS_TANGENT), as the Python evaluation is dearer.
                cursor[WANT_TANGENT] = 1 if (due and it == 0) else 0
                cursor[TANGENT_READY] = cursor[WANT_TANGENT]
                return NEEDS_FORCES
            failed = scene_pass(
                terms, iterate.q, iterate.v, t, 1.0, True, due, coefficients.a, coefficients.b, coefficients.c, mass.values, work.residual, work.applied, work.combined,
            )
            if failed >= 0:
                cursor[FAILED_TERM] = failed
                return TERM_FAILURE
            cursor[TANGENT_READY] = 1 if due else 0
            cursor[FORCE_PASSES] += 1
        elif phase == RESIDUAL:
            # The unscaled residual r = M qdd + C_q^T lambda + f_int - f_ext and its verdict.
            rr, ii, ff = dynamic_residual(mass.indptr, mass.indices, mass.data, iterate.qdd, work.residual, unknowns, work.inertia, r)
            scale = math.sqrt(ii) + math.sqrt(ff)
            gnorm = 0.0
            if g.size:
                rr = 0.0
                cc = 0.0
                for k in range(n_u):
                    c = work.cforce[k]
                    r[k] += c
                    rr += r[k] * r[k]
                    cc += c * c
                scale += math.sqrt(cc)
                for j in range(g.size):
                    gnorm = max(gnorm, abs(g[j]))
            rnorm = math.sqrt(rr)
            history[it] = rnorm
            if not (math.isfinite(rnorm) and math.isfinite(gnorm)):
                return NONFINITE_RESIDUAL
            if it > 0 and rnorm <= control.rtol * scale + control.atol and gnorm <= control.constraint_tol:
                return CONVERGED
            if it == control.max_iterations:
                return NOT_CONVERGED
            if stalled(history, it, control.stall_after):
                return STALLED
            cursor[PHASE] = SOLVE if cursor[FACTOR_IN_USE] else MATRIX
        elif phase == MATRIX:
            # The iteration matrix at this iterate, factorised by the caller.
            if cursor[TANGENT_READY] == 0:
                cursor[TANGENT_READY] = 1
                return NEEDS_TANGENT
            cursor[PHASE] = SOLVE
            return NEEDS_FACTORISATION
        elif phase == SOLVE:
            # [dq; dlambda_s] = S^-1 [beta h^2 r; C].
            for k in range(n_u):
                work.rhs[k] = coefficients.scale_rows * r[k]
            for j in range(g.size):
                work.rhs[n_u + j] = g[j]
            cursor[PHASE] = UPDATE
            if not (cursor[BANDED] and cursor[COMPILED_SOLVES]):
                return NEEDS_SOLVE
            if not solve_band(factor, work.rhs, work.band, dx):
                return NONFINITE_SOLVE
        else:
            # q -= dq, v -= gamma' dq, qdd -= beta' dq, lambda_s -= dlambda_s; the reuse rule.
            q, v, qdd = iterate.q, iterate.v, iterate.qdd
            for k in range(n_u):
                i = unknowns[k]
                d = dx[k]
                q[i] -= d
                v[i] -= coefficients.gamma_p * d
                qdd[i] -= coefficients.beta_p * d
            lam_s = iterate.lam_s
            for j in range(lam_s.size):
                lam_s[j] -= dx[n_u + j]
            if cursor[REUSED] and it > 0 and history[it] > control.refactor_contraction * history[it - 1]:
                cursor[FACTOR_IN_USE] = 0
                cursor[DROPPED] = 1
            if cursor[KEEP_FACTOR] == 0:
                cursor[FACTOR_IN_USE] = 0
            cursor[IT] = it + 1
            cursor[PHASE] = EVALUATE
