"""Trajectories of fixed scenes against those recorded at commit aad4058 (tests/data/golden_trajectories.npz).

The scenes and the recording are benchmarks/golden_trajectories.py's (the file's docstring has
the command that regenerates the data). They cover the scenes whose forces the Newton core
evaluates itself (the treadmill in each Newton mode, the crawl on the coarse mesh over its
touch-down, the fast env's fin) and the ones whose forces come from Scene.evaluate's Python loop
(two slave sets, mass damping, plate-plate contact, a free body with rigidity constraints).

Tolerance: every recorded array (final q, v, qdd, the coordinates every 10th step, the converged
forces) within 1e-9 of the reference's largest entry, and the same steps, rejections,
iterations and factorisations. At aad4058 the scenes whose factorisations were banded but whose
forces or Newton mode kept the Python loop were solved with LAPACK's sweeps; the core now solves
every banded factorisation with its own, which agree to round-off (1e-16 per solve), and over
these runs the trajectories moved by at most 5e-12 relative (1.3e-11 for the converged forces).
The other scenes are bitwise equal. A change of the physics (a lost term, a changed
law or tangent) moves them by far more than 1e-9: the rejections and iteration counts alone
change at the first stick-slip switch it touches. A deliberate change of the physics
regenerates the file.
"""

from pathlib import Path

import numpy as np
import pytest

from benchmarks import golden_trajectories as golden

DATA = Path(__file__).resolve().parents[1] / "data" / "golden_trajectories.npz"
TOLERANCE = 1e-9


@pytest.mark.parametrize("name", list(golden.scenes()))
def test_trajectory_matches_the_recorded_one(name):
    ref = golden.reference(DATA, name)
    new = golden.run(name, ref.get("q0"))
    assert new["t"] == ref["t"]
    assert np.array_equal(new["stats"], ref["stats"]), f"steps/rejected/iterations/factorisations {new['stats']} against {ref['stats']}"
    assert np.array_equal(new["contact_states"], ref["contact_states"])
    for key in ("q", "v", "qdd", "lam", "samples", "last_residual"):
        assert golden.relative_difference(new[key], ref[key]) <= TOLERANCE, key
