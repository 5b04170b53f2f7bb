"""`fufgym experiment two-plate-friction` writes the plate-plate stick-slip histories and figure.

(Moved out of tests/physics: the physics tests never import fufgym.)
"""

import numpy as np
import pytest


@pytest.mark.slow
def test_experiment_writes_histories_and_figure(tmp_path):
    """`fufgym experiment two-plate-friction`: CSV with time, F, displacement, velocity and
    acceleration (and the reference), and the PNG; the CSV's acceleration column is the case's."""
    import csv

    from fufgym.experiments import run_experiment

    paths = run_experiment("two-plate-friction", tmp_path)
    names = {p.name for p in paths}
    assert names == {"two_plate_friction.csv", "two_plate_friction.png"}
    with open(tmp_path / "two-plate-friction" / "two_plate_friction.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {"t_s", "F_N", "displacement_m", "velocity_m_s", "acceleration_m_s2"} <= set(rows[0])
    a = np.array([float(r["acceleration_m_s2"]) for r in rows])
    a_ref = np.array([float(r["acceleration_ref_m_s2"]) for r in rows])
    sliding = a_ref > 0.0
    assert sliding.sum() > 100 and np.all(np.isfinite(a))
    assert np.max(np.abs(a[sliding] - a_ref[sliding]) / a_ref[sliding]) <= 0.02
    assert (tmp_path / "two-plate-friction" / "two_plate_friction.png").stat().st_size > 10_000
