"""Newton iterations on a fixed factorisation in one compiled call.

After the iteration that forms and factorises the iteration matrix, per-step and modified Newton
repeat: the forces at the iterate, the dynamic residual and its norms, the convergence test, a
solve with the factorisation, the update. Done in Python, each of these iterations cost about as
much in interpreter and kernel-dispatch time as in the kernels themselves (~140 us against ~60 us
compiled at the fast fin's 306 unknowns, docs/performance.md). `CompiledIterations` does the
tangent pass in one numba call and the iterations on each factorisation in another, for the
scenes whose every force has a compiled kernel: one plate (its Kelvin-Voigt damping folded into
its force pass), driven reference nodes, constant loads (gravity) and ground contact with one
slave set, without constraints, on a banded factorisation (Cholesky, with or without the skew
correction, or LU). Any other scene or factorisation keeps the Python loop of
GeneralizedAlpha.step, which stays the reference.

The tangent pass is bitwise Scene.evaluate's. The iterations evaluate what the Python loop
evaluates, with the same kernels in the same order (plate forces, scatter, applied loads then
contact, residual and norms, update); the triangular sweeps with the band factors are
physics.solvers.sparse's compiled ones instead of LAPACK's dpbtrs/dgbtrs, so the two paths agree
to round-off (tested), not bitwise. The sweeps sum in a fixed order, so each path is bitwise
reproducible from run to run.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from physics.effects.base import EvaluationContext
from physics.effects.contact import GroundContact, _ground_kernel
from physics.effects.loads import Gravity
from physics.elements.kernels import _forces_range, _tangents_range
from physics.scene import ForceEvaluation, check_finite_coordinates
from physics.solvers.sparse import _band_lu_solve, _band_solve, _skew_correct, scatter_blocks, scatter_vectors

# Outcomes of _iterate.
CONVERGED, NOT_CONVERGED, REFACTOR, NONFINITE_RESIDUAL, NONFINITE_SOLVE, KERNEL_FAILURE, STALLED = 0, 1, 2, 3, 4, 5, 6

# The stall test (IntegratorSettings.stall_after): the residual norm must halve every STALL_SPAN
# iterations.
STALL_SPAN = 4
STALL_RATIO = 0.5


@njit(cache=True)
def stalled(history, it, stall_after):
    """The stall test at iteration it, for the Python loop and the compiled iterations alike
    (history (>= it + 1,): the residual norm of each iteration of the attempt): from iteration
    stall_after on (0: never), a norm above the first iteration's, or above STALL_RATIO times the
    one STALL_SPAN iterations earlier."""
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
def _subtract_applied(q, v, t, load, contact, c_dofs, c_weights, c_points, plane, mu_s, mu_k, anchors, prev, want_tangent, cK, cD, c_states, c_forces, c_positions, residual, applied):
    """applied = the constant loads plus the contact forces (if `contact`; its tangent blocks into
    cK, cD if want_tangent), then residual -= applied: Scene.evaluate's order of the sums."""
    applied[:] = load
    if contact:
        _ground_kernel(q, v, t, c_dofs, c_weights, c_points, mu_s, mu_k, plane, anchors, prev, want_tangent, applied, cK, cD, c_states, c_forces, c_positions)
    for i in range(residual.size):
        residual[i] -= applied[i]


@njit(cache=True)
def _forces(
    q, v, t, p_dofs, phi, weights, kind, params, thickness, Dm, Db, viscous, Dvf, Dbvf, fe, energy, status,
    load, contact, c_dofs, c_weights, c_points, plane, mu_s, mu_k, anchors, prev, c_states, c_forces, c_positions, residual, applied,
):
    """residual = the plate's forces (with its Kelvin-Voigt force if `viscous`) - applied, applied =
    the constant loads plus the contact forces (if `contact`), as Scene.evaluate sums them. False
    (residual incomplete) if an element failed (status) or an energy is not finite."""
    E = p_dofs.shape[0]
    residual[:] = 0.0
    _forces_range(q, p_dofs, phi, weights, kind, params, thickness, Dm, Db, fe, energy, status, 0, E, viscous, v, Dvf, Dbvf)
    total = 0.0
    for e in range(E):
        if status[e] != 0:
            return False
        total += energy[e]
    if not math.isfinite(total):  # as Plate.check_kernel_outputs: the sum may overflow
        for e in range(E):
            if not math.isfinite(energy[e]):
                return False
    scatter_vectors(fe, p_dofs, residual)
    _subtract_applied(q, v, t, load, contact, c_dofs, c_weights, c_points, plane, mu_s, mu_k, anchors, prev, False, np.empty((0, 0, 0)), np.empty((0, 0, 0)), c_states, c_forces, c_positions, residual, applied)
    return True


