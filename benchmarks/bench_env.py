"""Env benchmark: speed of the fin envs per fidelity preset, the Newton modes and linear-solver
paths behind it, and the rail's carriage coupling.

    fufgym bench env [--quick] [--stage all|speed|rail|terrain] [--json] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_env.py [--quick] [--speed-only | --rail-only | --terrain-only] [--json] [--markdown FILE]

Speed: env steps per second at 10 Hz control (one env step = 0.1 s simulated) of
FinCrawl-v0 for each preset, (a) a single env in this process, (b) 2 SubprocVecEnv workers.
Rates are given per wall second and per CPU second of the processes that ran the physics
("per core": the machine is shared, so wall time includes waiting for a core), and as the CPU
cost per env step against the fast preset's in the same run. The actions
are the nominal travelling wave (what a trained gait looks like) over an episode that starts
with the ramp; rejected = physics steps the adaptive stepper cut.

Newton modes and linear solvers: each preset with newton = modified and per-step (iterations and
factorisations per physics step), and the factorisation time of each preset's iteration matrix
through the dense, banded and SuperLU paths.

Rail: the staggered carriage coupling at the fast preset against a 4x smaller coupling interval
(distance after T).

Terrain: FinTerrain-v0 (fast preset) on courses of each kind set, flat friction strips alone,
friction strips, rough ground and ramps, soft soil alone, and all four kinds, side by side in one
process: CPU per env step after the reset (the fin formed on each course), physics steps per env
step, distance crawled and the soil's mean sinkage, over several seeds (a course each). Each preset's error against the converged reference is `fufgym bench
fidelity` (benchmarks/bench_fidelity.py).

The measuring process runs with NUMBA_NUM_THREADS=1 and OPENBLAS_NUM_THREADS=1 (it re-executes
itself with them set if needed).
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
THREAD_VARS = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}

PRESETS = ("fast", "balanced", "accurate")
SPEED_STEPS = 40  # env steps per speed run (4 s simulated)
QUICK_SPEED_STEPS = 15
RAIL_SECONDS = 4.0
MU = 0.6


def _machine_line() -> str:
    import numba
    import numpy
    import scipy

    from fufgym.machine import cpu_model

    cpu = cpu_model()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"machine: {cpu}, {os.cpu_count()} logical cores, load average {load:.1f} at start; python {platform.python_version()}, "
        f"numpy {numpy.__version__}, scipy {scipy.__version__}, numba {numba.__version__}; " + ", ".join(f"{k}={os.environ.get(k)}" for k in THREAD_VARS)
    )


def run_nominal(fidelity, seconds: float, env_id: str = "fufgym/FinCrawl-v0", **overrides):
    """One nominal-gait episode at mu = MU: per-step thrust [N], marker M (n, 3) [m], carriage
    positions, wall and CPU seconds of the steps, physics and rejected step counts."""
    import gymnasium as gym
    import numpy as np

    import fufgym  # noqa: F401

    env = gym.make(env_id, fidelity=fidelity, **overrides).unwrapped  # no TimeLimit: any length
    obs, info = env.reset(seed=0, options={"friction": MU})
    a = env.unwrapped.action_mapping.nominal_action()
    n = int(round(seconds * env.unwrapped.config.control_frequency))
    thrust, marker, carriage, work = [], [info["marker_M"]], [0.0], []
    steps = rejected = 0
    error = None
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        obs, r, term, trunc, info = env.step(a)
        if "physics_error" in info:
            error = info["physics_error"]
            break
        thrust.append(info["thrust"])
        work.append(info["positive_work"])
        marker.append(info["marker_M"])
        carriage.append(info.get("carriage_position", 0.0))
        steps += info["physics_steps"]
        rejected += info["rejected_steps"]
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    env.close()
    return {
        "thrust": np.array(thrust),
        "work": np.array(work),
        "marker": np.array(marker),
        "carriage": np.array(carriage),
        "wall": wall,
        "cpu": cpu,
        "env_steps": len(thrust),
        "physics_steps": steps,
        "rejected": rejected,
        "error": error,
    }


def speed_table(quick: bool) -> list[str]:
    """Each preset's single-env speed from reset, with its CPU cost per env step against fast's in
    the same run, then the two-worker vector env."""
    from benchmarks._common import table
    from fufgym.envs.config import load_config
    from fufgym.envs.simulation import FinModel

    n = QUICK_SPEED_STEPS if quick else SPEED_STEPS
    rows, cost = [], {}
    for name in PRESETS:
        cfg = load_config(fidelity=name)
        dof = FinModel(cfg, cfg.scene.base_height, cfg.scene.shear_modulus).fin.scene.n_unknowns
        r = run_nominal(name, n / 10.0)
        if r["error"]:
            rows.append([name, dof, f"physics error after {r['env_steps']} steps: {r['error'][:80]}"] + [""] * 7)
            continue
        rate_w, rate_c = r["env_steps"] / r["wall"], r["env_steps"] / r["cpu"]
        cost[name] = r["cpu"] / r["env_steps"]
        goal = {"fast": 100.0, "balanced": 30.0, "accurate": 8.0}[name]
        ratio = f"{cost[name] / cost['fast']:.2f}" if "fast" in cost else ""
        rows.append([name, dof, f"{rate_w:.2f}", f"{rate_c:.2f}", ratio, f"{rate_c / 10:.3f}", f"{r['physics_steps'] / r['env_steps']:.1f}", r["rejected"],
                     f"{'met' if rate_c >= goal else 'missed'} (x{rate_c / goal:.2f} of {goal:g})"])
    lines = table(["preset", "DOF", "env st/s wall", "env st/s CPU", "CPU/step x fast", "RTF(CPU)", "phys st/env st", "rejected", "target (env st/CPU s)"], rows, "lrrrrrrrl",
                  title=f"single env, nominal gait, {n} env steps of 0.1 s from reset (ramp included), mu = {MU}; targets fast >= 100 (floor 50), balanced >= 30, accurate >= 8")
    vec_rows = [_vec_row(name, n) for name in (PRESETS if not quick else ("fast",))]
    lines += [""] + table(["preset", "env st/s wall (total)", "env st/s per worker-CPU s"], vec_rows,
                          title="2 SubprocVecEnv workers (one thread each), the same nominal gait, after a warm-up step")
    return lines


def newton_table(quick: bool) -> list[str]:
    """Newton modes per preset (the same nominal episode, side by side), then the linear-solver
    paths on each preset's generalised-alpha iteration matrix."""
    import gymnasium as gym
    import numpy as np

    import fufgym  # noqa: F401
    from physics import EvaluationContext
    from physics.solvers import factorization

    n = QUICK_SPEED_STEPS if quick else SPEED_STEPS
    from benchmarks._common import fastest_call, table

    rows = []
    for name in PRESETS if not quick else ("fast",):
        cpu_per_step = {}
        for newton in ("modified", "per-step"):
            env = gym.make("fufgym/FinCrawl-v0", fidelity={"preset": name, "newton": newton}).unwrapped
            env.reset(seed=0, options={"friction": MU})
            a = env.action_mapping.nominal_action()
            stats = env.sim.integ.stats
            c0 = time.process_time()
            thrust = [env.step(a)[4]["thrust"] for _ in range(n)]
            cpu = time.process_time() - c0
            cpu_per_step[newton] = cpu / n
            rows.append([name, newton, f"{n / cpu:.2f}", f"{cpu_per_step[newton] / cpu_per_step['modified']:.2f}", f"{stats.iterations / stats.steps:.2f}",
                         f"{stats.factorizations / stats.steps:.2f}", stats.rejected, f"{np.mean(thrust):.5f}"])
            env.close()
    lines = table(["preset", "newton", "env st/s CPU", "CPU/step x modified", "it/step", "fact/step", "rejected", "mean thrust N"], rows,
                  title=f"Newton modes: the nominal gait, {n} env steps from reset, mu = {MU}, one env; per-step = one factorisation per physics step")
    path_rows = []
    names = ("DENSE_LIMIT", "BANDED_LIMIT", "CHOLESKY_BAND_LIMIT", "CHOLESKY")
    limits = tuple(getattr(factorization, k) for k in names)

    def set_limits(values):
        for k, v in zip(names, values):
            setattr(factorization, k, v)

    def best(f, k=10):
        return fastest_call(f, calls=k, rounds=7)

    try:
        for name in PRESETS if not quick else ("fast",):
            env = gym.make("fufgym/FinCrawl-v0", fidelity=name).unwrapped
            env.reset(seed=0, options={"friction": MU})
            for _ in range(3):
                env.step(env.action_mapping.nominal_action())
            integ, st = env.sim.integ, env.sim.state
            sc = integ.scene
            h = integ.settings.h_max
            ctx = EvaluationContext(sc, st.q, st.v, st.t, 1.0, st.extras)
            ev = sc.evaluate(ctx, want_tangent=True, tangent_weights=integ.iteration_weights(h))  # as the integrator asks
            data = ev.combined
            A = sc.pattern.matrix(data)
            rhs = np.ones(A.shape[0])
            approx = integ.settings.newton != "full"  # what the integrator asks for (see GeneralizedAlpha.step)
            default = factorization.Factorization(A, symmetric_approximation=approx).method
            times = {}
            paths = (  # (DENSE_LIMIT, BANDED_LIMIT, CHOLESKY_BAND_LIMIT, CHOLESKY) that force each path
                ("dense", (1 << 62, -1, -1, False)),
                ("banded-cholesky", (-1, -1, 1 << 62, True)),
                ("banded", (-1, 1 << 62, -1, False)),
                ("sparse", (-1, -1, -1, False)),
            )
            for method, values in paths:
                set_limits(values)
                f = factorization.Factorization(A, symmetric_approximation=True)
                # The Cholesky column takes the symmetric part with its skew correction where the
                # matrix is too far from symmetric for the approximation.
                if f.method != method and not (method == "banded-cholesky" and f.method == "banded-cholesky+skew"):  # the symmetric part is not positive definite here
                    times[method] = (float("nan"), float("nan"))
                    continue
                times[method] = (best(lambda: factorization.Factorization(A, symmetric_approximation=True)), best(lambda: f.solve(rhs), 100))
            set_limits(limits)
            # The integrator's own call: from the pattern's values (Factorization.of_pattern).
            t_pattern = best(lambda: factorization.Factorization.of_pattern(sc.pattern, data, symmetric_approximation=approx))
            half = factorization._band_plan(A.tocsr()).half_band
            path_rows.append([name, A.shape[0], half] + [f"{1e3 * times[m][0]:.2f}" for m in ("dense", "banded-cholesky", "banded", "sparse")]
                             + [f"{times[m][0] / times['banded-cholesky'][0]:.2f}" for m in ("dense", "banded", "sparse")]
                             + [f"{1e3 * times[m][1]:.3f}" for m in ("banded-cholesky", "banded", "sparse")] + [default, f"{1e3 * t_pattern:.2f}"])
            env.close()
    finally:
        set_limits(limits)
    lines += [""] + table(
        ["preset", "unknowns", "half-band", "dense ms", "chol ms", "banded ms", "SuperLU ms", "dense x chol", "banded x chol", "SuperLU x chol",
         "chol solve ms", "banded solve ms", "SuperLU solve ms", "integrator's path", "its call ms"], path_rows,
        title="linear solver paths (physics.solvers.factorization.Factorization) on the iteration matrix after 0.3 s of the nominal gait, fastest of 7 x 10 calls",
    )
    lines.append(
        f"CHOLESKY_BAND_LIMIT = half-bandwidth {limits[2]}, LU family DENSE_LIMIT = {limits[0]} unknowns, BANDED_LIMIT = half-bandwidth {limits[1]} (reverse Cuthill-McKee order); chol = banded Cholesky of the "
        "symmetric part (symmetric_approximation, as modified and per-step Newton use it; with the exact skew correction, banded-cholesky+skew, beyond its asymmetry limit); banded = banded LU; SuperLU with MMD_AT_PLUS_A ordering; "
        "x chol = factorisation time against banded Cholesky's on the same matrix; the columns time Factorization(csr matrix); the integrator calls Factorization.of_pattern (its call)"
    )
    return lines


