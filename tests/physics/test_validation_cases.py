"""Every registered validation case passes: the same registry `fufgym validate` runs.

Each case carries its own references (with sources) and tolerances; see physics/validation/cases.
"""

import pytest

from physics.validation import case_names, run_case


@pytest.mark.parametrize("name", case_names())
def test_validation_case_passes(name):
    result = run_case(name)
    failed = [f"{m.metric}: value {m.value:.6g}, reference {m.reference:.6g}, error {m.error:.3g} > {m.tolerance:.3g}" for m in result.metrics if not m.passed]
    assert result.metrics, f"case {name} returned no metrics"
    assert not failed, f"case {name} failed:\n" + "\n".join(failed)
