"""The effect interface and the evaluation context shared by scenes and solvers.

An effect adds its generalised force (and, if it couples coordinates, its tangent) to a scene's
equations, in one evaluation. A scene evaluates exactly the effects it lists and nothing else.
An effect may also offer a compiled force term (physics.force_terms), which compiled
evaluations of the scene call instead of `evaluate`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class EvaluationContext:
    """What an effect may read during one evaluation.

    Attributes:
        scene: the scene being evaluated (for body coordinate slices).
        q: (n_global,) coordinates.
        v: (n_global,) velocities, or None in statics.
        t: time [s].
        load_factor: static load factor in [0, 1]; 1.0 in dynamics.
        extras: the state's named extras (driver command filters, contact history), read-only.
    """

    scene: object
    q: np.ndarray
    v: np.ndarray | None = None
    t: float = 0.0
    load_factor: float = 1.0
    extras: dict | None = None


class Effect:
    """Base of effects. Subclasses implement `evaluate` and, if they couple coordinates, `coupling`.

    Sign convention: `evaluate` adds the generalised *applied* force f (the right-hand side of
    M a = f); its tangent blocks are blocks of -df/dq and -df/dv (what the force adds to the
    stiffness and damping matrices).
    """

    name = "effect"

    def evaluate(self, ctx: EvaluationContext, f: np.ndarray, want_tangent: bool) -> list | None:
        """Add the applied force at ctx to f (n_global,); with want_tangent also return its tangent
        in the same pass: one (K, D) pair per array of `coupling`, K and D (m, k, k) blocks of
        -df/dq and -df/dv matching that array (either may be None). Without: None."""
        raise NotImplementedError

    def coupling(self, scene) -> list[np.ndarray] | None:
        """The (m, k) global coordinate block arrays this effect's tangent couples (evaluate
        returns one (K, D) pair per array), or None (no tangent)."""
        return None

    # Whether mass_blocks adds inertia (then the scene refreshes its mass every step).
    adds_mass = False

    def mass_blocks(self, ctx: EvaluationContext) -> list[np.ndarray] | None:
        """Inertia this effect adds to the scene's mass matrix at ctx (added mass of a fluid): one
        (m, k, k) block array per array of `coupling` [kg, kg m, ...], or None (none), for effects
        with adds_mass. A scene with such effects refreshes its mass at the start of every step
        (Scene.refresh_mass); the blocks are held over the step."""
        return None

    def compiled_term(self, scene):
        """This effect's force term for compiled scene evaluations (a NamedTuple registered with
        physics.force_terms.term_kernel) or a list of them, or None: the scene then calls
        `evaluate`. A term whose inputs change with the state (contact history, friction
        coefficients) is completed at each evaluation by `bind_term`."""
        return None

    def bind_term(self, term, extras: dict | None):
        """The compiled term with the inputs it reads from the state's extras (default: unchanged)."""
        return term

    def term_failure(self, term) -> None:
        """Raise the typed error that explains why this effect's compiled term reported a failure
        (its kernel returned a nonzero status); the default has none to give."""

    def body_damping_moduli(self):
        """(body, Dm (3, 3), Db (3, 3)) if this effect's whole tangent is a velocity tangent of
        the form Int B^T diag(Dm, Db) B dA over a plate's elements (Kelvin-Voigt damping), else None.
        The scene then evaluates the effect inside the plate's own kernels instead of calling it:
        its force in the elastic force pass, and, for a weighted tangent (Scene.evaluate's
        tangent_weights), its velocity tangent in the elastic tangent pass. Only an unweighted
        tangent (K and D apart) calls `evaluate`, for the tangent blocks; the force it adds then
        goes to a discarded vector."""
        return None

    def measurements(self, ctx: EvaluationContext) -> dict:
        """Named quantities this effect publishes at a state (floats or arrays)."""
        return {}


@runtime_checkable
class HistoryEffect(Protocol):
    """An effect with a history (contact anchors and stick/slip states) kept in the state's extras
    under `history_key`: the scene asks it for the initial entries and, after each converged step,
    for the updated ones."""

    history_key: str

    def initial_history(self, ctx: EvaluationContext) -> dict:
        """The extras entries at the start (ctx: the initial state)."""
        ...

    def commit(self, ctx: EvaluationContext) -> dict:
        """The extras entries after a converged step at ctx (ctx.extras: the previous ones)."""
        ...
