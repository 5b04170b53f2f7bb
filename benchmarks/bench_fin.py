"""Driven-fin benchmark: time per dynamic step of the fin (physics.fin) under generalised-alpha.

Prints one table (no timed assertions). Run it as

    fufgym bench fin [--quick] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_fin.py [--quick] [--markdown FILE]

For three meshes (FinSpec(n_radial, n_per_bay), about 100 / 1,000 / 5,000 free DOF) it times
fin.form(0.0) and then integrates the driven fin (frequency 1 Hz, amplitude 30 deg, ramp 0.5
periods) at a fixed step h = 1e-3 s with full and with modified Newton, reporting steps/s, the
real-time factor, Newton iterations per step and the split of the wall time taken from
integ.stats. Optionally (not with --quick) the accuracy on the coarse mesh: the marker's
trajectory over 0.5 s at h = 4, 2, 1 ms against h = 0.25 ms.

The measuring process runs with NUMBA_NUM_THREADS=1 and OPENBLAS_NUM_THREADS=1 (one core): if
they are not set, the module re-executes itself in a subprocess with them set. Physics is only
imported in that process.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
THREAD_VARS = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}

H = 1e-3  # fixed step [s]
# (label, n_radial, n_per_bay, simulated window [s])
MESHES = (("coarse", 5, 1, 0.1), ("medium", 7, 4, 0.1), ("fine", 14, 10, 0.02))
QUICK_MESHES = (("coarse", 5, 1, 0.05), ("medium", 7, 4, 0.02))
TARGETS = {"coarse": 1000.0, "fine": 20.0}  # steps/s
ACCURACY_STEPS = (4e-3, 2e-3, 1e-3)
ACCURACY_REFERENCE = 2.5e-4
ACCURACY_WINDOW = 0.5


def _spec(n_radial, n_per_bay):
    from physics.fin import FinSpec

    # The default marker sits mid-bay (1.5 ray spacings); with one element per bay there is no
    # outer-edge node there, so the coarse mesh's marker is the outer corner of ray 2.
    marker = (("M", 1.5),) if n_per_bay % 2 == 0 else (("M", 1.0),)
    return FinSpec(n_radial=n_radial, n_per_bay=n_per_bay, frequency=1.0, amplitude=30.0, ramp_periods=0.5, marker_positions=marker)


def _integrate(fin, q0, newton, h, t_end, on_step=None):
    """(wall seconds, integrator) of a fixed-step run from the formed fin at rest."""
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=0.8, h_max=h, h_min=h / 64, newton=newton))
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=h)
    t0 = time.perf_counter()
    state = integ.advance(state, t_end, on_step=on_step)
    return time.perf_counter() - t0, integ, state


def _machine_line() -> str:
    import numba
    import numpy
    import scipy

    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        cpu = platform.processor() or cpu
    return (
        f"machine: {cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}; "
        f"python {platform.python_version()}, numpy {numpy.__version__}, scipy {scipy.__version__}, numba {numba.__version__}; "
        + ", ".join(f"{k}={os.environ.get(k)}" for k in THREAD_VARS)
    )


def measure(quick: bool) -> list[str]:
    from physics.errors import PhysicsError
    from physics.fin import Fin

    lines = [f"fufgym fin benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", _machine_line(), ""]
    # Warm-up: compile the kernels (numba cache) outside every timed region.
    warm = Fin(_spec(5, 1))
    q = warm.form(0.0)
    _integrate(warm, q, "full", H, 3 * H)
    _integrate(warm, q, "modified", H, 3 * H)

    head = f"{'mesh':7s} {'DOF':>5s} {'form[s]':>8s} {'newton':8s} {'steps':>5s} {'steps/s':>8s} {'RTF':>7s} {'it/step':>7s} {'fact/st':>7s} {'rej':>3s} {'asm%':>5s} {'fact%':>5s} {'solve%':>6s} {'other%':>6s}  target"
    lines += [head, "-" * len(head)]
    for label, nr, nb, window in QUICK_MESHES if quick else MESHES:
        fin = Fin(_spec(nr, nb))
        dof = fin.scene.n_unknowns
        t0 = time.perf_counter()
        try:
            q0 = fin.form(0.0)
        except PhysicsError as exc:
            lines.append(f"{label:7s} {dof:5d} form failed: {type(exc).__name__}: {str(exc)[:80]}")
            continue
        t_form = time.perf_counter() - t0
        for newton in ("full", "modified"):
            prefix = f"{label:7s} {dof:5d} {t_form:8.2f} {newton:8s}"
            try:
                wall, integ, _ = _integrate(fin, q0, newton, H, window)
            except PhysicsError as exc:
                lines.append(f"{prefix} {type(exc).__name__}: {str(exc)[:90]}")
                continue
            s = integ.stats
            rate = s.steps / wall
            pct = [100 * x / wall for x in (s.assembly_seconds, s.factorization_seconds, s.solve_seconds)]
            other = 100 - sum(pct)
            target = ""
            if label in TARGETS:
                goal = TARGETS[label]
                target = f">= {goal:g}/s: {'met' if rate >= goal else 'missed'} (x{rate / goal:.2f})"
            lines.append(
                f"{prefix} {s.steps:5d} {rate:8.1f} {window / wall:7.3f} {s.iterations / s.steps:7.2f} {s.factorizations / s.steps:7.2f} "
                f"{s.rejected:3d} {pct[0]:5.1f} {pct[1]:5.1f} {pct[2]:6.1f} {other:6.1f}  {target}"
            )
    lines += [
        "",
        f"h = {H:g} s fixed (h_min = h/64), rho_inf = 0.8; windows: "
        + ", ".join(f"{lab} {w:g} s" for lab, _, _, w in (QUICK_MESHES if quick else MESHES))
        + "; RTF = simulated s / wall s; it/step = Newton iterations (corrections) per step;",
        "fact/st = factorisations per step; asm/fact/solve = shares of the wall time of advance() from integ.stats;",
        "other = prediction, prescribed motion, residual norms, state copies. form = fin.form(0.0) (static, not in the step figures).",
    ]

    if not quick:
        lines += ["", f"accuracy, coarse mesh (5 x 1), modified Newton: marker M over {ACCURACY_WINDOW:g} s against h = {ACCURACY_REFERENCE:g} s"]
        head = f"{'h[s]':>8s} {'steps':>6s} {'rej':>4s} {'wall[s]':>8s} {'max|dx_M| t<=0.2s':>18s} {'max|dx_M| t<=0.5s':>18s}"
        lines += [head, "-" * len(head)]
        fin = Fin(_spec(5, 1))
        q0 = fin.form(0.0)
        every = 4e-3  # compare on the coarsest grid

        def record(h):
            out = {}

            def cb(state):
                k = round(state.t / every)
                if abs(state.t - k * every) < 1e-7:
                    out[k] = fin.measure(state)["marker/M"]

            _, integ, _ = _integrate(fin, q0, "modified", h, ACCURACY_WINDOW, on_step=cb)
            return integ.stats, out

        import numpy as np

        def max_err(traj, ref, t_max):
            common = [k for k in ref if k in traj and k * every <= t_max + 1e-9]
            return max(float(np.linalg.norm(traj[k] - ref[k])) for k in common), len(common)

        try:
            _, ref = record(ACCURACY_REFERENCE)
            x0 = fin.measure(_integrate(fin, q0, "modified", H, 0.0)[2])["marker/M"]
            excursion = max(float(np.linalg.norm(ref[k] - x0)) for k in ref)
            for h in ACCURACY_STEPS:
                try:
                    # measure() in the callback costs a force evaluation per point: time a run without it.
                    wall, integ, _ = _integrate(fin, q0, "modified", h, ACCURACY_WINDOW)
                    _, traj = record(h)
                    e1, _ = max_err(traj, ref, 0.2)
                    e2, n2 = max_err(traj, ref, ACCURACY_WINDOW)
                    lines.append(f"{h:8.1e} {integ.stats.steps:6d} {integ.stats.rejected:4d} {wall:8.3f} {e1:18.3e} {e2:18.3e}")
                except PhysicsError as exc:
                    lines.append(f"{h:8.1e} {type(exc).__name__}: {str(exc)[:90]}")
            lines.append(f"errors on the common {every:g} s grid; max marker excursion from its start in the reference run: {excursion:.3e} m;")
            lines.append("rej = steps rejected and halved by advance() (the adaptive stepper takes over: h is then not fixed).")
        except PhysicsError as exc:
            lines.append(f"reference run failed: {type(exc).__name__}: {str(exc)[:90]}")
    return lines


def run(quick: bool = False, markdown: str | None = None) -> int:
    if any(os.environ.get(k) != v for k, v in THREAD_VARS.items()):
        env = dict(os.environ, **THREAD_VARS)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH")]))
        cmd = [sys.executable, str(Path(__file__).resolve())] + (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else [])
        return subprocess.run(cmd, env=env, cwd=os.getcwd()).returncode
    if str(REPO_ROOT) not in sys.path:
        sys.path.insert(0, str(REPO_ROOT))
    lines = measure(quick)
    text = "\n".join(lines)
    print(text)
    if markdown:
        Path(markdown).write_text("```\n" + text + "\n```\n")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="two meshes, shorter windows, no accuracy table")
    p.add_argument("--markdown", metavar="FILE", help="also write the table to FILE")
    a = p.parse_args(argv)
    return run(quick=a.quick, markdown=a.markdown)


if __name__ == "__main__":
    sys.exit(main())
