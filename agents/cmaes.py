"""CMA-ES over open-loop gaits: the classical optimiser a learned gait has to beat.

A gait is the env's absolute action (2N + 1 values in [-1, 1]: per-ray amplitude, per-ray
phase, the common frequency) held fixed for the whole episode (agents.baselines.FixedGait). The
`cma` package's CMA-ES maximises the mean episode reward, in two forms (agents.config.CMAESConfig):

    robust   one gait for every mu: the objective averages over cma_es.robust_friction, points of
             the training distribution of mu; it never sees the evaluated coefficients
    oracle   one gait per evaluated mu, optimised at that mu: the best an open-loop gait can do
             when mu is known

Every (target, seed) optimisation is independent and seeded: CMA-ES's own sampling (cma draws
from numpy's global generator, which is kept per optimisation and restored around each draw)
and the objective's episodes (seeds episode_seed + k, the same for every candidate) are fixed,
and the episodes are deterministic. All optimisations advance together, one generation at a
time, and a generation's episodes (candidates x mu x episodes, over every optimisation) are one
batch of tasks for the backend (agents.parallel: local processes or Ray), so the result does not
depend on where they ran.

Outputs in the results folder (`fufgym optimize --out DIR`):

    runs/<target>_seed<S>.json   one optimisation: the best gait, its objective, the budget and
                                 the convergence curve; cached: a rerun with the same settings,
                                 env and physics (fingerprint) reads it instead of optimising
    curve.csv                    every optimisation's curve, one row per generation
    convergence.png              best objective so far against episodes, per optimisation
    summary.md                   one row per optimisation

`fufgym evaluate --policy cma-es-robust cma-es-oracle --cma-es DIR` rolls the cached gaits out
(agents.baselines.OptimizedGait) without optimising again.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.config import CMAESConfig

RESULT_VERSION = 1


def target_name(target: str, mu: float | None) -> str:
    return "robust" if target == "robust" else f"oracle_mu{mu:g}"


def planned(config: CMAESConfig) -> list[tuple[str, tuple[float, ...], int]]:
    """(name, objective's friction coefficients, seed) of every optimisation the config asks for."""
    out = []
    for seed in config.seeds:
        if "robust" in config.targets:
            out.append(("robust", tuple(float(m) for m in config.robust_friction), int(seed)))
        if "oracle" in config.targets:
            out += [(target_name("oracle", m), (float(m),), int(seed)) for m in config.friction]
    return out


def start_action(config: CMAESConfig, env_config) -> np.ndarray:
    """The initial mean: the nominal travelling wave as an absolute action, or the box's centre."""
    from fufgym.envs.config import load_config
    from fufgym.envs.task import ActionMapping

    cfg = load_config(env_config, action={"mode": "absolute"})
    mapping = ActionMapping(cfg.scene.n_rays, cfg.action, cfg.gait)
    return mapping.nominal_action().astype(float) if config.start == "nominal" else np.zeros(mapping.dim)


def fingerprint(*, name: str, friction, seed: int, config: CMAESConfig, env_id: str, env_config, max_episode_steps, physics: str) -> str:
    """What an optimisation's result depends on: its settings, the env, the episode length and the
    physics (fufgym.calibration.evaluate.physics_hash); a cached result with another fingerprint
    is recomputed."""
    from fufgym.configuration import plain

    settings = {k: v for k, v in plain(config).items() if k not in ("targets", "friction", "robust_friction", "seeds")}
    data = {"version": RESULT_VERSION, "name": name, "friction": list(friction), "seed": seed, "settings": settings, "env_id": env_id, "env": env_config.to_dict(), "max_episode_steps": max_episode_steps, "physics": physics}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


@dataclass
class Optimisation:
    """One CMA-ES run in progress (ask/tell), with its own numpy random state."""

    name: str
    friction: tuple
    seed: int
    fingerprint: str
    es: object = None
    rng_state: tuple = None
    curve: list = field(default_factory=list)
    episodes: int = 0
    physics_errors: int = 0
    best: tuple = (-math.inf, None)  # (objective, action)
    cpu_seconds: float = 0.0

    def start(self, x0: np.ndarray, config: CMAESConfig) -> None:
        import cma

        saved = np.random.get_state()
        try:
            # cma seeds numpy's global generator (a seed of 0 would mean "from the clock").
            options = {"bounds": [-1.0, 1.0], "seed": self.seed + 1, "maxiter": config.generations, "verbose": -9}
            if config.popsize is not None:
                options["popsize"] = config.popsize
            self.es = cma.CMAEvolutionStrategy(list(x0), config.sigma0, options)
            self.rng_state = np.random.get_state()
        finally:
            np.random.set_state(saved)

    def ask(self) -> list[np.ndarray]:
        saved = np.random.get_state()
        np.random.set_state(self.rng_state)
        try:
            candidates = [np.asarray(x, float) for x in self.es.ask()]
            self.rng_state = np.random.get_state()
        finally:
            np.random.set_state(saved)
        return candidates

    def tell(self, candidates, rewards, generation: int, seconds: float) -> None:
        self.es.tell(candidates, [-r for r in rewards])
        k = int(np.argmax(rewards))
        if rewards[k] > self.best[0]:
            self.best = (float(rewards[k]), candidates[k].copy())
        self.curve.append({
            "generation": generation,
            "evaluations": int(self.es.countevals),
            "episodes": self.episodes,
            "best_reward": self.best[0],
            "generation_best": float(np.max(rewards)),
            "generation_mean": float(np.mean(rewards)),
            "generation_median": float(np.median(rewards)),
            "sigma": float(self.es.sigma),
            "seconds": seconds,
            "physics_errors": self.physics_errors,
        })


def optimize(config: CMAESConfig, *, env_id: str = "fufgym/FinCrawl-v0", env_config=None, max_episode_steps: int | None = None, out_dir, backend=None, progress: bool = True, force: bool = False, log=None) -> list[dict]:
    """Run (or read from the cache) every optimisation of `config`; returns their results.

    Args:
        env_config: the env (an EnvConfig, mapping, YAML path or None); the gait runs in its
            absolute action mode.
        out_dir: the results folder (see the module docstring).
        backend: agents.parallel backend for the episodes (default: local, one per CPU).
        force: optimise again even where the cache holds a result with the same fingerprint.
    """
    from fufgym.calibration.evaluate import physics_hash
    from fufgym.envs.config import load_config
    from fufgym.progress import Progress

    from agents.baselines import FixedGait
    from agents.evaluation import Job, run_episode
    from agents.parallel import LocalBackend, log as default_log, make_backend

    log = log or default_log
    env_config = load_config(env_config)
    out = Path(out_dir)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    physics = physics_hash()
    x0 = start_action(config, env_config)
    results: dict = {}
    todo: list[Optimisation] = []
    for name, friction, seed in planned(config):
        fp = fingerprint(name=name, friction=friction, seed=seed, config=config, env_id=env_id, env_config=env_config, max_episode_steps=max_episode_steps, physics=physics)
        path = out / "runs" / f"{name}_seed{seed}.json"
        if not force and path.exists():
            cached = json.loads(path.read_text())
            if cached.get("fingerprint") == fp:
                results[(name, seed)] = cached
                continue
            log(f"cma-es: {path} was computed with other settings, env or physics; optimising again")
        opt = Optimisation(name, friction, seed, fp)
        opt.start(x0, config)
        todo.append(opt)
    if results:
        log(f"cma-es: {len(results)} optimisation(s) read from the cache in {out / 'runs'}")
    if todo:
        popsize = todo[0].es.popsize
        per_generation = sum(popsize * len(o.friction) * config.episodes for o in todo)
        total = per_generation * config.generations
        own = backend is None
        backend = backend or make_backend()
        if not (isinstance(backend, LocalBackend) and backend.n_workers == 1):
            from fufgym.envs.vector import warm_up

            warm_up(env_id, config=load_config(env_config, action={"mode": "absolute"}))  # the workers load the numba cache
        log(f"cma-es: {len(todo)} optimisation(s) x {config.generations} generations x {popsize} candidates: {total} episodes on {backend.describe()}")
        bar = Progress(total, "cma-es", "episode", enabled=progress)
        start = time.perf_counter()
        try:
            for g in range(1, config.generations + 1):
                jobs, owners = [], []
                asked = []
                for o in todo:
                    candidates = o.ask()
                    asked.append(candidates)
                    for c, x in enumerate(candidates):
                        for mu in o.friction:
                            for k in range(config.episodes):
                                jobs.append(Job(FixedGait(x, name=o.name), env_id, env_config, mu, config.episode_seed + k, max_episode_steps))
                                owners.append((o, c))
                episodes = backend.map(run_episode, jobs, progress=False, on_result=lambda k, r: bar.update(1))
                for o, candidates in zip(todo, asked):
                    rewards = [[] for _ in candidates]
                    for (owner, c), ep in zip(owners, episodes):
                        if owner is o:
                            rewards[c].append(ep["reward"])
                            o.episodes += 1
                            o.cpu_seconds += ep["cpu_seconds"]
                            o.physics_errors += bool(ep.get("physics_error"))
                    o.tell(candidates, [float(np.mean(r)) for r in rewards], g, time.perf_counter() - start)
                bar.set_postfix(", ".join(f"{o.name} s{o.seed} {o.best[0]:+.3f}" for o in todo[:3]) + (" ..." if len(todo) > 3 else ""))
        finally:
            bar.close()
            if own:
                backend.close()
        for o in todo:
            result = _result(o, config, env_id, env_config, max_episode_steps, physics, x0)
            (out / "runs" / f"{o.name}_seed{o.seed}.json").write_text(json.dumps(result, indent=2))
            results[(o.name, o.seed)] = result
    ordered = [results[(name, seed)] for name, _, seed in planned(config)]
    write_outputs(ordered, out)
    return ordered


def _result(o: Optimisation, config: CMAESConfig, env_id, env_config, max_episode_steps, physics, x0) -> dict:
    from fufgym.configuration import plain

    from agents.baselines import absolute_gait, gait_label

    reward, action = o.best
    gait = absolute_gait(action, env_config)
    return {
        "version": RESULT_VERSION,
        "name": o.name,
        "target": "robust" if o.name == "robust" else "oracle",
        "friction": list(o.friction),
        "seed": o.seed,
        "fingerprint": o.fingerprint,
        "physics": physics,
        "env_id": env_id,
        "max_episode_steps": max_episode_steps,
        "settings": plain(config),
        "env_config": env_config.to_dict(),
        "popsize": int(o.es.popsize),
        "generations": len(o.curve),
        "evaluations": int(o.es.countevals),
        "episodes": o.episodes,
        "physics_errors": o.physics_errors,
        "cpu_seconds": o.cpu_seconds,
        "start": [float(x) for x in x0],
        "best": {
            "reward": reward,
            "action": [float(x) for x in action],
            "label": gait_label(action, env_config),
            "amplitude_deg": [float(x) for x in gait["amplitude_deg"]],
            "phase_deg": [float(x) for x in gait["phase_deg"]],
            "frequency_hz": gait["frequency_hz"],
        },
        "final_sigma": float(o.es.sigma),
        "curve": o.curve,
    }


# ---- outputs ------------------------------------------------------------------------------------
CURVE_COLUMNS = ("name", "seed", "generation", "evaluations", "episodes", "best_reward", "generation_best", "generation_mean", "generation_median", "sigma", "seconds", "physics_errors")


def write_outputs(results: list[dict], out: Path) -> None:
    """curve.csv, summary.md and convergence.png of the given results."""
    with (out / "curve.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(CURVE_COLUMNS), extrasaction="ignore")
        writer.writeheader()
        for r in results:
            for row in r["curve"]:
                writer.writerow({"name": r["name"], "seed": r["seed"], **row})
    lines = [
        "| optimisation | seed | mu of the objective | best objective (mean episode reward) | generations | evaluations | episodes | gait |",
        "|---|---:|---|---:|---:|---:|---:|---|",
    ]
    for r in results:
        lines.append(f"| {r['name']} | {r['seed']} | {', '.join(f'{m:g}' for m in r['friction'])} | {r['best']['reward']:+.4f} | {r['generations']} | {r['evaluations']} | {r['episodes']} | {r['best']['label']} |")
    (out / "summary.md").write_text("# CMA-ES optimisations\n\n" + "\n".join(lines) + "\n")
    from agents.plots import plot_convergence

    plot_convergence(results, out / "convergence.png")
