"""Speed and behaviour of two trees of this repository side by side (a commit before a change and
the change), each measured in its own subprocess with PYTHONPATH at its tree.

    PYTHONPATH=. python benchmarks/compare_trees.py --base ../tree-before --new . [--rounds 10] [--behaviour]

Speed (the figures of `fufgym bench contact --quick` and `fufgym bench env --quick`): for each
figure one process per tree sets the measurement up, then the two measure in turn, one run
each, over the rounds, and each figure is the best of its rounds (the machine is shared: a burst
of foreign load hits both trees alike). One numba and one BLAS thread.
  crawl coarse / medium: configs/experiments/crawl.yaml of each tree on that mesh, the last gait
      period 8..12 s from the crawl's state at 8 s (reached untimed): real-time factor = 4 s /
      wall;
  env fast / balanced: FinCrawl-v0 at that fidelity preset, the nominal gait at mu = 0.6, 40 env
      steps from reset: env steps per CPU second of the steps;
  requested: the same with IntegratorSettings(compiled_iterations=False), every evaluation
      through Scene.evaluate and every solve through Factorization.solve.
Behaviour (--behaviour): the whole 12 s crawl on the coarse and medium meshes (final q, v and the
marker M at every step), a 5 s env episode per preset (observations, rewards, thrust, marker M
per env step), and every validation case's metric values; printed as the largest difference
relative to the base's largest entry, 0 where bitwise equal.
--ground-kernel (in the tree on PYTHONPATH): one ground-contact kernel pass against one Newton
iteration of the crawl.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

THREADS = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
MESHES = {"coarse": (5, 2), "medium": (5, 4)}
PRESETS = ("fast", "balanced")
ENV_STEPS = 40
WINDOW = (8.0, 12.0)


# ---- the measurements (run in a child process, in the tree on PYTHONPATH) -----------------------
def _crawl_settings(cfg, compiled):
    from physics.integrators.generalized_alpha import IntegratorSettings

    d = cfg.dynamics
    return IntegratorSettings(rho_inf=d.rho_inf, h_max=d.step, h_min=d.min_step, rtol=d.rtol, atol=d.atol, newton=d.newton, compiled_iterations=compiled)


def crawl_speed(mesh: str, compiled: bool):
    """A function timing the crawl's window once: its real-time factor (4 s / wall)."""
    from fufgym.experiments.contact import crawling_fin, load_config
    from physics.integrators.generalized_alpha import GeneralizedAlpha

    cfg = load_config("crawl")
    nr, nb = MESHES[mesh]
    fin, _ = crawling_fin(cfg, n_radial=nr, n_per_bay=nb)
    settings = _crawl_settings(cfg, compiled)
    integ = GeneralizedAlpha(fin.scene, settings)
    state = integ.advance(integ.initial_state(q=fin.form(0.0), extras=fin.initial_extras(), h=cfg.dynamics.step), WINDOW[0])

    def measure():
        integ = GeneralizedAlpha(fin.scene, settings)
        start = integ.initial_state(q=state.q, v=state.v, extras=state.extras, t=state.t, h=state.h)
        t0 = time.perf_counter()
        integ.advance(start, WINDOW[1])
        return (WINDOW[1] - WINDOW[0]) / (time.perf_counter() - t0)

    return measure


def _env(preset: str, compiled: bool):
    import gymnasium as gym

    import fufgym  # noqa: F401
    from fufgym.envs import simulation

    if not compiled:
        made = simulation.integrator_settings
        simulation.integrator_settings = lambda fidelity: __import__("dataclasses").replace(made(fidelity), compiled_iterations=False)
    return gym.make("fufgym/FinCrawl-v0", fidelity=preset).unwrapped


def env_speed(preset: str, compiled: bool):
    """A function running ENV_STEPS env steps from reset once: env steps per CPU second."""
    env = _env(preset, compiled)

    def measure():
        env.reset(seed=0, options={"friction": 0.6})
        a = env.action_mapping.nominal_action()
        c0 = time.process_time()
        for _ in range(ENV_STEPS):
            env.step(a)
        return ENV_STEPS / (time.process_time() - c0)

    return measure


