"""The effect interface and the evaluation context shared by scenes and solvers.

An effect adds its generalised force (and, if it couples coordinates, its tangent) to a scene's
equations. A scene evaluates exactly the effects it lists and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    """Base of effects. Subclasses implement `add_force` and, if they couple coordinates,
    `coupling` and `tangent_blocks`.

    Sign convention: `add_force` adds the generalised *applied* force f (the right-hand side of
    M a = f); `tangent_blocks` returns blocks of -df/dq (what the force adds to the stiffness).
    """

    name = "effect"

    def add_force(self, ctx: EvaluationContext, f: np.ndarray) -> None:
        raise NotImplementedError

    def coupling(self, scene) -> np.ndarray | None:
        """(m, k) global coordinate blocks this effect's tangent couples, a list of such arrays
        (then tangent_blocks returns one (K, D) pair per array), or None (no tangent)."""
        return None

    def tangent_blocks(self, ctx: EvaluationContext):
        """(K, D): (m, k, k) blocks of -df/dq and of -df/dv matching `coupling` (either may be None)."""
        raise NotImplementedError

    def body_damping_moduli(self):
        """(body, Dm (3, 3), Db (3, 3)) if this effect's whole tangent is a velocity tangent of
        the form Int B^T diag(Dm, Db) B dA over a plate's elements (Kelvin-Voigt damping), else None.
        The scene then evaluates the effect inside the plate's own kernels instead of calling it:
        its force in the elastic force pass (add_force is not called), and, for a weighted tangent
        (Scene.evaluate's tangent_weights), its velocity tangent in the elastic tangent pass
        (tangent_blocks is not called)."""
        return None

    # Effects with a history (contact anchors and stick/slip states) set has_history and a
    # history_key, and implement initial_history(ctx) -> dict and commit(ctx) -> dict: the
    # extras entries at the start and after each converged step.
    has_history = False

    def measurements(self, ctx: EvaluationContext) -> dict:
        """Named quantities this effect publishes at a state (floats or arrays)."""
        return {}
