"""The experiment registry and the helpers every experiment module shares."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Callable

EXPERIMENTS: dict[str, tuple[str, Callable[[Path], list[Path]]]] = {}


def experiment(name: str, description: str):
    def decorate(fn):
        EXPERIMENTS[name] = (description, fn)
        return fn

    return decorate


def write_csv(path: Path, header: list[str], rows) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt



def run_experiment(name: str, out_root: Path, quick: bool = False) -> list[Path]:
    """Run a registered experiment into out_root/name; returns the files written.

    quick: a reduced version (coarser mesh, shorter runs) for smoke tests, where the experiment
    offers one (its function takes a `quick` keyword); the full study otherwise.
    """
    import inspect

    if name not in EXPERIMENTS:
        raise KeyError(f"unknown experiment {name!r}; known experiments: {', '.join(EXPERIMENTS)}")
    out = Path(out_root) / name
    out.mkdir(parents=True, exist_ok=True)
    fn = EXPERIMENTS[name][1]
    if quick and "quick" in inspect.signature(fn).parameters:
        return fn(out, quick=True)
    return fn(out)