def crawl_behaviour(mesh: str, out: str, start: str = "") -> dict:
    """The whole crawl (config.periods) on one mesh, into the .npz `out`: the formed state q0, the
    final q and v, per step t, marker M and the X friction and normal force totals, and the step
    statistics; start: an .npz whose q0 to start from instead of this tree's formation."""
    import numpy as np

    from fufgym.experiments.contact import crawling_fin, load_config
    from physics.integrators.generalized_alpha import GeneralizedAlpha

    cfg = load_config("crawl")
    nr, nb = MESHES[mesh]
    fin, contact = crawling_fin(cfg, n_radial=nr, n_per_bay=nb)
    q0 = np.load(start)["q0"] if start else fin.form(0.0)
    integ = GeneralizedAlpha(fin.scene, _crawl_settings(cfg, True))
    marker = fin.scene.offset(fin.plate) + 9 * fin.markers["M"]
    rows = []

    def record(s):
        h = s.extras[contact.history_key]
        rows.append((s.t, *s.q[marker : marker + 3], h.friction_force[:, 0].sum(), h.normal_force[:, 2].sum()))

    state = integ.advance(integ.initial_state(q=q0, extras=fin.initial_extras(), h=cfg.dynamics.step), cfg.periods / fin.spec.frequency, on_step=record)
    r = np.array(rows)
    np.savez(out, q0=q0, q=state.q, v=state.v, t=r[:, 0], marker=r[:, 1:4], thrust=r[:, 4], normal=r[:, 5], period=1.0 / fin.spec.frequency,
             stats=np.array([integ.stats.steps, integ.stats.rejected, integ.stats.iterations, integ.stats.factorizations]))
    return {}


def env_behaviour(preset: str, out: str) -> dict:
    import numpy as np

    env = _env(preset, True)
    obs, info = env.reset(seed=0, options={"friction": 0.6})
    a = env.action_mapping.nominal_action()
    observations, rewards, thrust, marker = [obs], [], [], []
    for _ in range(50):
        obs, r, term, trunc, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        thrust.append(info["thrust"])
        marker.append(info["marker_M"])
    np.savez(out, obs=np.array(observations), reward=np.array(rewards), thrust=np.array(thrust), marker=np.array(marker), q=env.sim.state.q)
    return {}


def validation(out: str) -> dict:
    from physics.validation import case_names, run_case

    values = {}
    for name in case_names():
        for m in run_case(name).metrics:
            values[f"{name}: {m.metric}"] = float(m.value)
    Path(out).write_text(json.dumps(values))
    return {}


def ground_kernel_cost() -> None:
    """In this tree: one ground-contact kernel pass with the tangent (GroundContact.evaluate, fastest
    of 7 x 200) at the crawl's state at 8 s (coarse, medium) and at the fast env's after 2 s,
    against one Newton iteration there (the following window's wall time over its iterations,
    each step's first counted: iterations + steps)."""
    import timeit

    import numpy as np

    from fufgym.experiments.contact import crawling_fin, load_config
    from physics.effects.base import EvaluationContext
    from physics.integrators.generalized_alpha import GeneralizedAlpha

    cfg = load_config("crawl")
    for mesh in MESHES:
        nr, nb = MESHES[mesh]
        fin, contact = crawling_fin(cfg, n_radial=nr, n_per_bay=nb)
        settings = _crawl_settings(cfg, True)
        integ = GeneralizedAlpha(fin.scene, settings)
        state = integ.advance(integ.initial_state(q=fin.form(0.0), extras=fin.initial_extras(), h=cfg.dynamics.step), WINDOW[0])
        ctx = EvaluationContext(fin.scene, state.q, state.v, state.t, 1.0, state.extras)
        f = np.zeros(fin.scene.n_coordinates)
        kernel = min(timeit.repeat(lambda: contact.evaluate(ctx, f, True), number=200, repeat=7)) / 200
        integ = GeneralizedAlpha(fin.scene, settings)
        start = integ.initial_state(q=state.q, v=state.v, extras=state.extras, t=state.t, h=state.h)
        t0 = time.perf_counter()
        integ.advance(start, WINDOW[1])
        per_iteration = (time.perf_counter() - t0) / (integ.stats.iterations + integ.stats.steps)
        print(f"crawl {mesh}: {contact.n_points} points, ground kernel with tangent {1e6 * kernel:.1f} us per pass, "
              f"{1e6 * per_iteration:.0f} us per Newton iteration (iterations + steps over 8..12 s): {100 * kernel / per_iteration:.1f} %")
    env = _env("fast", True)
    env.reset(seed=0, options={"friction": 0.6})
    a = env.action_mapping.nominal_action()
    for _ in range(20):
        env.step(a)
    sim, contact = env.sim, env.sim.model.contact
    state = sim.state
    ctx = EvaluationContext(sim.integ.scene, state.q, state.v, state.t, 1.0, state.extras)
    f = np.zeros(sim.integ.scene.n_coordinates)
    kernel = min(timeit.repeat(lambda: contact.evaluate(ctx, f, True), number=200, repeat=7)) / 200
    integ = GeneralizedAlpha(sim.integ.scene, sim.integ.settings)
    t0 = time.perf_counter()
    integ.advance(integ.initial_state(q=state.q, v=state.v, extras=state.extras, t=state.t, h=state.h), state.t + 1.0)
    per_iteration = (time.perf_counter() - t0) / (integ.stats.iterations + integ.stats.steps)
    print(f"fast env: {contact.n_points} points, ground kernel with tangent {1e6 * kernel:.1f} us per pass, "
          f"{1e6 * per_iteration:.0f} us per Newton iteration (2..3 s of the nominal gait): {100 * kernel / per_iteration:.1f} %")