@njit(cache=True)
def _iterate(
    q, v, qdd, t, unknowns, beta_p, gamma_p, scale_rows, rtol, atol, it0, max_iterations, stall_after, refactor_contraction, last_rnorm,
    p_dofs, phi, weights, kind, params, thickness, Dm, Db, viscous, Dvf, Dbvf, fe, energy, status,
    load,
    contact, c_dofs, c_weights, c_points, plane, mu_s, mu_k, anchors, prev, c_states, c_forces, c_positions,
    m_indptr, m_indices, m_data,
    ab, piv, kl, ku, order, scale_order, skew_index, skew_gain,
    residual, applied, inertia, r, b, history, forces_given,
):
    """Newton iterations it0, it0 + 1, ... on a banded factorisation (ab, piv, kl, ku, order,
    scale_order, skew_index, skew_gain: Factorization.band_factor, Cholesky if ku < 0, with the
    skew correction if skew_index is not empty, else LU), as GeneralizedAlpha.step's
    loop: returns (outcome, it) at the last iteration.

    Each iteration: the plate's forces (with its Kelvin-Voigt force if `viscous`) scattered into
    residual (n_global,), minus applied = the constant loads `load` plus the contact forces
    (if `contact`); r = (M qdd)[u] + residual[u] and its norms (history[it] = |r|); CONVERGED if
    |r| <= rtol (|M qdd| + |residual|) + atol and it > 0; NOT_CONVERGED at it = max_iterations;
    STALLED by IntegratorSettings.stall_after's test (history[0 .. it0 - 1] filled by the caller);
    else the solve and the update of q, v, qdd; REFACTOR (the caller refactorises at it + 1) if
    |r| > refactor_contraction times the previous iteration's (last_rnorm at it0).
    NONFINITE_RESIDUAL, NONFINITE_SOLVE and KERNEL_FAILURE (an element's status or energy) stop
    at once. residual then holds the forces of the last evaluated iterate; forces_given: iteration
    it0 takes the forces already in residual (evaluated with the tangent) instead of evaluating them.
    """
    n_u = unknowns.size
    previous = last_rnorm
    it = it0
    while True:
        if not (forces_given and it == it0):
            ok = _forces(
                q, v, t, p_dofs, phi, weights, kind, params, thickness, Dm, Db, viscous, Dvf, Dbvf, fe, energy, status,
                load, contact, c_dofs, c_weights, c_points, plane, mu_s, mu_k, anchors, prev, c_states, c_forces, c_positions, residual, applied,
            )
            if not ok:
                return KERNEL_FAILURE, it
        rr, ii, ff = dynamic_residual(m_indptr, m_indices, m_data, qdd, residual, unknowns, inertia, r)
        rnorm = math.sqrt(rr)
        scale = math.sqrt(ii) + math.sqrt(ff)
        history[it] = rnorm
        if not math.isfinite(rnorm):
            return NONFINITE_RESIDUAL, it
        if rnorm <= rtol * scale + atol and it > 0:
            return CONVERGED, it
        if it == max_iterations:
            return NOT_CONVERGED, it
        if stalled(history, it, stall_after):
            return STALLED, it
        for k in range(n_u):
            p = order[k]
            b[k] = (scale_rows * r[p]) * scale_order[k]
        if ku < 0:
            _band_solve(ab, b)
            if skew_index.size:
                _skew_correct(b, skew_index, skew_gain)
        else:
            _band_lu_solve(ab, piv, kl, ku, b)
        finite = True
        for k in range(n_u):
            b[k] = b[k] * scale_order[k]
            if not math.isfinite(b[k]):
                finite = False
        if not finite:
            return NONFINITE_SOLVE, it
        for k in range(n_u):
            d = b[k]
            i = unknowns[order[k]]
            q[i] -= d
            v[i] -= gamma_p * d
            qdd[i] -= beta_p * d
        if previous >= 0.0 and rnorm > refactor_contraction * previous:
            return REFACTOR, it
        previous = rnorm
        it += 1


