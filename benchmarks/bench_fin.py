"""Driven-fin benchmark: time per dynamic step of the fin (physics.fin) under generalised-alpha.

Prints tables (no timed assertions). Run it as

    fufgym bench fin [--quick] [--json] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_fin.py [--quick] [--json] [--markdown FILE] [--compare REV]

For three meshes (FinSpec(n_radial, n_per_bay), about 100 / 1,000 / 5,000 free DOF) it times
fin.form(0.0), integrates the driven fin (frequency 1 Hz, amplitude 30 deg, ramp 0.5 periods)
untimed through the ramp to t = 0.6 s, and from that steady state times a window at a fixed step
h = 1e-3 s with full and with modified Newton, reporting steps/s, the
real-time factor, Newton iterations per step and the split of the wall time taken from
integ.stats. Full and modified Newton run interleaved over a few rounds; each keeps its fastest,
and each row's cost per step is also given against full Newton's on the same mesh.

Then the step budget of the coarse mesh: how many force evaluations (with and without tangent),
factorisations and solves a step makes, what each costs timed alone (fastest of many calls at a
state of the run), and what is left for the integrator's own Python (prediction, prescribed
motion, norms, updates, the new state).

--compare REV additionally times the coarse and medium fin steps of the physics package at the git
revision REV (extracted once under the temporary directory) against the working tree's, in
alternating worker processes, and checks that both end in the same state (np.array_equal).

The marker accuracy against the step size (and its cost) is `fufgym bench accuracy`
(benchmarks/bench_accuracy.py).

The measuring process runs with NUMBA_NUM_THREADS=1 and OPENBLAS_NUM_THREADS=1 (one core): if
they are not set, the module re-executes itself in a subprocess with them set. Physics is only
imported in that process.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

if __package__ in (None, ""):
    # As a script: the repository root after whatever PYTHONPATH puts first (a --compare worker
    # puts an older physics package there).
    sys.path.append(str(Path(__file__).resolve().parents[1]))

from benchmarks._common import REPO_ROOT, THREAD_VARS, interleaved_min, machine_line, publish, reexec_single_core, stage_line, table

H = 1e-3  # fixed step [s]
# (label, n_radial, n_per_bay, simulated window [s], rounds)
MESHES = (("coarse", 5, 1, 0.1, 5), ("medium", 5, 6, 0.1, 3), ("fine", 15, 10, 0.02, 1))
QUICK_MESHES = (("coarse", 5, 1, 0.05, 3), ("medium", 5, 6, 0.02, 1))
TARGETS = {"coarse": 1000.0, "fine": 20.0}  # steps/s
COMPARE_ROUNDS = 3
# The timed windows start here [s], after the amplitude ramp (0.5 s): inside the ramp the fin
# barely deforms and a step costs a fraction of a steady one.
STEADY_START = 0.6


def _spec(n_radial, n_per_bay):
    from physics.fin import FinSpec

    # The default marker sits mid-bay (1.5 ray spacings); with one element per bay there is no
    # outer-edge node there, so the coarse mesh's marker is the outer corner of ray 2.
    marker = (("M", 1.5),) if n_per_bay % 2 == 0 else (("M", 1.0),)
    return FinSpec(n_radial=n_radial, n_per_bay=n_per_bay, frequency=1.0, amplitude=30.0, ramp_periods=0.5, marker_positions=marker)


def _integrate(fin, q0, newton, h, t_end, on_step=None, compiled=True):
    """(wall seconds, integrator, final state) of a fixed-step run from the formed fin at rest
    (compiled: IntegratorSettings.compiled_iterations)."""
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=0.8, h_max=h, h_min=h / 64, newton=newton, compiled_iterations=compiled))
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=h)
    t0 = time.perf_counter()
    state = integ.advance(state, t_end, on_step=on_step)
    return time.perf_counter() - t0, integ, state


def _integrate_from(fin, state, newton, h, window, compiled=True):
    """(wall seconds, integrator, final state) of a fixed-step run of `window` seconds from `state`."""
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=0.8, h_max=h, h_min=h / 64, newton=newton, compiled_iterations=compiled))
    t0 = time.perf_counter()
    end = integ.advance(state, state.t + window)
    return time.perf_counter() - t0, integ, end


def _step_table(quick: bool) -> list[str]:
    from physics.errors import PhysicsError
    from physics.fin import Fin

    rows = []
    for label, nr, nb, window, rounds in QUICK_MESHES if quick else MESHES:
        fin = Fin(_spec(nr, nb))
        dof = fin.scene.n_unknowns
        t0 = time.perf_counter()
        try:
            q0 = fin.form(0.0)
        except PhysicsError as exc:
            rows.append([label, dof, f"form failed: {type(exc).__name__}: {str(exc)[:80]}"] + [""] * 14)
            continue
        t_form = time.perf_counter() - t0
        try:
            _, _, steady = _integrate(fin, q0, "modified", H, STEADY_START)  # untimed: through the ramp
            variants = {newton: (lambda newton=newton: _integrate_from(fin, steady, newton, H, window)) for newton in ("full", "modified")}
            for fn in variants.values():
                fn()  # warm-up
            best = interleaved_min(variants, rounds)
        except PhysicsError as exc:
            rows.append([label, dof, f"{type(exc).__name__}: {str(exc)[:90]}"] + [""] * 14)
            continue
        for newton in ("full", "modified"):
            wall, integ, _ = best[newton]
            s = integ.stats
            rate = s.steps / wall
            pct = [100 * x / wall for x in (s.assembly_seconds, s.factorization_seconds, s.solve_seconds)]
            target = ""
            if label in TARGETS:
                goal = TARGETS[label]
                target = f">= {goal:g}/s: {'met' if rate >= goal else 'missed'} (x{rate / goal:.2f})"
            cost = (wall / s.steps) / (best["full"][0] / best["full"][1].stats.steps)
            rows.append([
                label, dof, f"{t_form:.2f}", newton, s.steps, f"{rate:.1f}", f"{1e3 * wall / s.steps:.3f}", f"{cost:.2f}", f"{window / wall:.3f}",
                f"{s.iterations / s.steps:.2f}", f"{s.factorizations / s.steps:.2f}", s.rejected,
                f"{pct[0]:.1f}", f"{pct[1]:.1f}", f"{pct[2]:.1f}", f"{100 - sum(pct):.1f}", target,
            ])
    head = ["mesh", "DOF", "form[s]", "newton", "steps", "steps/s", "ms/step", "x full", "RTF", "it/step", "fact/st", "rej",
            "asm%", "fact%", "solve%", "other%", "target"]
    meshes = QUICK_MESHES if quick else MESHES
    return table(head, rows, "lrrlrrrrrrrrrrrrl", title="driven fin (no ground), steady window after the ramp") + [
        "",
        f"h = {H:g} s fixed (h_min = h/64), rho_inf = 0.8; windows from t = {STEADY_START:g} s (after the ramp): " + ", ".join(f"{m[0]} {m[3]:g} s" for m in meshes)
        + "; fastest of " + ", ".join(f"{m[4]}" for m in meshes) + " interleaved rounds (full, modified, full, ...);",
        "x full = ms/step against full Newton's on the same mesh in the same run; RTF = simulated s / wall s; it/step = Newton iterations (corrections) per step; fact/st = factorisations per step;",
        "asm/fact/solve = shares of the wall time of advance() from integ.stats (asm: Scene.evaluate, mass and constraint terms);",
        "other = prediction, prescribed motion, residual norms, updates, state copies. form = fin.form(0.0) (static, not in the step figures).",
    ]


def _budget_table(nr: int, nb: int, label: str) -> list[str]:
    """Per-step counts and isolated costs of the parts of a step (see the module docstring)."""
    import numpy as np

    from physics.effects.base import EvaluationContext
    from physics.fin import Fin
    from physics.integrators.newton import dynamic_residual
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
    from physics.solvers.factorization import Factorization

    fin = Fin(_spec(nr, nb))
    sc = fin.scene
    q0 = fin.form(0.0)
    window = 0.1
    _, _, mid = _integrate(fin, q0, "modified", H, STEADY_START)  # a steady state after the ramp
    ctx = EvaluationContext(sc, mid.q, mid.v, mid.t, 1.0, mid.extras)

    def cost(fn, number=200):
        fn()
        return min(timeit.repeat(fn, number=number, repeat=7)) / number

    integ = GeneralizedAlpha(sc, IntegratorSettings(rho_inf=0.8, h_max=H, h_min=H / 64))
    ev = sc.evaluate(ctx, True, tangent_weights=integ.iteration_weights(H))  # as the integrator asks
    data = ev.combined
    fact = Factorization(sc.pattern.matrix(data))
    rhs = np.ones(sc.n_unknowns)
    mu = integ.mass
    inertia, r = np.empty(sc.n_unknowns), np.empty(sc.n_unknowns)
    times = iter(mid.t + 1e-7 * np.arange(1, 10**7))
    unit = {
        "evaluate F": cost(lambda: sc.evaluate(ctx, False)),
        "evaluate FT": cost(lambda: sc.evaluate(ctx, True, tangent_weights=integ.iteration_weights(H)), 50),
        "factorise": cost(lambda: Factorization(sc.pattern.matrix(data)), 50),
        "solve": cost(lambda: fact.solve(rhs)),
        "prescribed motion": cost(lambda: sc.prescribed_motion(next(times), mid.extras)),
        "residual M qdd + f": cost(lambda: dynamic_residual(mu.indptr, mu.indices, mu.data, mid.qdd, ev.residual, sc.unknowns, inertia, r)),
    }
    rows = []
    for newton in ("full", "modified"):
        counts = {"evaluate F": 0, "evaluate FT": 0}
        original = sc.evaluate

        def counting(ctx, want_tangent, tangent_weights=None, original=original, counts=counts):
            counts["evaluate FT" if want_tangent else "evaluate F"] += 1
            return original(ctx, want_tangent, tangent_weights)

        sc.evaluate = counting
        try:
            _, integ_c, _ = _integrate_from(fin, mid, newton, H, window, compiled=False)
        finally:
            del sc.evaluate
        s = integ_c.stats
        per_step = {
            "evaluate F": counts["evaluate F"] / s.steps,
            "evaluate FT": counts["evaluate FT"] / s.steps,
            "factorise": s.factorizations / s.steps,
            "solve": (s.iterations) / s.steps,
            "prescribed motion": 1.0,
            "residual M qdd + f": (s.iterations + s.steps) / s.steps,  # once per Newton iteration
        }
        step_time = min(_integrate_from(fin, mid, newton, H, window, compiled=False)[0] for _ in range(5)) / s.steps
        compiled_time = min(_integrate_from(fin, mid, newton, H, window)[0] for _ in range(5)) / s.steps
        accounted = 0.0
        for part, n in per_step.items():
            t = n * unit[part]
            accounted += t
            rows.append([newton, part, f"{n:.2f}", f"{1e6 * unit[part]:.1f}", f"{1e6 * t:.1f}", f"{100 * t / step_time:.1f}"])
        rest = step_time - accounted
        rows.append([newton, "integrator Python (rest)", "", "", f"{1e6 * rest:.1f}", f"{100 * rest / step_time:.1f}"])
        rows.append([newton, "step (measured)", "", "", f"{1e6 * step_time:.1f}", "100.0"])
        rows.append([newton, "step, compiled core (measured)", "", "", f"{1e6 * compiled_time:.1f}", f"{100 * compiled_time / step_time:.1f}"])
    head = ["newton", "part", "per step", "us each", "us/step", "% of step"]
    return table(head, rows, "llrrrr", title=f"step budget, {label} mesh ({nr} x {nb}, {sc.n_unknowns} unknowns), h = {H:g} s, {window:g} s window from t = {STEADY_START:g} s") + [
        "per step: calls per step counted in the run; us each: that call alone at a state of the run (fastest of 7 x 200 calls);",
        "evaluate F / FT = Scene.evaluate without / with tangent (plate kernel + scatter + gravity); residual M qdd + f = (M qdd)[u] + f[u] and its norms, once per iteration;",
        "rest = measured step - sum of the parts: prediction, residual/norm/update arithmetic, EvaluationContext/State objects, stats;",
        "the parts are those of the requested path (compiled_iterations=False: every evaluation and solve asked of Python); the last row is the",
        "default, where the Newton core evaluates and solves itself (physics/integrators/newton.py).",
    ]


# ---- --compare REV: the same steps with the physics package of another revision ------------------
def _extract(rev: str) -> Path:
    """The repository's physics/ at `rev`, extracted once under the temporary directory."""
    sha = subprocess.run(["git", "rev-parse", rev], cwd=REPO_ROOT, capture_output=True, text=True, check=True).stdout.strip()
    root = Path(tempfile.gettempdir()) / f"fufgym_physics_{hashlib.sha1(sha.encode()).hexdigest()[:12]}"
    if not (root / "physics").is_dir():
        root.mkdir(exist_ok=True)
        archive = subprocess.run(["git", "archive", sha, "physics"], cwd=REPO_ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(root)], input=archive, check=True)
    return root