def _vec_row(name: str, n: int) -> list:
    """[preset, env steps per wall second (both workers), per worker-CPU second]."""
    import numpy as np

    from fufgym.envs.vector import make_vec_env

    venv = make_vec_env("fufgym/FinCrawl-v0", n_envs=2, kind="sb3", seed=0, fidelity=name, randomization={"friction": [MU, MU]}, max_episode_steps=10 * n)
    try:
        venv.reset()
        from fufgym.envs.config import load_config
        from fufgym.envs.task import ActionMapping

        cfg = load_config(fidelity=name)
        a = np.stack([ActionMapping(cfg.scene.n_rays, cfg.action, cfg.gait).nominal_action()] * 2)
        venv.step(a)  # warm-up: first factorisations
        cpu0 = sum(i["cpu_seconds"] for i in venv.env_method("runtime_info"))
        w0 = time.perf_counter()
        steps = 0
        for _ in range(n - 1):
            _, _, dones, infos = venv.step(a)
            steps += 2
            if any("physics_error" in i for i in infos):
                return [name, "physics error in a worker", ""]
        wall = time.perf_counter() - w0
        cpu = sum(i["cpu_seconds"] for i in venv.env_method("runtime_info")) - cpu0
    finally:
        venv.close()
    return [name, f"{steps / wall:.2f}", f"{steps / cpu:.2f}"]


