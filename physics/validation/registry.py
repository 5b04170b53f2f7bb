"""The validation-case registry.

A validation case is a first-class object: a scene built with the public API, the quantities it
measures, their references (with sources) and tolerances. `fufgym validate` and the test suite run
the same registry, so a case that passes in one passes in the other.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Metric:
    """One measured quantity of a case, compared with its reference.

    Attributes:
        metric: name of the quantity (with its unit where it has one).
        value: measured value.
        reference: reference value (analytic, published, or a bound).
        error: the error that is compared with the tolerance (relative or absolute, see `kind`).
        tolerance: the largest admissible error.
        passed: error <= tolerance (and everything finite).
        kind: "relative", "absolute", "bound" (value <= reference) or "at-least" (value >= reference).
    """

    metric: str
    value: float
    reference: float
    error: float
    tolerance: float
    passed: bool
    kind: str = "relative"

    @staticmethod
    def relative(metric: str, value: float, reference: float, tolerance: float) -> "Metric":
        """|value - reference| / |reference| <= tolerance."""
        error = abs(value - reference) / abs(reference) if reference != 0.0 else abs(value)
        return Metric._make(metric, value, reference, error, tolerance, "relative")

    @staticmethod
    def absolute(metric: str, value: float, reference: float, tolerance: float) -> "Metric":
        """|value - reference| <= tolerance."""
        return Metric._make(metric, value, reference, abs(value - reference), tolerance, "absolute")

    @staticmethod
    def bound(metric: str, value: float, limit: float) -> "Metric":
        """value <= limit (an error measure that must stay below a bound); error = value."""
        return Metric._make(metric, value, limit, value, limit, "bound")

    @staticmethod
    def at_least(metric: str, value: float, minimum: float) -> "Metric":
        """value >= minimum; error = max(0, minimum - value), tolerance 0."""
        return Metric._make(metric, value, minimum, max(0.0, minimum - float(value)), 0.0, "at-least")

    @staticmethod
    def _make(metric, value, reference, error, tolerance, kind) -> "Metric":
        value, reference, error = float(value), float(reference), float(error)
        finite = all(math.isfinite(x) for x in (value, reference, error))
        return Metric(metric, value, reference, error, float(tolerance), finite and error <= tolerance, kind)


@dataclass(frozen=True)
class ValidationCase:
    """A registered case: `run()` builds and solves its scenes and returns its metrics.

    `known_failure`: why the model is known not to meet this reference (None for a case that must
    pass). Such a case still runs and reports its metrics; a run counts it as expected to fail,
    and a pass is reported so the mark can be removed.
    """

    name: str
    description: str
    source: str
    run: Callable[[], list[Metric]]
    known_failure: str | None = None


@dataclass(frozen=True)
class CaseResult:
    case: str
    metrics: list[Metric]
    seconds: float

    @property
    def passed(self) -> bool:
        return bool(self.metrics) and all(m.passed for m in self.metrics)

    def rows(self) -> list[dict]:
        """One dict per metric with the keys of the CLI's JSON contract."""
        return [
            {
                "case": self.case,
                "metric": m.metric,
                "value": m.value,
                "reference": m.reference,
                "error": m.error,
                "tolerance": m.tolerance,
                "passed": m.passed,
                "seconds": self.seconds,
            }
            for m in self.metrics
        ]


class UnknownCaseError(KeyError):
    """A case name that is not registered; the message lists the known names."""

    def __init__(self, name: str, known: list[str]):
        self.name = name
        self.known = known
        super().__init__(f"unknown validation case {name!r}; known cases: {', '.join(known)}")

    def __str__(self) -> str:
        return self.args[0]


_REGISTRY: dict[str, ValidationCase] = {}


def register(name: str, description: str, source: str, known_failure: str | None = None):
    """Decorator registering `fn() -> list[Metric]` as the validation case `name` (see
    ValidationCase for `known_failure`)."""

    def decorate(fn: Callable[[], list[Metric]]):
        if name in _REGISTRY:
            raise ValueError(f"validation case {name!r} is registered twice")
        _REGISTRY[name] = ValidationCase(name, description, source, fn, known_failure)
        return fn

    return decorate


def case_names() -> list[str]:
    """Registered case names, in registration order."""
    _load_cases()
    return list(_REGISTRY)


def get_case(name: str) -> ValidationCase:
    _load_cases()
    if name not in _REGISTRY:
        raise UnknownCaseError(name, list(_REGISTRY))
    return _REGISTRY[name]


def run_case(name: str) -> CaseResult:
    """Run one case and time it (wall seconds, numba compilation included on first use)."""
    case = get_case(name)
    start = time.perf_counter()
    metrics = case.run()
    return CaseResult(name, list(metrics), time.perf_counter() - start)


def _load_cases() -> None:
    # Importing the case modules registers them; done lazily so `import physics` stays cheap.
    from physics.validation import cases  # noqa: F401
