"""Kelvin-Voigt kernel benchmark: the viscous force and velocity-tangent kernels against a baseline.

    fufgym bench viscous [--quick] [--markdown FILE]
    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/bench_viscous.py [--rev REV] [--quick]

The baseline is physics/elements/viscous.py at git revision --rev (default b9887d4: the kernel
that allocated small arrays per quadrature point and formed its tangent as a 27-wide product).
Current: physics.elements.viscous.plate_viscous_forces (force and dissipated power) and
physics.elements.kernels.plate_material_tangents (the velocity tangent). Both on the same inputs
(the bent, noisy plate of bench_kernels, neo-Hookean, with random velocities), interleaved,
median of repeats; agreement = max |new - old| / max |old| of the force and of the tangent.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from benchmarks._common import machine_line, publish, reexec_single_core, table  # noqa: E402
from benchmarks.bench_kernels import build_inputs, interleaved_medians, load_baseline, rel_diff  # noqa: E402

BASELINE_REV = "b9887d4"


def measure(rev: str, quick: bool) -> list[str]:
    import numpy as np

    import physics as ph
    from physics.effects.material_damping import KelvinVoigtDamping
    from physics.elements.kernels import plate_material_tangents
    from physics.elements.viscous import plate_viscous_forces

    old, _ = load_baseline(None, rev, "physics/elements/viscous.py")
    repeats, min_sample = (3, 0.02) if quick else (7, 0.05)
    rows = []
    for n in (2, 4) if quick else (2, 4, 8, 16):
        plate, inputs = build_inputs(n, ph.NeoHookean(5e5), "gauss3")
        q, dofs, phi, weights = inputs[:4]
        kv = KelvinVoigtDamping(plate, 0.01, 0.02)
        Dm, Db = kv._Dm, kv._Db
        D6 = np.zeros((6, 6))
        D6[:3, :3], D6[3:, 3:] = Dm, Db
        v = np.random.default_rng(1).standard_normal(q.size)
        E = plate.n_elements
        fo, Co, so = np.empty((E, 27)), np.empty((E, 27, 27)), np.zeros(E, np.int64)
        fn, pw, Cn, sn = np.empty((E, 27)), np.empty(E), np.empty((E, 27, 27)), np.zeros(E, np.int64)
        old.plate_viscous_forces(q, v, dofs, phi, weights, D6, fo, Co, True, so)
        plate_viscous_forces(q, v, dofs, phi, weights, Dm, Db, fn, pw, sn)
        plate_material_tangents(q, dofs, phi, weights, Dm, Db, Cn, sn)
        force = interleaved_medians(
            [lambda: old.plate_viscous_forces(q, v, dofs, phi, weights, D6, fo, Co, False, so), lambda: plate_viscous_forces(q, v, dofs, phi, weights, Dm, Db, fn, pw, sn)],
            repeats, min_sample,
        )
        tangent = interleaved_medians(
            [lambda: old.plate_viscous_forces(q, v, dofs, phi, weights, D6, fo, Co, True, so), lambda: plate_material_tangents(q, dofs, phi, weights, Dm, Db, Cn, sn)],
            repeats, min_sample,
        )
        power_err = abs(pw.sum() - float(np.sum(fo * v[dofs]))) / abs(float(np.sum(fo * v[dofs])))
        rows.append([
            f"{n}x{n}", E, f"{1e6 * force[0] / E:.2f}", f"{1e6 * force[1] / E:.2f}", f"{force[0] / force[1]:.2f}",
            f"{1e6 * tangent[0] / E:.2f}", f"{1e6 * tangent[1] / E:.2f}", f"{tangent[0] / tangent[1]:.2f}",
            f"{rel_diff(fn, fo):.1e}", f"{rel_diff(Cn, Co):.1e}", f"{power_err:.1e}",
        ])
    head = ["mesh", "elements", f"force us/el {rev}", "force us/el now", "speed-up", f"tangent us/el {rev}", "tangent us/el now", "speed-up", "force diff", "tangent diff", "power diff"]
    lines = [f"fufgym Kelvin-Voigt kernel benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", machine_line(), ""]
    lines += table(head, rows)
    lines += [
        "",
        "baseline = physics/elements/viscous.py at " + rev + " (force: want_tangent=False; tangent: its force + tangent call);",
        "now = plate_viscous_forces (force + dissipated power) and plate_material_tangents (velocity tangent alone);",
        "diff = max |now - baseline| / max |baseline|; power diff = relative difference of the dissipated power f.v; median of interleaved repeats.",
    ]
    return lines


def run(quick: bool = False, markdown: str | None = None, rev: str = BASELINE_REV) -> int:
    code = reexec_single_core(__file__, (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else []) + ["--rev", rev])
    if code is not None:
        return code
    return publish(measure(rev, quick), markdown)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rev", default=BASELINE_REV, help=f"git revision of the baseline viscous.py (default {BASELINE_REV})")
    p.add_argument("--quick", action="store_true", help="two meshes, fewer repeats")
    p.add_argument("--markdown", metavar="FILE", help="also write the table to FILE")
    a = p.parse_args(argv)
    return run(a.quick, a.markdown, a.rev)


if __name__ == "__main__":
    sys.exit(main())