def rail_table(quick: bool) -> list[str]:
    """The rail env's staggered carriage coupling at the fast preset against a 4x smaller
    coupling interval (everything else equal): distance after the episode."""
    from fufgym.envs.config import FIDELITY_PRESETS

    from benchmarks._common import table

    seconds = RAIL_SECONDS
    dc = FIDELITY_PRESETS["fast"].coupling_interval
    rail = {}
    for c in (dc, dc / 2, dc / 4):
        rail[c] = run_nominal({"preset": "fast", "coupling_interval": c}, seconds, env_id="fufgym/FinCrawlRail-v0")
    ref = rail[dc / 4]
    rows = []
    for c, r in rail.items():
        if r["error"]:
            rows.append([f"{c:.4f}", f"physics error: {r['error'][:80]}", "", "", "", ""])
            continue
        d = r["carriage"][-1]
        v = (r["carriage"][-1] - r["carriage"][-2]) / 0.1
        rows.append([f"{c:.4f}", f"{1e3 * d:.2f}", f"{1e3 * (d - ref['carriage'][-1]):+.2f}", f"{1e3 * v:.2f}", f"{r['cpu'] / seconds:.2f}", f"{r['cpu'] / ref['cpu']:.2f}"])
    return table(["coupling s", "distance mm", "err mm", "final v mm/s", "CPU s/sim s", "CPU x smallest"], rows,
                 title=f"rail (FinCrawlRail-v0, carriage 1 kg, fast preset), nominal gait, mu = {MU}, {seconds:g} s: coupling interval against a 4x smaller one")


