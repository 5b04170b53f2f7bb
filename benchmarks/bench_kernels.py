"""Element-kernel benchmark: physics.elements.kernels against a baseline copy of the same kernels.

Prints a table (no timed assertions anywhere). Run it on one core as

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/bench_kernels.py [--rev REV | --baseline FILE] [--quick]

The baseline is a copy of an older physics/elements/kernels.py (--baseline FILE, or the version
at the git revision --rev, default HEAD; 3063d48 holds the kernels before the rewrite), written
once to a directory under the system temporary directory so that its numba cache survives
between runs. Both are timed in the same process, interleaved, on the same inputs:
median of several repeats of time.perf_counter, each sample at least `min_sample` seconds long.

What is measured, per material (SVK, neo-Hookean), quadrature rule and mesh size:
  - force [us/element]: kernels.plate_forces;
  - force+tangent [us/element]: kernels.plate_forces_tangents;
  - per call [us] on 2- and 32-element meshes (the fixed call overhead is what the 2-element
    call costs beyond twice the per-element time);
  - agreement: max |new - old| / max |old| over fe, Ke and the energy (must stay below 1e-12).

The scene: rectangle_mesh(1, 1, n, n) (2 n^2 elements), h = 2 mm, the flat reference bent into
z = 0.2 x^2 + 0.1 x y (slopes consistent) plus 1e-3 random noise on every coordinate.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))


def load_baseline(path: str | None, rev: str = "HEAD", source: str = "physics/elements/kernels.py"):
    """Import a baseline copy of the module `source` from `path` or from the git revision `rev`
    (as module <stem>_baseline; `source` must import only numpy/numba, as the kernels do)."""
    name = Path(source).stem + "_baseline"
    if path is None:
        src = subprocess.run(["git", "show", f"{rev}:{source}"], cwd=REPO_ROOT, capture_output=True, text=True, check=True).stdout
        digest = hashlib.sha1(src.encode()).hexdigest()[:12]
        folder = Path(tempfile.gettempdir()) / f"fufgym_{name}_{digest}"
        folder.mkdir(exist_ok=True)
        file = folder / f"{name}.py"
        if not file.exists() or file.read_text() != src:
            file.write_text(src)
        path = str(file)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # numba's cache rebuilds environments by module name
    spec.loader.exec_module(module)
    return module, path


def build_inputs(n: int, material, rule: str):
    import numpy as np

    import physics as ph

    plate = ph.Plate(ph.rectangle_mesh(1.0, 1.0, n, n), material, 0.002, 1000.0, rule)
    q = plate.reference_coordinates().reshape(-1, 3, 3)
    x, y = plate.mesh.nodes[:, 0], plate.mesh.nodes[:, 1]
    q[:, 0, 2] = 0.2 * x * x + 0.1 * x * y
    q[:, 1, 2] = 0.4 * x + 0.1 * y
    q[:, 2, 2] = 0.1 * x
    q = q.ravel() + 1e-3 * np.random.default_rng(0).standard_normal(plate.n_coordinates)
    dofs = plate.element_coordinates
    return plate, (q, dofs, plate._phi, plate._weights, plate._kind, plate._params, plate.thickness, plate._Dm, plate._Db)


def outputs(E: int):
    import numpy as np

    return np.empty((E, 27)), np.empty((E, 27, 27)), np.empty(E), np.zeros(E, dtype=np.int64)


def interleaved_medians(fns, repeats: int, min_sample: float):
    """Median seconds per call of each function, the samples of all functions interleaved."""
    numbers = []
    for fn in fns:
        fn()
        start = time.perf_counter()
        fn()
        once = max(time.perf_counter() - start, 1e-7)
        numbers.append(max(1, int(min_sample / once)))
    samples = [[] for _ in fns]
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            for _ in range(numbers[i]):
                fn()
            samples[i].append((time.perf_counter() - start) / numbers[i])
    return [statistics.median(s) for s in samples]


def rel_diff(a, b) -> float:
    import numpy as np

    scale = float(np.max(np.abs(b))) or 1.0
    return float(np.max(np.abs(a - b))) / scale


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="path of the baseline kernels.py (default: the one at --rev)")
    parser.add_argument("--rev", default="HEAD", help="git revision of the baseline kernels.py (default HEAD; 3063d48: the kernels before the rewrite)")
    parser.add_argument("--quick", action="store_true", help="fewer repeats and cases")
    parser.add_argument("--repeats", type=int, default=None)
    args = parser.parse_args(argv)

    import numba

    import physics as ph
    from physics.elements import kernels as new

    old, old_path = load_baseline(args.baseline, args.rev)
    repeats = args.repeats or (3 if args.quick else 7)
    min_sample = 0.02 if args.quick else 0.05
    sizes = (7, 20) if args.quick else (7, 20, 39)  # 98, 800, 3042 elements
    rules = ("gauss6", "radon7")
    materials = (("SVK", ph.SaintVenantKirchhoff(1e6, 0.3)), ("neo-Hookean", ph.NeoHookean(5e5)))

    print(f"numba {numba.__version__}, NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS}, threading layer "
          f"{numba.config.THREADING_LAYER}; baseline {old_path}")
    print(f"median of {repeats} interleaved repeats (each >= {min_sample * 1e3:.0f} ms)")
    head = f"{'material':<12}{'rule':<8}{'elements':>9} | {'force old':>10}{'new':>8}{'ratio':>7} | {'f+K old':>9}{'new':>8}{'ratio':>7} | {'max rel diff':>12}"
    print()
    print("per element [us]")
    print(head)
    print("-" * len(head))
    worst = 0.0
    for mname, material in materials:
        for rule in rules:
            for n in sizes:
                plate, inputs = build_inputs(n, material, rule)
                E = plate.n_elements
                fo, Ko, uo, so = outputs(E)
                fn_, Kn, un, sn = outputs(E)
                fF, _, uF, sF = outputs(E)
                old.plate_forces_tangents(*inputs, fo, Ko, uo, so)
                new.plate_forces_tangents(*inputs, fn_, Kn, un, sn)
                new.plate_forces(*inputs, fF, uF, sF)
                if so.any() or sn.any() or sF.any():
                    raise RuntimeError("failed elements in the benchmark state")
                diff = max(rel_diff(fn_, fo), rel_diff(Kn, Ko), rel_diff(un, uo), rel_diff(fF, fo), rel_diff(uF, uo))
                worst = max(worst, diff)
                t = interleaved_medians(
                    [
                        lambda: old.plate_forces(*inputs, fo, uo, so),
                        lambda: new.plate_forces(*inputs, fn_, un, sn),
                        lambda: old.plate_forces_tangents(*inputs, fo, Ko, uo, so),
                        lambda: new.plate_forces_tangents(*inputs, fn_, Kn, un, sn),
                    ],
                    repeats,
                    min_sample,
                )
                us = [x / E * 1e6 for x in t]
                print(f"{mname:<12}{rule:<8}{E:>9} | {us[0]:>10.2f}{us[1]:>8.2f}{us[0] / us[1]:>7.1f} | {us[2]:>9.2f}{us[3]:>8.2f}{us[2] / us[3]:>7.1f} | {diff:>12.1e}")

    print()
    print("per call [us] on small meshes (2 elements: mostly the fixed call overhead; 32: a small plate mesh)")
    head2 = f"{'material':<12}{'rule':<8}{'elements':>9} | {'force old':>10}{'new':>8} | {'f+K old':>9}{'new':>8}"
    print(head2)
    print("-" * len(head2))
    for mname, material in materials:
        rule = "radon7"
        for n in (1, 4):
            plate, inputs = build_inputs(n, material, rule)
            E = plate.n_elements
            fo, Ko, uo, so = outputs(E)
            t = interleaved_medians(
                [
                    lambda: old.plate_forces(*inputs, fo, uo, so),
                    lambda: new.plate_forces(*inputs, fo, uo, so),
                    lambda: old.plate_forces_tangents(*inputs, fo, Ko, uo, so),
                    lambda: new.plate_forces_tangents(*inputs, fo, Ko, uo, so),
                ],
                repeats,
                min_sample,
            )
            us = [x * 1e6 for x in t]
            print(f"{mname:<12}{rule:<8}{E:>9} | {us[0]:>10.1f}{us[1]:>8.1f} | {us[2]:>9.1f}{us[3]:>8.1f}")
    print()
    print(f"worst relative difference new vs baseline: {worst:.1e} ({'ok' if worst <= 1e-12 else 'ABOVE 1e-12'})")
    return 0 if worst <= 1e-12 else 1


if __name__ == "__main__":
    sys.exit(main())
