"""Accuracy and its cost: the marker trajectory of the driven fin against the time step, per mesh.

Prints tables (no timed assertions). Run it as

    fufgym bench accuracy [--quick] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_accuracy.py [--quick] [--markdown FILE]

The driven fin in air (benchmarks/bench_fin.py's FinSpec: 1 Hz, 30 deg, ramp 0.5 periods; gravity)
with Kelvin-Voigt material damping KelvinVoigtDamping(fin.plate, 0.01), generalised-alpha with
rho_inf = 0.8 and modified Newton, from the formed fin at rest. For each of the three meshes it
runs the same WINDOW of simulated time at several step sizes h (h_max = h, h_min = h / 64: a step
whose Newton fails is halved by advance(), counted as rejected) and a reference run at H_REF, and
reports, side by side: the largest distance of marker M from the reference run's marker over the
window (on the common grid of the coarsest step), wall time per simulated second, and steps/s.
Below it: for given marker tolerances, the largest tried h that meets each and its cost; and the
mesh error (medium and fine share marker M's position: their reference runs compared).

The error is the time-discretisation error of that mesh (the reference is the same mesh), not the
spatial error. The measuring process runs with NUMBA_NUM_THREADS=1 and OPENBLAS_NUM_THREADS=1.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import machine_line, publish, reexec_single_core, table

TAU = 0.01  # Kelvin-Voigt retardation time [s]
RHO_INF = 0.8
NEWTON = "modified"
WINDOW = 1.0  # simulated time [s]
STEPS = (8e-3, 4e-3, 2e-3, 1e-3, 5e-4)
H_REF = 2.5e-4
TOLERANCES = (1e-3, 1e-4, 1e-5)  # marker error [m]
MESHES = (("coarse", 5, 1), ("medium", 5, 6), ("fine", 15, 10))
QUICK = dict(meshes=(("coarse", 5, 1), ("medium", 5, 6)), window=0.5, steps=(8e-3, 4e-3, 2e-3, 1e-3), h_ref=5e-4)


def _fin(nr: int, nb: int):
    from benchmarks.bench_fin import _spec
    from physics.effects.material_damping import KelvinVoigtDamping
    from physics.fin import Fin

    return Fin(_spec(nr, nb), extra_effects=[lambda f: KelvinVoigtDamping(f.plate, TAU)])


def _run(fin, q0, h: float, window: float, grid: float):
    """(wall s, stats, {grid index: marker M position}) of one run at h."""
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    sc = fin.scene
    m = sc.offset(fin.plate) + 9 * fin.markers["M"]
    marks = {}

    def on_step(state):
        k = round(state.t / grid)
        if abs(state.t - k * grid) < 1e-9:
            marks[k] = state.q[m : m + 3].copy()

    integ = GeneralizedAlpha(sc, IntegratorSettings(rho_inf=RHO_INF, h_max=h, h_min=h / 64, newton=NEWTON))
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=h)
    on_step(state)
    t0 = time.perf_counter()
    integ.advance(state, window, on_step=on_step)
    return time.perf_counter() - t0, integ.stats, marks


def _max_error(traj: dict, ref: dict) -> tuple[float, int]:
    import numpy as np

    common = [k for k in ref if k in traj]
    return max(float(np.linalg.norm(traj[k] - ref[k])) for k in common), len(common)


def measure(quick: bool) -> list[str]:
    import numpy as np

    from physics.errors import PhysicsError

    meshes = QUICK["meshes"] if quick else MESHES
    window = QUICK["window"] if quick else WINDOW
    steps = QUICK["steps"] if quick else STEPS
    h_ref = QUICK["h_ref"] if quick else H_REF
    grid = max(steps)
    lines = [f"fufgym accuracy benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", machine_line(), ""]
    rows, summary, refs, notes = [], [], {}, []
    for label, nr, nb in meshes:
        fin = _fin(nr, nb)
        q0 = fin.form(0.0)
        _run(fin, q0, steps[0], 2 * steps[0], grid)  # warm-up (numba cache)
        print(f"bench accuracy: {label} reference h = {h_ref:g} s ...", file=sys.stderr, flush=True)
        try:
            wall_ref, st_ref, ref = _run(fin, q0, h_ref, window, grid)
        except PhysicsError as exc:
            rows.append([label, fin.scene.n_unknowns, f"reference failed: {type(exc).__name__}: {str(exc)[:80]}"] + [""] * 8)
            continue
        refs[label] = ref
        excursion = max(float(np.linalg.norm(x - ref[0])) for x in ref.values())
        results = []
        for h in steps:
            print(f"bench accuracy: {label} h = {h:g} s ...", file=sys.stderr, flush=True)
            try:
                wall, st, traj = _run(fin, q0, h, window, grid)
            except PhysicsError as exc:
                rows.append([label, fin.scene.n_unknowns, f"{h:.1e}", f"{type(exc).__name__}: {str(exc)[:70]}"] + [""] * 7)
                continue
            err, n = _max_error(traj, ref)
            results.append((h, err, wall))
            rows.append([label, fin.scene.n_unknowns, f"{h:.1e}", st.steps, st.rejected, f"{st.iterations / st.steps:.2f}",
                         f"{st.factorizations / st.steps:.3f}", f"{err:.2e}", f"{err / excursion:.1e}", f"{wall / window:.2f}", f"{st.steps / wall:.0f}"])
        rows.append([label, fin.scene.n_unknowns, f"{h_ref:.1e} (ref)", st_ref.steps, st_ref.rejected, f"{st_ref.iterations / st_ref.steps:.2f}",
                     f"{st_ref.factorizations / st_ref.steps:.3f}", "0", "0", f"{wall_ref / window:.2f}", f"{st_ref.steps / wall_ref:.0f}"])
        for tol in TOLERANCES:
            ok = [(h, e, w) for h, e, w in results if e <= tol]
            if ok:
                h, e, w = max(ok)
                summary.append([label, f"{tol:.0e}", f"{h:.1e}", f"{e:.2e}", f"{w / window:.2f}"])
            else:
                summary.append([label, f"{tol:.0e}", f"< {min(steps):.1e} (none tried)", "", ""])
        notes.append(f"{label}: marker M moves up to {1e3 * excursion:.1f} mm from its start over the window")
    head = ["mesh", "DOF", "h [s]", "steps", "rej", "it/step", "fact/st", "max|dx_M| [m]", "rel. to excursion", "wall s / sim s", "steps/s"]
    lines += table(head, rows, "lrrrrrrrrrr")
    lines += [
        "",
        f"driven fin in air + KelvinVoigtDamping(tau = {TAU:g} s), rho_inf = {RHO_INF:g}, {NEWTON} Newton, {window:g} s from the formed fin at rest;",
        f"max|dx_M| = largest distance of marker M from the reference run (h = {h_ref:g} s, same mesh) on the common {grid:g} s grid;",
        "rel. to excursion = that over the marker's largest distance from its start; rej = steps halved by advance() after a failed Newton solve.",
        "",
        "largest tried step meeting a marker tolerance, and its cost",
    ]
    lines += table(["mesh", "tolerance [m]", "h [s]", "max|dx_M| [m]", "wall s / sim s"], summary, "lrrrr") + notes
    if "medium" in refs and "fine" in refs:
        err, n = _max_error(refs["medium"], refs["fine"])
        lines += ["", f"mesh error: medium against fine, both at h = {h_ref:g} s: max|dx_M| = {err:.2e} m over {n} grid points (coarse: marker at another position)"]
    return lines


def run(quick: bool = False, markdown: str | None = None) -> int:
    code = reexec_single_core(__file__, (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else []))
    if code is not None:
        return code
    return publish(measure(quick), markdown)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="coarse and medium meshes, 0.5 s, coarser reference")
    p.add_argument("--markdown", metavar="FILE", help="also write the tables to FILE")
    a = p.parse_args(argv)
    return run(quick=a.quick, markdown=a.markdown)


if __name__ == "__main__":
    sys.exit(main())
