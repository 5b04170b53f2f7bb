"""Generalised-alpha time integration (Chung & Hulbert 1993) with holonomic constraints in the
Arnold-Bruls form (Multibody Syst. Dyn. 18 (2007) 185) and prescribed coordinates
(docs/formulation.md section 'Generalised-alpha').

System: M qdd + C_q^T lambda + Q_int(q) - f(q, v, t) = 0,  C(q, t) = 0, over the unknowns; the
prescribed coordinates take q, v, qdd from the scene's drivers. A step predicts, runs the Newton
iterations (physics/integrators/newton.py: one compiled loop, which asks this module for what
compiled code cannot do) and accepts; the adaptive stepper cuts failed steps and grows the step
after successes. The step takes a State and returns a new State: there is no hidden state, so
reset, snapshots and determinism are trivial.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from physics.compiled_call import CompiledCall
from physics.effects.base import EvaluationContext
from physics.errors import ConvergenceError, NonFiniteStateError, PhysicsError
from physics.force_terms import ConstantForce
from physics.integrators import newton
from physics.integrators.newton import STALL_SPAN, Iterate, MassRows, NewtonControl, NewtonWork, StepCoefficients, newton_iterations
from physics.solvers.factorization import EMPTY_BAND_FACTOR, Factorization


def _stalled(t: float, h: float, it: int, history: list) -> ConvergenceError:
    return ConvergenceError(
        f"generalised-alpha Newton stalled: |r| = {history[it]:.3g} at iteration {it} against {history[0]:.3g} at the first and "
        f"{history[it - STALL_SPAN]:.3g} {STALL_SPAN} iterations earlier",
        time=t, step_size=h, iterations=it, residual_history=history,
    )


def _not_converged(max_iterations: int, t: float, h: float, history: list) -> ConvergenceError:
    return ConvergenceError(
        f"generalised-alpha Newton did not converge in {max_iterations} iterations", time=t, step_size=h, iterations=max_iterations, residual_history=history
    )


# Modified Newton refactorises when an iteration with a reused factorisation reduces the residual
# norm by less than this factor.
REFACTOR_CONTRACTION = 0.5

NEWTON_MODES = ("full", "modified", "per-step")

# The force terms passed to the Newton core of a scene whose forces it does not evaluate (never read).
_NO_TERMS = (ConstantForce(np.zeros(0, dtype=np.int64), np.zeros(0)),)


@dataclass(frozen=True)
class State:
    """A dynamic state: plain arrays.

    Attributes:
        t: time [s].
        q, v: (n_global,) coordinates and velocities.
        a: (n_global,) algorithmic (pseudo-) acceleration of generalised-alpha.
        qdd: (n_global,) acceleration.
        lam: (n_multipliers,) Lagrange multipliers.
        h: the step size the adaptive stepper will try next [s].
        extras: named extras carried with the state (driver command filters, contact history,
            accumulators); treated as immutable: a step returns a new dict.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    qdd: np.ndarray
    lam: np.ndarray
    h: float
    extras: dict = field(default_factory=dict)


