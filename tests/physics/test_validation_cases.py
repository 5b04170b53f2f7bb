"""Every registered validation case passes: the same registry `fufgym validate` runs.

Each case carries its own references (with sources) and tolerances; see physics/validation/cases.
"""

import pytest

from physics.validation import case_names, run_case


# Cases that take 5 s or more on a loaded 2-core machine: outside the fast subset (-m "not slow").
SLOW_CASES = {"fin-formation", "energy-balance", "free-rigid-body", "swimming-sanity", "oscillator-order", "incline-slider", "stick-threshold", "plate-pendulum", "heightfield-rest"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_CASES else n for n in case_names()])
def test_validation_case_passes(name):
    result = run_case(name)
    failed = [f"{m.metric}: value {m.value:.6g}, reference {m.reference:.6g}, error {m.error:.3g} > {m.tolerance:.3g}" for m in result.metrics if not m.passed]
    assert result.metrics, f"case {name} returned no metrics"
    assert not failed, f"case {name} failed:\n" + "\n".join(failed)
