"""Typed failures of the physics layer.

Physics never returns NaN: a solve either converges or raises one of these, carrying what failed.
Policy (terminate, truncate, re-raise) belongs to the layer above (the environment).
"""

from __future__ import annotations

from dataclasses import dataclass, field


class PhysicsError(RuntimeError):
    """Base class of every failure raised by the physics layer."""


@dataclass
class ConvergenceError(PhysicsError):
    """A nonlinear solve did not converge, even after the allowed step cutting.

    Attributes:
        message: what failed, in a sentence.
        load_factor: static solves: the load factor [-] of the failed step (None for dynamics).
        time: dynamic solves: the time [s] of the failed step (None for statics).
        step_size: the last (smallest) step tried: load-factor increment or time step [s].
        iterations: Newton iterations of the last attempt.
        residual_history: residual norms of the last attempt, one per iteration.
    """

    message: str
    load_factor: float | None = None
    time: float | None = None
    step_size: float | None = None
    iterations: int = 0
    residual_history: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = [self.message]
        if self.load_factor is not None:
            parts.append(f"load factor {self.load_factor:.6g}")
        if self.time is not None:
            parts.append(f"time {self.time:.6g} s")
        if self.step_size is not None:
            parts.append(f"step {self.step_size:.3g}")
        parts.append(f"{self.iterations} iterations")
        if self.residual_history:
            tail = ", ".join(f"{r:.3e}" for r in self.residual_history[-6:])
            parts.append(f"residuals [...{tail}]")
        return "; ".join(parts)


class SingularSystemError(PhysicsError):
    """The linear system of a Newton step is singular.

    Typical causes: rigid-body modes left free in a static problem, or conflicting constraints.
    """


class NonFiniteStateError(PhysicsError):
    """A NaN or Inf appeared in a residual, a tangent or a state."""


class FormationError(PhysicsError):
    """The formed fin is not the requested equilibrium branch: a bay of the outer edge buckled to
    the other side of the rays' plane than the requested buckle pattern says.

    Attributes:
        requested: the requested sign of each bay's buckle (+1 towards the plate normal, -1 away).
        found: the signs found in the converged state.
        offsets: (n_bays,) the mid-bay outer-edge offsets from the rays' plane [m].
    """

    def __init__(self, message: str, requested=(), found=(), offsets=()):
        super().__init__(message)
        self.requested = tuple(requested)
        self.found = tuple(found)
        self.offsets = tuple(offsets)
