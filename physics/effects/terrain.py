"""Terrain properties of the ground contact's master: friction that varies over the ground.

A FrictionField gives the friction coefficients (mu_s, mu_k) at a point of the ground, in ground
coordinates (the plane's material frame: for a moving belt the field moves with it). It is a
default pair, patches and strips on top of it (axis-aligned rectangles, possibly unbounded in one
direction; a later patch covers an earlier one) and an optional smooth modulation of the result,

    mu(x, y) = mu_patch(x, y) * (1 + sum_k a_k cos(2 pi (x / lx_k + y / ly_k) + phase_k)),

applied to mu_s and mu_k alike (so mu_k <= mu_s holds wherever it holds in the patches).

GroundContact evaluates the field once per step, at each point's anchor of the last converged
step (for a sticking point the ground point it is attached to; for a free or slipping one its
position then), and holds it through the step's Newton iterations: mu has no derivative in the
tangent, a point that crosses a patch boundary takes the new coefficients from the next step on,
and a snapshot's anchors restore the same coefficients exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _finite(name: str, value, allow_inf: bool = False) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ValueError(f"{name} must be {'a number' if allow_inf else 'finite'}, got {value!r}")
    return value


def _coefficients(mu_s, mu_k, where: str) -> tuple[float, float]:
    mu_s = _finite(f"{where} mu_s", mu_s)
    mu_k = mu_s if mu_k is None else _finite(f"{where} mu_k", mu_k)
    if mu_s < 0.0 or mu_k < 0.0:
        raise ValueError(f"{where}: friction coefficients must be >= 0, got mu_s = {mu_s}, mu_k = {mu_k}")
    if mu_k > mu_s:
        raise ValueError(f"{where}: mu_k = {mu_k} exceeds mu_s = {mu_s}: kinetic friction cannot exceed static friction")
    return mu_s, mu_k


@dataclass(frozen=True)
class FrictionPatch:
    """Friction coefficients on the rectangle x_min <= x < x_max, y_min <= y < y_max of the ground
    [m] (a bound may be infinite: a strip). mu_k None: mu_s."""

    mu_s: float
    mu_k: float | None = None
    x_min: float = -math.inf
    x_max: float = math.inf
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self) -> None:
        mu_s, mu_k = _coefficients(self.mu_s, self.mu_k, "patch")
        object.__setattr__(self, "mu_s", mu_s)
        object.__setattr__(self, "mu_k", mu_k)
        for name in ("x_min", "x_max", "y_min", "y_max"):
            object.__setattr__(self, name, _finite(f"patch {name}", getattr(self, name), allow_inf=True))
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError(f"patch bounds must satisfy x_min < x_max and y_min < y_max, got x [{self.x_min}, {self.x_max}), y [{self.y_min}, {self.y_max})")

    @classmethod
    def strip_x(cls, x_min: float, x_max: float, mu_s: float, mu_k: float | None = None) -> FrictionPatch:
        """The strip x_min <= x < x_max across the whole ground."""
        return cls(mu_s, mu_k, x_min=x_min, x_max=x_max)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(P,) bool: which of the points xy (P, 2) [m] lie in the patch."""
        return (xy[:, 0] >= self.x_min) & (xy[:, 0] < self.x_max) & (xy[:, 1] >= self.y_min) & (xy[:, 1] < self.y_max)


@dataclass(frozen=True)
class FrictionMode:
    """One smooth modulation a cos(2 pi (x / lx + y / ly) + phase) of the friction field: a the
    relative amplitude, lx, ly the wavelengths [m] along x and y (inf: constant along it)."""

    amplitude: float
    lx: float = math.inf
    ly: float = math.inf
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _finite("mode amplitude", self.amplitude))
        object.__setattr__(self, "phase", _finite("mode phase", self.phase))
        for name in ("lx", "ly"):
            value = _finite(f"mode {name}", getattr(self, name), allow_inf=True)
            if value == 0.0:
                raise ValueError(f"mode {name} must be non-zero (inf: constant along that axis)")
            object.__setattr__(self, name, value)

    def value(self, xy: np.ndarray) -> np.ndarray:
        return self.amplitude * np.cos(2.0 * math.pi * (xy[:, 0] / self.lx + xy[:, 1] / self.ly) + self.phase)


@dataclass(frozen=True)
class FrictionField:
    """Friction coefficients over the ground: `default` (mu_s, mu_k) where no patch lies, the
    patches (later ones on top) and the smooth modes (module docstring). The modes' amplitudes
    must sum to less than 1 in absolute value, so mu stays >= 0."""

    default: tuple = (0.6, 0.6)
    patches: tuple = ()
    modes: tuple = ()

    def __post_init__(self) -> None:
        default = tuple(self.default) if np.ndim(self.default) else (self.default, None)
        if len(default) != 2:
            raise ValueError(f"default must be mu_s or (mu_s, mu_k), got {self.default!r}")
        object.__setattr__(self, "default", _coefficients(*default, "default"))
        patches, modes = tuple(self.patches), tuple(self.modes)
        for p in patches:
            if not isinstance(p, FrictionPatch):
                raise TypeError(f"patches must be FrictionPatch objects, got {type(p).__name__}")
        for m in modes:
            if not isinstance(m, FrictionMode):
                raise TypeError(f"modes must be FrictionMode objects, got {type(m).__name__}")
        if sum(abs(m.amplitude) for m in modes) >= 1.0:
            raise ValueError("the modes' amplitudes must sum to less than 1 in absolute value (mu would change sign)")
        object.__setattr__(self, "patches", patches)
        object.__setattr__(self, "modes", modes)

    @classmethod
    def uniform(cls, mu_s: float, mu_k: float | None = None) -> FrictionField:
        return cls((mu_s, mu_s if mu_k is None else mu_k))

    def with_default(self, mu_s: float, mu_k: float | None = None) -> FrictionField:
        """The same patches and modes on another default."""
        return FrictionField((mu_s, mu_s if mu_k is None else mu_k), self.patches, self.modes)

    def coefficients(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mu_s (P,), mu_k (P,)) at the ground points xy (P, 2) [m]."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        mu_s = np.full(xy.shape[0], self.default[0])
        mu_k = np.full(xy.shape[0], self.default[1])
        for p in self.patches:
            inside = p.contains(xy)
            mu_s[inside] = p.mu_s
            mu_k[inside] = p.mu_k
        if self.modes:
            scale = 1.0 + sum(m.value(xy) for m in self.modes)
            mu_s *= scale
            mu_k *= scale
        return mu_s, mu_k
