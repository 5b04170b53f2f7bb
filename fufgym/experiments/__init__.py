"""`fufgym experiment NAME`: the paper's studies, written as CSV and PNG files to a results folder.

Each experiment is a function (out_dir: Path) -> list[Path] registered in EXPERIMENTS by the
`experiment` decorator; the physics runs through the public `physics` API, these modules only add
scenes' set-up, files and plots. Importing this package registers every module's experiments.
"""

from fufgym.experiments.common import EXPERIMENTS, experiment, run_experiment
from fufgym.experiments import dynamics  # noqa: F401  (registers its experiments)
from fufgym.experiments import contact  # noqa: F401
from fufgym.experiments import plate_contact  # noqa: F401

__all__ = ["EXPERIMENTS", "experiment", "run_experiment"]