TERRAIN_KINDS = (("friction",), ("friction", "rough", "ramp"), ("soft",), ("friction", "rough", "ramp", "soft"))
TERRAIN_SEEDS, QUICK_TERRAIN_SEEDS = 5, 2
TERRAIN_STEPS = 20  # env steps per episode (2 s simulated)


def _terrain_episode(kinds, seed: int, steps: int) -> dict:
    """One nominal-gait episode of FinTerrain-v0 (fast preset) on a course of `kinds` drawn from
    `seed`: CPU seconds of the steps (after the reset), physics steps, distance [m], the soil's
    mean sinkage over the steps [m] (nan without soil), the reset's CPU seconds."""
    import gymnasium as gym
    import numpy as np

    import fufgym  # noqa: F401

    env = gym.make("fufgym/FinTerrain-v0", fidelity="fast", terrain={"kinds": list(kinds)}).unwrapped
    c0 = time.process_time()
    _, info = env.reset(seed=seed, options={"friction": MU})
    reset_cpu = time.process_time() - c0
    a = env.action_mapping.nominal_action()
    physics, sinkage, error = 0, [], None
    c0 = time.process_time()
    for _ in range(steps):
        _, _, _, _, info = env.step(a)
        if "physics_error" in info:
            error = info["physics_error"]
            break
        physics += info["physics_steps"]
        sinkage.append(info.get("ground_sinkage", np.nan))
    cpu = time.process_time() - c0
    env.close()
    return {"cpu": cpu, "steps": steps, "physics": physics, "distance": float(info.get("carriage_position", np.nan)), "sinkage": float(np.mean(sinkage)) if sinkage else np.nan, "reset_cpu": reset_cpu, "error": error}


