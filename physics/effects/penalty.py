"""What ground contact and plate-plate contact share: the penalty and friction settings, and the
base class that reads them, finds the contact history in a state and measures it."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace

import numpy as np

from physics.effects.base import Effect
from physics.effects.friction import FREE, SLIP, STICK


@dataclass(frozen=True)
class PenaltyFriction:
    """Per-area penalties, dampers and friction coefficients of a contact (point_law's inputs).

    Attributes:
        normal_stiffness: k_N per unit area [N/m^3] > 0.
        tangential_stiffness: k_T per unit area [N/m^3] > 0; None: equal to k_N.
        mu_s, mu_k: static and kinetic friction coefficients, 0 <= mu_k <= mu_s (mu_k None: mu_s).
        normal_damping: c_N per unit area [N s/m^3] >= 0; the damped force never pulls.
        tangential_damping: c_T per unit area [N s/m^3] >= 0, damps the stick spring.
        stick_recovery: kappa in [0, 1], the gain of stick recovery (ground contact on a plane
            only; docs/contact.md): after each converged step a point that stopped moves its anchor
            by beta (s - x) towards its stop s, with beta = min(1, kappa c_T h / m) from its
            tangential damper c_T [N s/m], the step h and its mass m, below the bound c_T h / m
            past which the update (an integral action on the stick spring) destabilises it.
            0, or no tangential damper: the plain penalty spring, under which a stopped body
            slides on by the spring's reloading.
    """

    normal_stiffness: float = 1e7
    tangential_stiffness: float | None = None
    mu_s: float = 0.6
    mu_k: float | None = None
    normal_damping: float = 0.0
    tangential_damping: float = 0.0
    stick_recovery: float = 0.0

    def __post_init__(self) -> None:
        if self.tangential_stiffness is None:
            object.__setattr__(self, "tangential_stiffness", self.normal_stiffness)
        if self.mu_k is None:
            object.__setattr__(self, "mu_k", self.mu_s)
        for name, positive in (("normal_stiffness", True), ("tangential_stiffness", True), ("mu_s", False), ("mu_k", False), ("normal_damping", False), ("tangential_damping", False)):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or not math.isfinite(value) or value < 0.0 or (positive and value == 0.0):
                raise ValueError(f"{name} must be a finite number {'> 0' if positive else '>= 0'}, got {value!r}")
            object.__setattr__(self, name, float(value))
        r = self.stick_recovery
        if not isinstance(r, numbers.Real) or isinstance(r, bool) or not 0.0 <= r <= 1.0:
            raise ValueError(f"stick_recovery must be a number in [0, 1], got {r!r}")
        object.__setattr__(self, "stick_recovery", float(r))
        if self.mu_k > self.mu_s:
            raise ValueError(f"mu_k = {self.mu_k} exceeds mu_s = {self.mu_s}: kinetic friction cannot exceed static friction")

    @property
    def damped(self) -> bool:
        """Whether either damper is on (the contact then has a velocity tangent)."""
        return self.normal_damping > 0.0 or self.tangential_damping > 0.0

    def with_friction(self, mu_s: float, mu_k: float | None = None) -> PenaltyFriction:
        """The same penalties with other friction coefficients (mu_k None: mu_s)."""
        return replace(self, mu_s=mu_s, mu_k=mu_s if mu_k is None else mu_k)


class PenaltyContact(Effect):
    """Base of the penalty contact effects: the PenaltyFriction attributes read through to
    `penalty`, per-episode friction changes, and the contact history (history_key) of a state."""

    penalty: PenaltyFriction
    history_key: str

    normal_stiffness = property(lambda self: self.penalty.normal_stiffness)
    tangential_stiffness = property(lambda self: self.penalty.tangential_stiffness)
    mu_s = property(lambda self: self.penalty.mu_s)
    mu_k = property(lambda self: self.penalty.mu_k)
    normal_damping = property(lambda self: self.penalty.normal_damping)
    tangential_damping = property(lambda self: self.penalty.tangential_damping)
    stick_recovery = property(lambda self: self.penalty.stick_recovery)

    def with_friction(self, mu_s: float, mu_k: float | None = None) -> None:
        """Change the friction coefficients in place (per episode); the penalty layout is unchanged."""
        self.penalty = self.penalty.with_friction(mu_s, mu_k)

    def _history(self, ctx):
        """The contact history in ctx.extras (KeyError naming how to get one if it is missing)."""
        return self._history_in(ctx.extras)

    def _history_in(self, extras: dict | None):
        h = (extras or {}).get(self.history_key)
        if h is None:
            raise KeyError(f"the state has no contact history {self.history_key!r}: build states with the scene's integrator or Scene.with_history")
        return h


def point_measurements(history, areas: np.ndarray) -> tuple[dict, dict]:
    """The measurements both contacts publish from a converged history (its normal_force,
    friction_force (P, 3) [N] and state (P,)): ({normal_force, friction_force, state}, {n_contact,
    n_stick, n_slip, contact_area [m^2], contact_fraction}); areas (P,) the points' areas."""
    active = history.state != FREE
    forces = {"normal_force": history.normal_force, "friction_force": history.friction_force, "state": history.state}
    counts = {
        "n_contact": int(active.sum()),
        "n_stick": int((history.state == STICK).sum()),
        "n_slip": int((history.state == SLIP).sum()),
        "contact_area": float(areas[active].sum()),
        "contact_fraction": float(active.mean()) if active.size else 0.0,
    }
    return forces, counts