@dataclass(frozen=True)
class IntegratorSettings:
    """Accuracy and robustness knobs of generalised-alpha.

    Attributes:
        rho_inf: spectral radius at infinite frequency in [0, 1] (1: no numerical dissipation).
        newton: "full" (exact tangent every iteration), "modified" (reuse a factorisation
            across iterations and steps of equal size; refactorise when convergence slows) or
            "per-step" (factorise once per step, at the predicted state, and reuse it in that
            step's iterations; refactorise when convergence slows). "per-step" suits scenes whose
            tangent moves between steps (contact, material damping of a driven fin: a factorisation
            from an earlier step, often made at a far-off iterate, then needs ~6 iterations per
            step against ~3.6, docs/performance.md); "modified" suits smooth ones (a fin in air).
        rtol, atol: |r| <= rtol * (sum of the norms of the force terms) + atol [N].
        constraint_tol: |C| <= constraint_tol (constraint units: m, or 1 for rigidity).
        max_iterations: Newton iterations per attempt.
        stall_after: from this iteration on, an attempt whose residual norm exceeds the first
            iteration's, or more than half the norm STALL_SPAN iterations earlier
            (newton.stalled; a contraction worse than 0.84 per iteration), stops at once and the
            step is cut, as it would be after max_iterations (0: never). Stick-slip switching
            makes such attempts cycle until max_iterations; stopping them at iteration 7 made the
            crawl 10-14 % faster (docs/performance.md, "The crawl over a whole gait period").
        h_min, h_max: step-size bounds of the adaptive stepper [s].
        grow_after: successful steps at one size before it doubles (up to h_max).
        error_tolerance: optional bound on the local error estimate of a converged step,
            h^2 |beta - 1/6| max_u |qdd_{n+1} - qdd_n| (Zienkiewicz & Xie 1991: the position
            update's error against a third-order expansion) [m for positions, 1 for slopes]; a step
            above it is rejected and halved like a non-converged one. None: no error control (a
            step is accepted once Newton converges).
        compiled_iterations: the Newton core evaluates the forces itself where the scene's force
            terms are all compiled (and it has no constraints), and solves with band factors
            itself; False: every evaluation through Scene.evaluate and every solve through
            Factorization.solve (LAPACK), the same iterations (results equal to round-off: the
            band sweeps differ from LAPACK's).
    """

    rho_inf: float = 0.8
    newton: str = "full"
    rtol: float = 1e-8
    atol: float = 1e-10
    constraint_tol: float = 1e-10
    max_iterations: int = 15
    stall_after: int = 7
    h_min: float = 1e-7
    h_max: float = 1e-2
    grow_after: int = 4
    error_tolerance: float | None = None
    compiled_iterations: bool = True

    def __post_init__(self) -> None:
        if not (0.0 <= self.rho_inf <= 1.0):
            raise ValueError(f"rho_inf must lie in [0, 1], got {self.rho_inf!r}")
        if self.newton not in NEWTON_MODES:
            raise ValueError(f"newton must be one of {', '.join(NEWTON_MODES)}, got {self.newton!r}")
        if not (0.0 < self.h_min <= self.h_max):
            raise ValueError(f"need 0 < h_min <= h_max, got h_min={self.h_min!r}, h_max={self.h_max!r}")
        if self.max_iterations < 1 or self.grow_after < 1:
            raise ValueError("max_iterations and grow_after must be >= 1")
        if self.stall_after != 0 and self.stall_after < STALL_SPAN:
            raise ValueError(f"stall_after must be 0 (off) or >= {STALL_SPAN}, got {self.stall_after!r}")
        if self.error_tolerance is not None and not (math.isfinite(self.error_tolerance) and self.error_tolerance > 0.0):
            raise ValueError(f"error_tolerance must be None or a finite number > 0, got {self.error_tolerance!r}")

    @property
    def coefficients(self) -> tuple[float, float, float, float]:
        """(alpha_m, alpha_f, gamma, beta) of Chung & Hulbert for rho_inf."""
        r = self.rho_inf
        am = (2.0 * r - 1.0) / (r + 1.0)
        af = r / (r + 1.0)
        gamma = 0.5 + af - am
        beta = 0.25 * (gamma + 0.5) ** 2
        return am, af, gamma, beta


@dataclass
class StepStatistics:
    """Cumulative counters of an integrator (for benchmarks; no physics depends on them).

    Attributes:
        steps, rejected, iterations, factorizations: accepted steps, rejected attempts, Newton
            iterations of the accepted steps, factorisations.
        assembly_seconds, factorization_seconds, solve_seconds: time in the evaluations, the
            factorisations and the solves the Newton core asked for.
        compiled_seconds: time in the Newton core's calls (its own force passes, solves and updates).
        compiled_iterations: iterations whose forces the core evaluated itself.
        factorization_methods: {Factorization.method: count}.
    """

    steps: int = 0
    rejected: int = 0
    iterations: int = 0
    factorizations: int = 0
    assembly_seconds: float = 0.0
    factorization_seconds: float = 0.0
    solve_seconds: float = 0.0
    compiled_seconds: float = 0.0
    compiled_iterations: int = 0
    factorization_methods: dict = field(default_factory=dict)


