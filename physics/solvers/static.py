"""Static equilibrium: Newton-Raphson with load stepping, step cutting and a line search.

Residual r(q) = Q_int(q) - lambda f over the unknowns; supports move from the reference to their
targets as lambda goes 0 -> 1. Each requested load level is reached through as many sub-steps as
the solve needs: a failed sub-step is halved and retried, and sub-steps grow back after easy
convergence. What cannot be rescued raises ConvergenceError; a NaN never leaves this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from physics.effects.base import EvaluationContext
from physics.errors import ConvergenceError, NonFiniteStateError, PhysicsError, SingularSystemError
from physics.scene import Scene
from physics.solvers.factorization import Factorization


@dataclass(frozen=True)
class StaticState:
    """One converged load level.

    Attributes:
        load_factor: lambda [-].
        q: (n_global,) coordinates.
        iterations: Newton iterations of the last sub-step.
        residual_norm: final |r| over the unknowns [N].
        strain_energy: [J].
        reactions: (n_prescribed,) generalised reaction forces on the prescribed coordinates
            (Q_int - f there), ordered as scene.prescribed [N, N m].
    """

    load_factor: float
    q: np.ndarray
    iterations: int
    residual_norm: float
    strain_energy: float
    reactions: np.ndarray


@dataclass
class StaticSolution:
    scene: Scene
    states: list[StaticState] = field(default_factory=list)
    substeps: int = 0
    newton_iterations: int = 0

    @property
    def final(self) -> StaticState:
        return self.states[-1]

    def body_coordinates(self, body, state: StaticState | None = None) -> np.ndarray:
        return (state or self.final).q[self.scene.body_slice(body)]

    def positions(self, body, nodes=None, state: StaticState | None = None) -> np.ndarray:
        """(n, 3) nodal positions [m] of `body` at `state` (default: the final one)."""
        return body.positions(self.body_coordinates(body, state), nodes)


@dataclass(frozen=True)
class NewtonSettings:
    """Tolerances of the static Newton solve.

    line_search: "safeguard" (default: full Newton steps, halved only when the trial state fails:
    a folded element or NaN), "energy" (the energy line search, `_line_search`, which helps
    snap-through-like solves but slows the elastica-type solves measured in docs/performance.md),
    or "none".
    Convergence: |r|_2 <= rtol * (|lambda f|_2 + |reactions|_2) + atol over the unknowns, or a
    correction below 1e-13 relative (round-off floor) after at least one iteration.
    """

    rtol: float = 1e-9
    atol: float = 1e-12
    max_iterations: int = 30
    line_search: str = "safeguard"
    max_cuts: int = 12
    growth: float = 1.5
    max_substeps: int = 2000
    min_step: float = 1e-9

    def __post_init__(self) -> None:
        if self.line_search not in ("safeguard", "energy", "none"):
            raise ValueError(f"line_search must be 'safeguard', 'energy' or 'none', got {self.line_search!r}")
        for name in ("rtol", "atol"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations!r}")


def _ctx(scene, q, lam, t=0.0, extras=None):
    return EvaluationContext(scene=scene, q=q, v=None, t=t, load_factor=lam, extras=extras)


def _set_prescribed(scene: Scene, q: np.ndarray, lam: float, start: np.ndarray, target: np.ndarray) -> None:
    q[scene.prescribed] = scene.static_prescribed(lam, start, target)


def _force_scale(scene: Scene, q: np.ndarray, lam: float, residual: np.ndarray, te=(0.0, None)) -> float:
    applied = np.zeros(scene.n_coordinates)
    ctx = _ctx(scene, q, lam, *te)
    for eff in scene.effects:
        eff.evaluate(ctx, applied, False)
    return float(np.linalg.norm(applied[scene.unknowns]) + np.linalg.norm(residual[scene.prescribed]))


def _directional_residual(scene, q, lam, dq, step, te=(0.0, None)):
    """G(step) = dq . r(q - step dq) over the unknowns; +inf where the trial state fails."""
    trial = q.copy()
    trial[scene.unknowns] -= step * dq
    try:
        r = scene.evaluate(_ctx(scene, trial, lam, *te), want_tangent=False).residual[scene.unknowns]
    except PhysicsError:
        return np.inf
    g = float(dq @ r)
    return g if np.isfinite(g) else np.inf


def _safeguard_step(scene, q, lam, dq, te=(0.0, None)) -> float:
    """The full step, halved (down to 1/16) while the trial state fails to evaluate."""
    step = 1.0
    while step > 1.0 / 16.0 and not np.isfinite(_directional_residual(scene, q, lam, dq, step, te)):
        step *= 0.5
    return step


def _line_search(scene, q, lam, dq, r, te=(0.0, None)) -> float:
    """Step length along -dq by the classical energy line search (Matthies & Strang 1979).

    G(s) = dq . r(q - s dq) is the slope of the energy along the step; the full step is kept when
    |G(1)| <= 0.8 |G(0)| (the usual case near the solution, preserving quadratic convergence),
    otherwise a few regula-falsi steps seek G(s) = 0 in [1/16, 1]. Trial states that fail (a
    folded element, NaN) halve the step.
    """
    g0 = float(dq @ r)
    step = 1.0
    g1 = _directional_residual(scene, q, lam, dq, step, te)
    while not np.isfinite(g1) and step > 1.0 / 16.0:
        step *= 0.5
        g1 = _directional_residual(scene, q, lam, dq, step, te)
    if not np.isfinite(g1) or g0 <= 0.0 or abs(g1) <= 0.8 * abs(g0) or g1 <= 0.0 and step < 1.0:
        return step
    if g1 > 0.0:
        return step  # energy still decreasing at the full step: no reason to shorten it
    lo, glo, hi, ghi = 0.0, g0, step, g1
    for _ in range(5):
        s_new = hi - ghi * (hi - lo) / (ghi - glo)
        s_new = min(max(s_new, 1.0 / 16.0), hi)
        g_new = _directional_residual(scene, q, lam, dq, s_new, te)
        if not np.isfinite(g_new):
            break
        if abs(g_new) <= 0.5 * abs(g0):
            return s_new
        if g_new > 0.0:
            lo, glo = s_new, g_new
        else:
            hi, ghi = s_new, g_new
    return max(min(s_new, 1.0), 1.0 / 16.0)


def _newton(scene: Scene, q: np.ndarray, lam: float, s: NewtonSettings, te=(0.0, None)):
    """Newton iterations at a fixed load factor. Returns (q, iterations, history, evaluation) or raises."""
    u = scene.unknowns
    history: list[float] = []
    ev = scene.evaluate(_ctx(scene, q, lam, *te), want_tangent=True)
    for it in range(s.max_iterations + 1):
        r = ev.residual[u]
        rnorm = float(np.linalg.norm(r))
        history.append(rnorm)
        if not np.isfinite(rnorm):
            raise NonFiniteStateError("non-finite residual")
        tol = s.rtol * _force_scale(scene, q, lam, ev.residual, te) + s.atol
        if rnorm <= tol:
            return q, it, history, ev
        if it == s.max_iterations:
            break
        fact = Factorization(scene.pattern.matrix(ev.tangent), "the static tangent stiffness")
        dq = fact.solve(r)
        if s.line_search == "energy":
            step = _line_search(scene, q, lam, dq, r, te)
        elif s.line_search == "safeguard":
            step = _safeguard_step(scene, q, lam, dq, te)
        else:
            step = 1.0
        q = q.copy()
        q[u] -= step * dq
        ev = scene.evaluate(_ctx(scene, q, lam, *te), want_tangent=True)
        if np.max(np.abs(step * dq)) <= 1e-13 * (1.0 + np.max(np.abs(q[u]))):
            history.append(float(np.linalg.norm(ev.residual[u])))
            return q, it + 1, history, ev
    raise ConvergenceError(
        f"Newton did not converge in {s.max_iterations} iterations",
        load_factor=lam,
        iterations=s.max_iterations,
        residual_history=history,
    )


def solve_static(scene: Scene, load_steps: int = 10, settings: NewtonSettings | None = None, q_start: np.ndarray | None = None, load_factors=None, time: float = 0.0, extras: dict | None = None) -> StaticSolution:
    """Solve the static equilibrium of `scene` from load factor 0 to 1.

    Args:
        scene: the Scene (its effects are the loads; its supports' targets are reached at 1).
        load_steps: number of equal load levels (ignored if `load_factors` is given).
        settings: NewtonSettings.
        q_start: initial coordinates (default: the reference).
        load_factors: increasing levels in (0, 1] at which states are returned.
        time, extras: the time [s] and state extras at which driven coordinates and load time
            functions are evaluated (the fin's formation solves at a ray pose).
    Prescribed coordinates move from their values in q_start to their targets along their
        supports' paths (physics/boundary.py: linear, great circles for whole slopes, rotations),
        in load steps short enough that no prescribed slope turns by more than
        physics.boundary.MAX_STEP_ANGLE per step.
    Returns:
        StaticSolution with one StaticState per requested load level.
    Raises:
        ConvergenceError when step cutting cannot rescue a level; SingularSystemError for a
        singular tangent (free rigid-body modes or conflicting constraints); never returns NaN.
    """
    s = settings or NewtonSettings()
    if load_factors is None:
        if int(load_steps) != load_steps or load_steps < 1:
            raise ValueError(f"load_steps must be an integer >= 1, got {load_steps!r}")
        levels = np.linspace(0.0, 1.0, int(load_steps) + 1)[1:]
    else:
        levels = np.asarray(load_factors, dtype=float)
        if levels.ndim != 1 or levels.size == 0 or np.any(np.diff(levels) <= 0) or levels[0] <= 0 or levels[-1] > 1 + 1e-12:
            raise ValueError("load_factors must be increasing values in (0, 1]")
    q = scene.reference.copy() if q_start is None else np.array(q_start, dtype=float)
    if q.shape != (scene.n_coordinates,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q_start must be a finite array of shape ({scene.n_coordinates},)")
    if scene.n_multipliers:
        raise PhysicsError("static solves of scenes with free reference nodes (multiplier constraints) are not supported; integrate the dynamics to rest instead")
    # Effects with a history (contact) start from it: friction anchors at the start shape.
    extras = scene.with_history(EvaluationContext(scene, q, None, float(time), 1.0, extras))
    te = (float(time), extras)
    start_values = q[scene.prescribed].copy()
    targets = scene.static_targets(*te)
    max_step = scene.max_static_step(start_values, targets)
    scene.static_prescribed(1.0, start_values, targets)  # raises now if a path is ambiguous
    solution = StaticSolution(scene)
    lam = 0.0
    dlam = min(float(levels[0]), max_step)
    for target in levels:
        while lam < target - 1e-14:
            trial_lam = min(lam + dlam, float(target), lam + max_step)
            cuts = 0
            while True:
                q_try = q.copy()
                _set_prescribed(scene, q_try, trial_lam, start_values, targets)
                try:
                    q_new, its, history, ev = _newton(scene, q_try, trial_lam, s, te)
                    break
                except SingularSystemError:
                    raise
                except (ConvergenceError, NonFiniteStateError, PhysicsError) as exc:
                    cuts += 1
                    if cuts > s.max_cuts:
                        hist = exc.residual_history if isinstance(exc, ConvergenceError) else []
                        raise ConvergenceError(
                            f"static solve failed after {s.max_cuts} step cuts ({exc.__class__.__name__}: {exc})",
                            load_factor=trial_lam,
                            step_size=trial_lam - lam,
                            iterations=exc.iterations if isinstance(exc, ConvergenceError) else 0,
                            residual_history=hist,
                        ) from exc
                    trial_lam = lam + 0.5 * (trial_lam - lam)
                    if trial_lam - lam < s.min_step:
                        raise ConvergenceError(
                            f"load step fell below min_step = {s.min_step:g} ({exc.__class__.__name__}: {exc})",
                            load_factor=lam,
                            step_size=trial_lam - lam,
                            iterations=exc.iterations if isinstance(exc, ConvergenceError) else 0,
                            residual_history=exc.residual_history if isinstance(exc, ConvergenceError) else [],
                        ) from exc
            solution.substeps += 1
            solution.newton_iterations += its
            dlam_used = trial_lam - lam
            lam, q = trial_lam, q_new
            # Grow after easy convergence; only failed attempts shrink the step.
            dlam = dlam_used * (s.growth if its <= 8 else 1.0)
            if solution.substeps >= s.max_substeps:
                raise ConvergenceError(
                    f"load stepping stalled: {solution.substeps} sub-steps used to reach load factor {lam:.6g}",
                    load_factor=lam,
                    step_size=dlam_used,
                    iterations=its,
                    residual_history=history,
                )
        solution.states.append(
            StaticState(
                load_factor=lam,
                q=q.copy(),
                iterations=its,
                residual_norm=history[-1],
                strain_energy=ev.strain_energy,
                reactions=ev.residual[scene.prescribed].copy(),
            )
        )
    return solution