CHILD = {"crawl": crawl_speed, "env": env_speed}


# ---- the parent ------------------------------------------------------------------------------------
def _child(tree: Path, *args) -> dict:
    env = dict(os.environ, **THREADS, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", *map(str, args)], env=env, cwd=tree, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{tree}: {' '.join(map(str, args))} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _server(tree: Path, *args) -> subprocess.Popen:
    """A child that sets a measurement up in `tree`, then measures once per line it reads."""
    env = dict(os.environ, **THREADS, PYTHONPATH=str(tree))
    return subprocess.Popen(
        [sys.executable, str(Path(__file__).resolve()), "--serve", *map(str, args)], env=env, cwd=tree, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )


def _ask(server: subprocess.Popen) -> float:
    server.stdin.write("run\n")
    server.stdin.flush()
    line = server.stdout.readline()
    if not line:
        raise RuntimeError(f"measurement {server.args[3:]} failed (see its stderr)")
    return float(line)


def _machine() -> str:
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")), "unknown CPU")
    return f"machine: {cpu}, {os.cpu_count()} logical cores (shared); load average {' '.join(Path('/proc/loadavg').read_text().split()[:3])}"


def speed(base: Path, new: Path, rounds: int, only=None) -> None:
    items = [("crawl", m, c) for c in (1, 0) for m in MESHES] + [("env", p, c) for c in (1, 0) for p in PRESETS]
    if only:
        items = [item for item in items if f"{item[0]}-{item[1]}" in only and item[2]]
    best: dict = {}
    for kind, what, compiled in items:
        servers = {"base": _server(base, kind, what, compiled), "new": _server(new, kind, what, compiled)}
        try:
            for r in range(rounds):
                for label in ("base", "new") if r % 2 == 0 else ("new", "base"):
                    key = (kind, what, compiled, label)
                    best[key] = max(best.get(key, 0.0), _ask(servers[label]))
        finally:
            for server in servers.values():
                server.stdin.close()
                server.wait()
        b, n = best[(kind, what, compiled, "base")], best[(kind, what, compiled, "new")]
        print(f"  {kind} {what} {'compiled' if compiled else 'requested'}: base {b:.2f}, new {n:.2f}", flush=True)
    print(f"\n{_machine()} (at the end)")
    print(f"{'figure':46s} {'base':>8s} {'new':>8s} {'new/base':>9s}")
    for kind, what, compiled in items:
        unit = "real-time factor" if kind == "crawl" else "env steps per CPU s"
        b, n = best[(kind, what, compiled, "base")], best[(kind, what, compiled, "new")]
        print(f"{f'{kind} {what}, {unit}' + ('' if compiled else ', requested'):46s} {b:8.2f} {n:8.2f} {n / b:9.3f}")


def _relative(a, b) -> float:
    import numpy as np

    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return float("inf")
    scale = np.abs(b).max() if b.size else 0.0
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a - b).max(initial=0.0))


def _crawl_outputs(a, b) -> str:
    """The crawl's physical outputs compared: the last-period mean thrust (X friction) of each and
    the largest distance of marker M between them on a common time grid after the first period."""
    import numpy as np

    def mean_thrust(f):
        m = f["t"] >= f["t"][-1] - float(f["period"]) - 1e-12
        return float(np.trapezoid(f["thrust"][m], f["t"][m]) / (f["t"][m][-1] - f["t"][m][0]))

    grid = np.linspace(float(b["period"]), float(b["t"][-1]), 4001)
    ma = np.stack([np.interp(grid, a["t"], a["marker"][:, k]) for k in range(3)], axis=1)
    mb = np.stack([np.interp(grid, b["t"], b["marker"][:, k]) for k in range(3)], axis=1)
    ta, tb = mean_thrust(a), mean_thrust(b)
    return (f"last-period mean thrust {tb:.6f} N (base), {ta:.6f} N (new), difference {100 * (ta - tb) / abs(tb):+.4f} %; "
            f"marker M at most {1e6 * float(np.linalg.norm(ma - mb, axis=1).max()):.3f} um apart; steps/rejected/iterations/factorisations "
            f"{'/'.join(map(str, b['stats']))} (base), {'/'.join(map(str, a['stats']))} (new)")