@njit(cache=True)
def _tangent_pass(
    q, v, t, a, b, m,
    p_dofs, phi, weights, kind, params, thickness, Dm, Db, viscous, Dvf, Dbvf, fe, Ke, energy, status, positions,
    load,
    contact, c_dofs, c_weights, c_points, plane, mu_s, mu_k, anchors, prev, c_states, c_forces, c_positions, cK, cD, c_block_positions, damped,
    mass_data, residual, applied, combined,
):
    """Scene.evaluate's weighted tangent pass for the compiled scenes: combined = m M + a K + b D
    (the plate's weighted tangent with its folded Kelvin-Voigt velocity tangent, then the contact's
    a K_c and b D_c) and residual = plate forces - (loads + contact forces), in Scene.evaluate's
    order. status: the plate kernel's element codes (the caller raises)."""
    E = p_dofs.shape[0]
    for k in range(combined.size):
        combined[k] = m * mass_data[k] if m != 0.0 else 0.0
    residual[:] = 0.0
    Dv = b * Dvf
    Dbv = b * Dbvf
    _tangents_range(q, p_dofs, phi, weights, kind, params, thickness, Dm, Db, fe, Ke, energy, status, 0, E, a, Dv, Dbv, viscous, v, Dvf, Dbvf)
    for e in range(E):
        if status[e] != 0:
            return
    scatter_blocks(Ke, positions, combined)
    scatter_vectors(fe, p_dofs, residual)
    _subtract_applied(q, v, t, load, contact, c_dofs, c_weights, c_points, plane, mu_s, mu_k, anchors, prev, True, cK, cD, c_states, c_forces, c_positions, residual, applied)
    if contact:
        scatter_blocks(cK, c_block_positions, combined, a)
        if damped:
            scatter_blocks(cD, c_block_positions, combined, b)


