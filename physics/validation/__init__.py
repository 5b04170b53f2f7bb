"""Validation cases: scenes with references and tolerances, run by `fufgym validate` and pytest."""

from physics.validation.registry import (
    CaseResult,
    Metric,
    UnknownCaseError,
    ValidationCase,
    case_names,
    get_case,
    register,
    run_case,
)

__all__ = [
    "CaseResult",
    "Metric",
    "UnknownCaseError",
    "ValidationCase",
    "case_names",
    "get_case",
    "register",
    "run_case",
]
