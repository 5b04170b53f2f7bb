"""`fufgym experiment`: each experiment writes its CSV and PNG files where it says."""

import csv

import numpy as np
import pytest

from fufgym.cli import main
from fufgym.experiments import EXPERIMENTS, run_experiment


def test_list_names_every_experiment(capsys):
    assert main(["experiment", "--list"]) == 0
    out = capsys.readouterr().out
    for name in EXPERIMENTS:
        assert name in out


def test_unknown_experiment_is_a_usage_error(capsys):
    assert main(["experiment", "no-such-study"]) == 2
    assert "static-deformation" in capsys.readouterr().err


# Experiments whose quick run takes 5 s or more on a loaded 2-core machine: outside the fast subset.
SLOW_EXPERIMENTS = {"crawl", "friction-sweep", "static-deformation", "two-plate-friction", "plate-pendulum"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_EXPERIMENTS else n for n in sorted(EXPERIMENTS)])
def test_experiment_writes_csv_and_png(tmp_path, name):
    # The reduced version where an experiment offers one (coarse mesh, short runs): this checks
    # the files, the behaviour tests check the physics.
    paths = run_experiment(name, tmp_path, quick=True)
    assert any(p.suffix == ".png" and p.stat().st_size > 1000 for p in paths)
    for p in paths:
        assert p.exists() and p.parent == tmp_path / name
        if p.suffix == ".csv":
            with open(p) as fh:
                rows = list(csv.reader(fh))
            assert len(rows) > 2
            # An empty cell means "none" (e.g. no contact extent at a height without contact);
            # every written number must be finite.
            values = np.array([float(c) for r in rows[1:] for c in r if c != ""])
            assert values.size and np.all(np.isfinite(values))