def behaviour(base: Path, new: Path) -> None:
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        for mesh in MESHES:
            files = {label: Path(tmp) / f"crawl-{mesh}-{label}.npz" for label in ("base", "new", "new-from-base")}
            _child(base, "crawl-behaviour", mesh, files["base"])
            _child(new, "crawl-behaviour", mesh, files["new"])
            _child(new, "crawl-behaviour", mesh, files["new-from-base"], files["base"])
            b, a, c = (np.load(files[k]) for k in ("base", "new", "new-from-base"))
            print(f"crawl {mesh}, formed state: max |new - base| / max |base| {_relative(a['q0'], b['q0']):.2e}", flush=True)
            print(f"crawl {mesh}, from the base's formed state: " + ", ".join(f"{k} {_relative(c[k], b[k]):.2e}" for k in ("q", "v", "marker", "thrust", "stats")), flush=True)
            print(f"crawl {mesh}, each tree's own formation: {_crawl_outputs(a, b)}", flush=True)
        for preset in PRESETS:
            files = {label: Path(tmp) / f"env-{preset}-{label}.npz" for label in ("base", "new")}
            for label, tree in (("base", base), ("new", new)):
                _child(tree, "env-behaviour", preset, files[label])
            a, b = np.load(files["new"]), np.load(files["base"])
            print(f"env {preset}, 50 env steps: max |new - base| / max |base|: " + ", ".join(f"{k} {_relative(a[k], b[k]):.2e}" for k in b.files), flush=True)
        files = {label: Path(tmp) / f"validation-{label}.json" for label in ("base", "new")}
        for label, tree in (("base", base), ("new", new)):
            _child(tree, "validation", files[label])
        a, b = (json.loads(files[k].read_text()) for k in ("new", "base"))
        common = [k for k in b if k in a]

        def rel(k):
            return abs(a[k] - b[k]) / abs(b[k]) if b[k] else abs(a[k])

        worst = max(common, key=rel)
        equal = sum(a[k] == b[k] for k in common)
        print(f"validation: {len(common)} metric values in both trees ({len({k.split(':')[0] for k in common})} cases), {equal} bitwise equal, "
              f"largest relative difference {rel(worst):.2e} ({worst}); only in base: {sorted(set(b) - set(a))}; only in new: {sorted(set(a) - set(b))}")
        for k in sorted(common, key=lambda k: -rel(k))[:8]:
            if a[k] != b[k]:
                print(f"  {k}: base {b[k]!r}, new {a[k]!r}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", type=Path)
    p.add_argument("--new", type=Path, default=Path("."))
    p.add_argument("--rounds", type=int, default=10)
    p.add_argument("--only", nargs="+", metavar="FIGURE", help="only these figures, default path (crawl-coarse, crawl-medium, env-fast, env-balanced)")
    p.add_argument("--behaviour", action="store_true", help="compare results instead of speed")
    p.add_argument("--ground-kernel", action="store_true", help="the ground contact kernel's cost against a Newton iteration, in the new tree only")
    p.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    p.add_argument("--serve", nargs=3, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.serve:
        kind, what, compiled = a.serve
        measure = CHILD[kind](what, bool(int(compiled)))
        measure()  # warm-up: the first call compiles or loads what is not loaded yet
        for _ in sys.stdin:
            print(measure(), flush=True)
        return 0
    if a.child:
        kind, *rest = a.child
        if kind == "crawl-behaviour":
            out = crawl_behaviour(*rest)
        elif kind == "env-behaviour":
            out = env_behaviour(*rest)
        else:
            out = validation(*rest)
        print(json.dumps(out))
        return 0
    if a.ground_kernel:
        ground_kernel_cost()
        return 0
    base, new = a.base.resolve(), a.new.resolve()
    print(_machine() + f" (at the start); base {base}, new {new}", flush=True)
    if a.behaviour:
        behaviour(base, new)
    else:
        speed(base, new, a.rounds, a.only)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