def _worker(options: dict) -> dict:
    """Time the fin's steps with whichever physics package comes first on sys.path."""
    import numpy as np

    import physics
    from physics.fin import Fin

    fin = Fin(_spec(options["n_radial"], options["n_per_bay"]))
    q0 = fin.form(0.0)
    _integrate(fin, q0, options["newton"], H, 3 * H)
    best = None
    for _ in range(options["repeats"]):
        wall, integ, st = _integrate(fin, q0, options["newton"], H, options["window"])
        best = wall if best is None else min(best, wall)
    np.save(options["out"], st.q)
    return {"wall": best, "steps": integ.stats.steps, "physics": str(Path(physics.__file__).parent)}


def _compare(rev: str) -> list[str]:
    import numpy as np

    old_root = _extract(rev)
    cases = [("coarse", 5, 1, 0.1), ("medium", 5, 6, 0.05)]
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="fufgym_bench_fin_"))
    for label, nr, nb, window in cases:
        for newton in ("full", "modified"):
            best = {}
            for rnd in range(COMPARE_ROUNDS):
                for which, root in (("old", old_root), ("new", REPO_ROOT)):
                    out = tmp / f"{label}_{newton}_{which}.npy"
                    opts = dict(n_radial=nr, n_per_bay=nb, newton=newton, window=window, repeats=3, out=str(out))
                    env = dict(os.environ, **THREAD_VARS, PYTHONPATH=str(root))
                    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(opts)],
                                          env=env, cwd=str(tmp), capture_output=True, text=True)
                    if proc.returncode != 0:
                        raise RuntimeError(f"compare worker ({which}) failed:\n{proc.stderr[-2000:]}")
                    res = json.loads(proc.stdout.strip().splitlines()[-1])
                    if which not in best or res["wall"] < best[which]["wall"]:
                        best[which] = res
            same = np.array_equal(np.load(tmp / f"{label}_{newton}_old.npy"), np.load(tmp / f"{label}_{newton}_new.npy"))
            o, n = best["old"], best["new"]
            rows.append([label, newton, o["steps"], f"{o['steps'] / o['wall']:.0f}", f"{n['steps'] / n['wall']:.0f}",
                         f"{o['wall'] / n['wall']:.2f}", "yes" if same else "NO"])
    head = ["mesh", "newton", "steps", f"steps/s at {rev}", "steps/s working tree", "speed-up", "final q bitwise equal"]
    return table(head, rows, "llrrrrl", title=f"before/after: physics at {rev} ({old_root}) against the working tree, alternating worker processes,"
                 f" fastest of {COMPARE_ROUNDS} x 3 runs each")