def terrain_table(quick: bool) -> list[str]:
    """CPU per env step of FinTerrain-v0 per course kind set, mean and spread over seeds, against
    the flat friction strips' in the same run."""
    import numpy as np

    from benchmarks._common import table

    seeds = range(QUICK_TERRAIN_SEEDS if quick else TERRAIN_SEEDS)
    rows, base = [], None
    for kinds in TERRAIN_KINDS:
        runs = [_terrain_episode(kinds, seed, TERRAIN_STEPS) for seed in seeds]
        failed = [r for r in runs if r["error"]]
        ok = [r for r in runs if not r["error"]]
        per_step = np.array([r["cpu"] / r["steps"] for r in ok])
        base = per_step.mean() if base is None else base
        sink = np.array([r["sinkage"] for r in ok])
        rows.append([
            ", ".join(kinds), f"{len(ok)}/{len(runs)}", f"{1e3 * per_step.mean():.0f} +- {1e3 * per_step.std():.0f}", f"{per_step.mean() / base:.2f}",
            f"{np.mean([r['physics'] / r['steps'] for r in ok]):.1f}", f"{np.mean([r['reset_cpu'] for r in ok]):.2f}",
            f"{1e3 * np.mean([r['distance'] for r in ok]):.1f}", "" if np.all(np.isnan(sink)) else f"{1e3 * np.nanmean(sink):.2f}",
            "; ".join(r["error"][:60] for r in failed),
        ])
    return table(["course kinds", "episodes ok", "CPU ms/env step (mean +- sd)", "x friction", "phys st/env st", "reset CPU s", "distance mm", "soil sinkage mm", "errors"], rows, "lrrrrrrrl",
                 title=f"FinTerrain-v0, fast preset, nominal gait, mu {MU} beyond the course, {TERRAIN_STEPS} env steps of 0.1 s per episode, one course per seed ({len(seeds)} seeds)")


def measure(quick: bool, speed: bool = True, rail: bool = True, terrain: bool = True) -> list[str]:
    from fufgym.envs.vector import warm_up

    warm_up()
    lines = [f"fufgym env benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", _machine_line(), ""]
    from benchmarks._common import stage_line

    if speed:
        lines += speed_table(quick) + [stage_line("speed")]
        lines += [""] + newton_table(quick) + [stage_line("Newton modes and solver paths")]
    if rail and not quick:
        lines += [""] + rail_table(quick) + [stage_line("rail coupling")]
    if terrain:
        lines += [""] + terrain_table(quick) + [stage_line("terrain courses")]
    return lines


ONLY = ("speed", "rail", "terrain")


def run(quick: bool = False, markdown: str | None = None, stage: str = "all", json_out: bool = False) -> int:
    """Measure every stage ("all") or one of ONLY in a process with THREAD_VARS set."""
    if stage not in ("all",) + ONLY:
        raise ValueError(f"stage must be 'all' or one of {ONLY}, got {stage!r}")
    only = None if stage == "all" else stage
    if any(os.environ.get(k) != v for k, v in THREAD_VARS.items()):
        env = dict(os.environ, **THREAD_VARS)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH")]))
        cmd = [sys.executable, str(Path(__file__).resolve())] + (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else [])
        cmd += ([f"--{only}-only"] if only else []) + (["--json"] if json_out else [])
        return subprocess.run(cmd, env=env, cwd=os.getcwd()).returncode
    if str(REPO_ROOT) not in sys.path:
        sys.path.insert(0, str(REPO_ROOT))
    from benchmarks._common import publish

    stages = {name: only in (None, name) for name in ONLY}
    return publish(measure(quick, **stages), markdown, json_out=json_out, benchmark="env")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="shorter speed runs, vec env for fast only, no rail table, 2 terrain seeds")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--speed-only", action="store_const", const="speed", dest="only", help="only the speed tables")
    group.add_argument("--rail-only", action="store_const", const="rail", dest="only", help="only the rail coupling table")
    group.add_argument("--terrain-only", action="store_const", const="terrain", dest="only", help="only the terrain courses table")
    p.add_argument("--markdown", metavar="FILE", help="also write the tables to FILE")
    p.add_argument("--json", action="store_true", help="print every table's rows as a JSON list on stdout (the tables go to stderr)")
    a = p.parse_args(argv)
    return run(quick=a.quick, markdown=a.markdown, stage=a.only or "all", json_out=a.json)


if __name__ == "__main__":
    raise SystemExit(main())