class CompiledIterations:
    """The compiled iterations of one scene (see the module docstring); build with `of`.

    Holds the scene's kernel data and the work buffers; `run` reads the state-dependent inputs
    (contact history, friction coefficients) at each call.
    """

    def __init__(self, scene, plate, plate_dofs, moduli, positions, load, contact, mass_rows):
        self.scene = scene
        self.plate = plate
        self._positions = positions
        self._plate = (plate_dofs,) + plate.kernel_data()
        self._viscous = moduli is not None
        self._moduli = moduli if moduli is not None else (np.zeros((3, 3)), np.zeros((3, 3)))
        self._load = load
        self.contact = contact
        if contact is not None:
            self._contact = contact.kernel_data(scene)
            self._contact_positions = scene.effect_positions(contact)[0]
            self._contact_damped = contact.normal_damping > 0.0 or contact.tangential_damping > 0.0
            P = contact.n_points
        else:
            self._contact = (np.zeros((0, 3), dtype=np.int64), np.zeros((0, 1)), np.zeros((5, 0)), np.zeros((3, 3)))
            self._contact_positions = np.zeros((0, 3, 3), dtype=np.int64)
            self._contact_damped = False
            P = 0
        width = self._contact[0].shape[1]
        self._contact_blocks = (np.zeros((P, width, width)), np.zeros((P, width, width)))
        self._contact_out = (np.zeros(P, dtype=np.int64), np.zeros((P, 3)), np.zeros((P, 3)))
        self._no_history = (np.zeros((0, 3)), np.zeros(0, dtype=np.int64))
        self._mass = (mass_rows.indptr, mass_rows.indices, mass_rows.data)
        E = plate_dofs.shape[0]
        n, n_u = scene.n_coordinates, scene.unknowns.size
        self._plate_out = (np.empty((E, 27)), np.empty(E), np.zeros(E, dtype=np.int64))
        self._Ke = np.empty((E, 27, 27))
        self._mass_data = scene.mass_data
        self.residual = np.empty(n)
        self._work = (np.empty(n), np.empty(n_u), np.empty(n_u), np.empty(n_u))

    @classmethod
    def of(cls, scene, mass_rows) -> "CompiledIterations | None":
        """The compiled iterations of `scene` (mass_rows: its mass matrix's unknown rows, CSR), or
        None if the scene has constraints or a force without a compiled kernel here."""
        from physics.bodies.plate import Plate

        if scene.constraints:
            return None
        bodies = scene.internal_force_bodies()
        if len(bodies) != 1 or not isinstance(bodies[0][0], Plate):
            return None
        plate, dofs, moduli, positions = bodies[0]
        load = np.zeros(scene.n_coordinates)
        contact = None
        for effect in scene.effects:
            if scene.is_folded(effect):
                continue
            if type(effect) is Gravity:
                effect.add_force(EvaluationContext(scene, scene.reference, None, 0.0, 1.0, {}), load)  # constant
            elif type(effect) is GroundContact and contact is None and effect.kernel_data(scene) is not None:
                contact = effect
            else:
                return None
        if contact is not None and any(type(e) is Gravity for e in scene.effects[scene.effects.index(contact) :]):
            return None  # the loads must come before the contact, as the Python loop adds them
        return cls(scene, plate, np.ascontiguousarray(dofs), moduli, positions, load, contact, mass_rows)

    def run(self, q, v, qdd, t, extras, coefficients, tolerances, it0, max_iterations, stall_after, refactor_contraction, last_rnorm, factor, history, forces_given=False):
        """Iterations it0, ... on `factor` (Factorization.band_factor),
        updating q, v, qdd in place; returns (outcome, it) of _iterate.

        coefficients: (beta', gamma', beta h^2); tolerances: (rtol, atol); history: (max_iterations
        + 1,) residual norms by iteration, filled from it0; last_rnorm: the norm of iteration it0 - 1
        for the contraction test (-1: none). self.residual holds the last iterate's forces; with
        forces_given, iteration it0 starts from the forces already there.
        """
        c = self.contact
        anchors, prev, mu_s, mu_k = self._contact_state(extras)
        beta_p, gamma_p, scale_rows = coefficients
        dofs, phi, weights, kind, params, thickness, Dm, Db = self._plate
        applied, inertia, r, b = self._work
        return _iterate(
            q, v, qdd, float(t), self.scene.unknowns, beta_p, gamma_p, scale_rows, tolerances[0], tolerances[1], it0, max_iterations, stall_after, refactor_contraction, last_rnorm,
            dofs, phi, weights, kind, params, thickness, Dm, Db, self._viscous, self._moduli[0], self._moduli[1], *self._plate_out,
            self._load,
            c is not None, *self._contact, mu_s, mu_k, anchors, prev, *self._contact_out,
            *self._mass,
            *factor,
            self.residual, applied, inertia, r, b, history, forces_given,
        )

    def _contact_state(self, extras):
        """(anchors, last states, mu_s, mu_k) of the contact at a state (its history in extras)."""
        c = self.contact
        if c is None:
            return self._no_history + (0.0, 0.0)
        h = extras[c.history_key]
        return h.anchor, h.state, c.mu_s, c.mu_k

    def tangent_evaluation(self, q, v, t, extras, weights) -> ForceEvaluation:
        """Scene.evaluate(ctx, True, tangent_weights=weights) at (q, v, t, extras), bitwise: the
        same kernels, scatters and sums in the same order, in one compiled call (weights: the
        three (a, b, c) of GeneralizedAlpha.iteration_weights, c the mass weight). Raises the plate's errors as the scene does."""
        c = self.contact
        anchors, prev, mu_s, mu_k = self._contact_state(extras)
        a, b, m = weights
        dofs, phi, w, kind, params, thickness, Dm, Db = self._plate
        fe, energy, status = self._plate_out
        residual, combined = np.empty(self.scene.n_coordinates), np.empty(self._mass_data.size)
        applied = self._work[0]
        Dvf, Dbvf = self._moduli
        _tangent_pass(
            q, v, float(t), float(a), float(b), float(m),
            dofs, phi, w, kind, params, thickness, Dm, Db, self._viscous, Dvf, Dbvf, fe, self._Ke, energy, status, self._positions,
            self._load,
            c is not None, *self._contact, mu_s, mu_k, anchors, prev, *self._contact_out, *self._contact_blocks, self._contact_positions, self._contact_damped,
            self._mass_data, residual, applied, combined,
        )
        self.plate.check_kernel_outputs(status, energy)
        return ForceEvaluation(residual, None, None, float(energy.sum()), combined)

    def raise_kernel_failure(self) -> None:
        """The plate's own error for a KERNEL_FAILURE outcome (its element status and energies)."""
        _, energy, status = self._plate_out
        self.plate.check_kernel_outputs(status, energy)
        raise AssertionError("KERNEL_FAILURE without a failed element or non-finite energy")