def measure(quick: bool, compare: str | None = None) -> list[str]:
    lines = [f"fufgym fin benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", machine_line(), ""]
    # Warm-up: compile the kernels (numba cache) outside every timed region.
    from physics.fin import Fin

    warm = Fin(_spec(5, 1))
    q = warm.form(0.0)
    _integrate(warm, q, "full", H, 3 * H)
    _integrate(warm, q, "modified", H, 3 * H)
    lines += _step_table(quick) + [stage_line("steps")]
    if not quick:
        lines += [""] + _budget_table(5, 1, "coarse") + [stage_line("step budget")]
    if compare:
        lines += [""] + _compare(compare) + [stage_line("before/after")]
    return lines


def run(quick: bool = False, markdown: str | None = None, compare: str | None = None, json_out: bool = False) -> int:
    argv = (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else []) + (["--compare", compare] if compare else []) + (["--json"] if json_out else [])
    code = reexec_single_core(__file__, argv)
    if code is not None:
        return code
    return publish(measure(quick, compare), markdown, json_out=json_out, benchmark="fin")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="two meshes, shorter windows, no step budget")
    p.add_argument("--markdown", metavar="FILE", help="also write the tables to FILE")
    p.add_argument("--compare", metavar="REV", help="also time the coarse/medium steps of physics/ at git revision REV against the working tree")
    p.add_argument("--json", action="store_true", help="print every table's rows as a JSON list on stdout (the tables go to stderr)")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.worker:
        print(json.dumps(_worker(json.loads(a.worker))))
        return 0
    return run(quick=a.quick, markdown=a.markdown, compare=a.compare, json_out=a.json)


if __name__ == "__main__":
    sys.exit(main())