class GeneralizedAlpha:
    """The integrator of a scene.

    Args:
        scene: the Scene.
        settings: IntegratorSettings.
    """

    def __init__(self, scene, settings: IntegratorSettings | None = None):
        self.scene = scene
        self.settings = s = settings or IntegratorSettings()
        self.stats = StepStatistics()
        self._factor = None  # modified and per-step Newton: (h, Factorization) in use
        # (n_global,) elastic + effect forces (Q_int - f_applied, no inertia) at the state step()
        # returned last: its converged evaluation, for reactions without another evaluation.
        self.last_residual: np.ndarray | None = None
        self.mass = self._mass_rows()
        self.control = NewtonControl(float(s.rtol), float(s.atol), float(s.constraint_tol), int(s.max_iterations), int(s.stall_after), REFACTOR_CONTRACTION)
        n, n_u, m = scene.n_coordinates, scene.unknowns.size, scene.n_multipliers
        self._work = NewtonWork(
            np.empty(n), np.zeros(n), np.empty(scene.pattern.nnz), np.empty(n_u), np.empty(n_u), np.zeros(n_u), np.zeros(m),
            np.empty(n_u + m), np.empty(n_u + m), np.empty(n_u + m), np.empty(s.max_iterations + 1), np.zeros(newton.CURSOR_SIZE, dtype=np.int64),
        )
        # The core evaluates the forces of a compiled scene itself; constraints need Python.
        self.compiled_forces = bool(s.compiled_iterations and scene.compiled and not scene.constraints)
        self._matrix = None  # the iteration matrix's values of the last requested tangent evaluation
        self._core = CompiledCall(newton_iterations)

    def _mass_rows(self) -> MassRows:
        """The scene's mass matrix rows of the unknowns (CSR) and its values on the pattern."""
        rows = self.scene.mass_matrix[self.scene.unknowns].tocsr()
        return MassRows(rows.indptr, rows.indices, rows.data, self.scene.mass_data)

    def _refresh_mass(self, ctx: EvaluationContext) -> None:
        """With mass effects (added mass), the mass at ctx, held over the step that starts there."""
        if self.scene.refresh_mass(ctx):
            self.mass = self._mass_rows()

    # ---- initial state ----------------------------------------------------------------------
    def initial_state(self, q=None, v=None, t: float = 0.0, extras: dict | None = None, h: float | None = None) -> State:
        """A state at rest (or at q, v) with consistent accelerations and multipliers.

        Solves [M C_q^T; C_q 0] [qdd; lambda] = [f - Q_int; -(C_q v)_q v] over the unknowns, with the
        prescribed coordinates' motion from the drivers at t.
        """
        sc = self.scene
        extras = dict(extras or {})
        q = sc.reference.copy() if q is None else np.array(q, dtype=float)
        v = np.zeros(sc.n_coordinates) if v is None else np.array(v, dtype=float)
        if q.shape != (sc.n_coordinates,) or v.shape != (sc.n_coordinates,):
            raise ValueError(f"q and v must have shape ({sc.n_coordinates},)")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ValueError("initial q and v must be finite")
        qp, vp, ap = sc.prescribed_motion(t, extras)
        q[sc.prescribed], v[sc.prescribed] = qp, vp
        qdd = np.zeros(sc.n_coordinates)
        qdd[sc.prescribed] = ap
        extras = sc.with_history(EvaluationContext(sc, q, v, t, 1.0, extras))
        self._refresh_mass(EvaluationContext(sc, q, v, t, 1.0, extras))
        ev = sc.evaluate(EvaluationContext(sc, q, v, t, 1.0, extras), want_tangent=False)
        data = sc.mass_data.copy()
        lam0 = np.zeros(sc.n_multipliers)
        sc.constraint_terms(q, lam0, t, data)
        u = sc.unknowns
        rhs_q = -(ev.residual + sc.mass_matrix @ qdd)[u]
        rhs_c = -sc.constraint_gamma(q, v)
        if sc.n_multipliers:
            # The prescribed accelerations enter the constraints' acceleration level too.
            rhs_c = rhs_c - self._constraint_jacobian_times(q, qdd, t)
        fact = Factorization(sc.pattern.matrix(data), "the mass matrix (consistent initial accelerations)", sc.n_multipliers)
        sol = fact.solve(np.concatenate([rhs_q, rhs_c]))
        qdd[u] = sol[: u.size]
        lam = sol[u.size :]
        h0 = self.settings.h_max if h is None else float(h)
        return State(t=float(t), q=q, v=v, a=qdd.copy(), qdd=qdd, lam=lam, h=h0, extras=extras)

    def _constraint_jacobian_times(self, q, x, t) -> np.ndarray:
        out = []
        for c in self.scene.constraints:
            out.append(c.jacobian(q) @ x[c.dofs])
        return np.concatenate(out) if out else np.zeros(0)

    # ---- one step ---------------------------------------------------------------------------
    def step(self, state: State, h: float) -> State:
        """One generalised-alpha step of size h from `state`; raises ConvergenceError on failure."""
        sc, s = self.scene, self.settings
        am, af, gamma, beta = s.coefficients
        h = float(h)
        t1 = state.t + h
        u = sc.unknowns
        extras = state.extras
        if sc.mass_effects:  # added mass at the step's start, held over the step
            self._refresh_mass(EvaluationContext(sc, state.q, state.v, state.t, 1.0, extras))
        # Predict: the previous acceleration is the guess for qdd_{n+1}; q and v follow from the
        # Newmark formulas with a_{n+1} = a_tilde + c_qdd qdd_{n+1}; the prescribed coordinates
        # from the drivers; the scaled multipliers beta h^2 lambda carried over.
        a_tilde = (af * state.qdd - am * state.a) / (1.0 - am)
        c_qdd = (1.0 - af) / (1.0 - am)
        q_base = state.q + h * state.v + h * h * (0.5 - beta) * state.a + h * h * beta * a_tilde
        v_base = state.v + h * (1.0 - gamma) * state.a + h * gamma * a_tilde
        qdd = state.qdd.copy()
        qp, vp, ap = sc.prescribed_motion(t1, extras)
        qdd[sc.prescribed] = ap
        q = q_base + h * h * beta * c_qdd * qdd
        v = v_base + h * gamma * c_qdd * qdd
        q[sc.prescribed], v[sc.prescribed] = qp, vp
        iterate = Iterate(q, v, qdd, beta * h * h * state.lam)
        coefficients = StepCoefficients((1.0 - am) / (h * h * beta * (1.0 - af)), gamma / (h * beta), beta * h * h, *self.iteration_weights(h))
        # Newton: residual r = M qdd + C_q^T lambda - f, iteration matrix
        # S = beta h^2 (beta' M + gamma' D + K), solve, update, until the unscaled residual converges.
        residual, iterations, history = self._newton(iterate, coefficients, t1, h, extras)
        # Local error control (optional): reject a converged step whose error estimate is too large.
        if s.error_tolerance is not None:
            error = h * h * abs(beta - 1.0 / 6.0) * float(np.max(np.abs(qdd[u] - state.qdd[u]), initial=0.0))
            if not error <= s.error_tolerance:
                raise ConvergenceError(
                    f"local error estimate {error:.3g} exceeds error_tolerance = {s.error_tolerance:.3g}",
                    time=t1,
                    step_size=h,
                    iterations=iterations,
                    residual_history=history,
                )
        # Accept: the algorithmic acceleration, the multipliers unscaled, the history committed.
        self.stats.steps += 1
        self.stats.iterations += iterations
        self.last_residual = residual
        a1 = a_tilde + c_qdd * qdd
        if sc.history_effects:
            extras = sc.commit_history(EvaluationContext(sc, q, v, t1, 1.0, extras))
        return State(t=t1, q=q, v=v, a=a1, qdd=qdd, lam=iterate.lam_s / coefficients.scale_rows, h=state.h, extras=extras)

    def _newton(self, iterate: Iterate, coefficients: StepCoefficients, t1: float, h: float, extras: dict):
        """The step's Newton iterations (physics/integrators/newton.py), iterate updated in place.
        Returns (the converged forces Q_int - f (n_global,), iterations, residual history); raises
        what the iterations failed on. Answers the core's requests: the forces of a scene the
        core does not evaluate, the factorisation, the solves without band factors."""
        sc, s, stats = self.scene, self.settings, self.stats
        work = self._work
        cursor = work.cursor
        cursor[:] = 0
        # A factorisation made for a step size within 1e-6 of h is reused (modified Newton): the
        # last step of an advance() lands on t_end with h plus round-off, and refactorising for
        # that costs more than the 1e-6 relative change of the matrix could. Per-step and full
        # Newton factorise at the first iteration.
        reused = s.newton == "modified" and self._factor is not None and abs(self._factor[0] - h) <= 1e-6 * h
        fact = self._factor[1] if reused else None
        band = fact.band_factor() if reused and s.compiled_iterations else None
        cursor[newton.FACTOR_IN_USE] = reused
        cursor[newton.BANDED] = band is not None
        cursor[newton.KEEP_FACTOR] = s.newton != "full"
        cursor[newton.COMPILED_FORCES] = self.compiled_forces
        cursor[newton.COMPILED_SOLVES] = s.compiled_iterations
        terms = sc.force_terms(extras) if self.compiled_forces else _NO_TERMS
        weights = (coefficients.a, coefficients.b, coefficients.c)
        u = sc.unknowns
        while True:
            t0 = _time.perf_counter()
            outcome = self._core(terms, u, t1, self.mass, self.control, coefficients, iterate, EMPTY_BAND_FACTOR if band is None else band, work)
            stats.compiled_seconds += _time.perf_counter() - t0
            if cursor[newton.DROPPED]:
                cursor[newton.DROPPED] = 0
                self._factor = None  # convergence slowed: the next iteration refactorises
            if outcome == newton.NEEDS_FORCES or outcome == newton.NEEDS_TANGENT:
                t0 = _time.perf_counter()
                self._evaluate(iterate, t1, extras, outcome == newton.NEEDS_TANGENT or bool(cursor[newton.WANT_TANGENT]), outcome == newton.NEEDS_FORCES, weights, coefficients.scale_rows)
                stats.assembly_seconds += _time.perf_counter() - t0
            elif outcome == newton.NEEDS_FACTORISATION:
                fact = self._factorise(iterate, h)
                band = fact.band_factor() if s.compiled_iterations else None
                cursor[newton.FACTOR_IN_USE] = 1
                cursor[newton.BANDED] = band is not None
            elif outcome == newton.NEEDS_SOLVE:
                t0 = _time.perf_counter()
                work.dx[:] = fact.solve(work.rhs)
                stats.solve_seconds += _time.perf_counter() - t0
            else:
                break
        it = int(cursor[newton.IT])
        stats.compiled_iterations += int(cursor[newton.FORCE_PASSES])
        history = work.history[: it + 1].tolist()
        if outcome == newton.CONVERGED:
            return work.residual.copy(), it, history
        if outcome == newton.NONFINITE_RESIDUAL:
            raise NonFiniteStateError(f"non-finite residual at t = {t1:.6g} s")
        if outcome == newton.NONFINITE_SOLVE:
            raise NonFiniteStateError("the linear solve of a Newton step produced NaN or Inf")
        if outcome == newton.TERM_FAILURE:
            sc.raise_term_failure(int(cursor[newton.FAILED_TERM]), terms)
        self._factor = None
        if outcome == newton.NOT_CONVERGED:
            raise _not_converged(s.max_iterations, t1, h, history)
        raise _stalled(t1, h, it, history)

    def _evaluate(self, iterate: Iterate, t1: float, extras: dict, want_tangent: bool, forces: bool, weights, scale_rows: float) -> None:
        """The core's NEEDS_FORCES / NEEDS_TANGENT: Scene.evaluate at the iterate (forces: the
        residual and the constraint terms into the core's buffers; want_tangent: the iteration
        matrix without the constraints' blocks, kept for _factorise, which adds them)."""
        sc, work = self.scene, self._work
        ev = sc.evaluate(EvaluationContext(sc, iterate.q, iterate.v, t1, 1.0, extras), want_tangent, tangent_weights=weights)
        if want_tangent:
            self._matrix = ev.combined  # for _factorise (the core never reads the matrix)
        if forces:
            np.copyto(work.residual, ev.residual)
            if sc.constraints:
                g, cforce = sc.constraint_terms(iterate.q, iterate.lam_s / scale_rows, t1, None)
                work.g[:] = g
                work.cforce[:] = cforce[sc.unknowns]

    def _factorise(self, iterate: Iterate, h: float) -> Factorization:
        """The core's NEEDS_FACTORISATION: the iteration matrix (the tangent pass's values, from
        the core's own pass or from the last requested evaluation, plus the constraints' blocks)
        factorised; kept for later iterations and steps unless full Newton."""
        sc, s, stats = self.scene, self.settings, self.stats
        t0 = _time.perf_counter()
        data = self._work.combined if self.compiled_forces else self._matrix
        if sc.constraints:
            sc.constraint_matrix(iterate.q, iterate.lam_s, data)
        stats.assembly_seconds += _time.perf_counter() - t0
        t0 = _time.perf_counter()
        # Modified and per-step Newton reuse the factorisation for iterates it was not formed at,
        # so an approximate one serves them as well: the symmetric part (friction's slip tangent
        # is the only non-symmetric term) by banded Cholesky where it applies.
        fact = Factorization.of_pattern(sc.pattern, data, "the generalised-alpha iteration matrix", sc.n_multipliers, symmetric_approximation=s.newton != "full")
        stats.factorization_seconds += _time.perf_counter() - t0
        stats.factorizations += 1
        stats.factorization_methods[fact.method] = stats.factorization_methods.get(fact.method, 0) + 1
        if s.newton != "full":
            self._factor = (h, fact)
        return fact

    def iteration_weights(self, h: float) -> tuple[float, float, float]:
        """(beta h^2, gamma h, (1 - am)/(1 - af)): Scene.evaluate's tangent_weights for the
        scaled iteration matrix beta h^2 (beta' M + gamma' D + K) = (1-am)/(1-af) M + gamma h D +
        beta h^2 K, formed by the scene in one pass (ForceEvaluation.combined; a plate's
        Kelvin-Voigt damping inside its elastic tangent kernel)."""
        am, af, gamma, beta = self.settings.coefficients
        return (beta * h * h, gamma * h, (1.0 - am) / (1.0 - af))

    # ---- adaptive stepping ------------------------------------------------------------------
    def advance(self, state: State, t_end: float, on_step=None) -> State:
        """Integrate from state.t to t_end with adaptive steps.

        A failed step (no convergence, a folded element, NaN) is halved and retried; after
        `grow_after` successes the step doubles again, up to h_max. The last step is shortened to
        land on t_end. Raises ConvergenceError with the time, step size and residual history when
        a step below h_min fails.

        Args:
            on_step: optional callback(state) after every accepted step (measurements, recording).
        """
        s = self.settings
        h = min(max(state.h, s.h_min), s.h_max)
        successes = 0
        while state.t < t_end:
            remaining = t_end - state.t
            # Absorb a remainder below a millionth of a step into this step (no sliver steps).
            last = remaining <= h * (1.0 + 1e-6)
            h_try = remaining if last else h
            try:
                new = self.step(state, h_try)
            except PhysicsError as exc:
                # A singular iteration matrix here (it contains the mass matrix) means the Newton
                # iterate ran away, like a non-converged step: cut the step as well.
                self.stats.rejected += 1
                self._factor = None
                h = 0.5 * h_try
                successes = 0
                if h < s.h_min:
                    hist = exc.residual_history if isinstance(exc, ConvergenceError) else []
                    raise ConvergenceError(
                        f"time step fell below h_min = {s.h_min:.3g} s ({exc.__class__.__name__}: {exc})",
                        time=state.t + h_try,
                        step_size=h_try,
                        iterations=getattr(exc, "iterations", 0),
                        residual_history=hist,
                    ) from exc
                continue
            # The step's state with the stepper's next h (and t_end exactly on the last step);
            # built directly (dataclasses.replace costs ~20 us per call).
            state = State(t_end if last else new.t, new.q, new.v, new.a, new.qdd, new.lam, h, new.extras)
            if on_step is not None:
                on_step(state)
            if not last:
                successes += 1
                if successes >= s.grow_after and h < s.h_max:
                    h = min(2.0 * h, s.h_max)
                    successes = 0
        return state
