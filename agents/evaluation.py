"""Evaluation across friction coefficients: deterministic rollouts per policy and mu, tables and plots.

    from agents.evaluation import evaluate, default_grid
    result = evaluate(["traveling-wave", "random"], friction=[0.1, 0.6, 1.0], episodes=1, out_dir="results/eval")

Every (policy, mu, episode) is one job, run in worker processes (one thread each; the trained
agent's model is loaded once per worker). Episode k at friction mu starts with
env.reset(seed=seed + k, options={"friction": mu}), so every policy meets the same episodes.

grid-search: every wave of the grid is rolled out at every mu; per mu the wave with the best mean
episode reward is the grid-search result (an oracle per mu over the grid: it is chosen on the
episodes it is reported on). Waves that another policy already rolls out (the nominal
traveling wave is in the default grids) are run once.

Outputs in out_dir: results.md, results.csv, results.json, thrust_vs_mu.png (speed_vs_mu.png on
the rail), grid.csv (every grid wave's result), and with `record`, recordings/<policy>_mu<mu>.rrd
(rerun, the first episode of the first policy at each recorded mu).
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from agents.baselines import BASELINES, AgentPolicy, OptimizedGait, RandomPolicy, TravelingWave, Wave, grid_waves, nominal_wave
from agents.config import DEFAULT_FRICTION, GRIDS, RAIL_ENV_IDS, Grid


def default_grid() -> Grid:
    return GRIDS["default"]


# ---- jobs (run in worker processes) -------------------------------------------------------------
@dataclass(frozen=True)
class Job:
    """One deterministic episode: a policy in an env config at one friction coefficient."""

    policy: object
    env_id: str
    env_config: object  # fufgym EnvConfig (before the policy's overrides)
    friction: float
    seed: int
    max_episode_steps: int | None = None
    rrd: str | None = None


_ENVS: dict = {}


def _env_for(env_id: str, config, max_episode_steps):
    """A cached env per (id, config, limit) in this process (building one costs a formed-shape solve)."""
    import gymnasium as gym

    import fufgym  # noqa: F401  (registration)

    key = (env_id, config, max_episode_steps)
    if key not in _ENVS:
        if len(_ENVS) >= 4:
            old = _ENVS.pop(next(iter(_ENVS)))
            old.close()
        kwargs = {"config": config}
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = max_episode_steps
        _ENVS[key] = gym.make(env_id, **kwargs)
    return _ENVS[key]


def run_episode(job: Job) -> dict:
    """Roll out one episode; its metrics (agents.episodes) plus wall seconds."""
    from fufgym.envs.config import load_config

    from agents.episodes import EpisodeAccumulator

    start, cpu = time.perf_counter(), time.process_time()
    config = load_config(job.env_config, **job.policy.env_overrides(job.env_config))
    env = _env_for(job.env_id, config, job.max_episode_steps)
    base = env.unwrapped
    policy = job.policy
    policy.reset(seed=job.seed, action_space=env.action_space)
    obs, info = env.reset(seed=job.seed, options={"friction": float(job.friction)} if base.ground else {})  # no ground (FinSwim-v0): mu means nothing
    acc = EpisodeAccumulator(rail=bool(base.rail))
    acc.reset(info)
    recorder = None
    if job.rrd:
        Path(job.rrd).parent.mkdir(parents=True, exist_ok=True)
        recorder = type(base).recorder_class()(config.recording, path=job.rrd)
        recorder.start_episode(base, base.last_measurements, info)
    try:
        while True:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs))
            acc.add(reward, info)
            if recorder is not None and "physics_error" not in info:
                recorder.log_step(base, base.last_measurements, info, reward)
            if terminated or truncated:
                break
    finally:
        if recorder is not None:
            recorder.close()
    out = acc.result()
    out["seconds"] = time.perf_counter() - start
    out["cpu_seconds"] = time.process_time() - cpu
    return out


def run_jobs(jobs: list[Job], n_workers: int = 1, progress: bool = True, desc: str = "evaluate", backend=None, on_result=None) -> list[dict]:
    """Results of the jobs, in order, on `backend` (agents.parallel; default: n_workers local
    processes, 1: this process). The numba kernels are compiled (or loaded) here first, so that
    local workers only load the cache.

    Progress goes to stderr (fufgym.progress: a bar on a terminal, else a line every 30 s).
    """
    from agents.parallel import LocalBackend

    backend = backend or LocalBackend(n_workers)
    if jobs and not (isinstance(backend, LocalBackend) and backend.n_workers == 1):
        from fufgym.envs.vector import warm_up

        warm_up(jobs[0].env_id, config=jobs[0].env_config)
    return backend.map(run_episode, jobs, desc=desc, unit="episode", progress=progress, on_result=on_result)


# ---- evaluation ---------------------------------------------------------------------------------
@dataclass
class EvaluationResult:
    rows: list[dict]
    grid_rows: list[dict]
    files: dict = field(default_factory=dict)
    rail: bool = False
    seconds: float = 0.0
    cpu_seconds: float = 0.0  # summed over the episodes (in whichever process ran them)


def make_policy(name: str, cma_es=None):
    """A baseline by name; the CMA-ES ones read the results folder `cma_es` (agents.cmaes)."""
    if name == "traveling-wave":
        return TravelingWave()
    if name == "random":
        return RandomPolicy()
    if name in ("cma-es-robust", "cma-es-oracle"):
        if cma_es is None:
            raise ValueError(f"{name} needs the CMA-ES results folder (--cma-es DIR, made by fufgym optimize)")
        return OptimizedGait(cma_es, name.split("-")[-1])
    raise ValueError(f"unknown policy {name!r}; known: {', '.join(BASELINES)}")


def check_grid(grid: Grid, env_config) -> None:
    """Raise ConfigError (naming the wave and the field) if a wave of the grid is not a nominal
    gait the env config accepts (e.g. a negative amplitude), before any episode runs."""
    from fufgym.envs.config import ConfigError, load_config

    for wave in grid_waves(grid):
        try:
            load_config(env_config, **TravelingWave(wave).env_overrides(env_config))
        except ConfigError as exc:
            raise ConfigError(f"grid-search wave {wave.label()}: {exc}") from None


def _wave_key(policy, env_config):
    """A key under which identical wave episodes are run once (None for other policies)."""
    if isinstance(policy, TravelingWave):
        return ("wave", policy.wave or nominal_wave(env_config))
    return None


def evaluate(
    policies,
    friction=DEFAULT_FRICTION,
    episodes: int = 1,
    env_id: str = "fufgym/FinCrawl-v0",
    env_config=None,
    seed: int = 0,
    grid: Grid | None = None,
    n_workers: int = 1,
    out_dir=None,
    record=None,
    max_episode_steps: int | None = None,
    progress: bool = True,
    cma_es=None,
    backend=None,
) -> EvaluationResult:
    """Evaluate policies across friction coefficients.

    Args:
        policies: names ("traveling-wave", "random", "grid-search") or policy objects
            (AgentPolicy, TravelingWave, ...), in table order.
        friction: coefficients mu; episodes: deterministic episodes per policy and mu.
        env_id, env_config: the env (an EnvConfig, mapping, YAML path or None) every policy runs in
            (with its own action-mode/gait overrides, see agents.baselines).
        seed: episode k uses seed + k.
        grid: grid-search's Grid (default default_grid()).
        n_workers: worker processes (1: in this process).
        out_dir: write results.md/.csv/.json, the plot and grid.csv there (None: write nothing).
        record: None (no recording), or a list of mu to record (empty: every mu): the first
            episode of the first policy, to out_dir/recordings/.
        cma_es: the CMA-ES results folder of "cma-es-robust" and "cma-es-oracle" (agents.cmaes).
        backend: where the episodes run (agents.parallel; default n_workers local processes).

    A policy with a `for_friction(mu)` method (OptimizedGait) is asked for its policy at each mu.
    """
    from fufgym.envs.config import load_config

    start = time.perf_counter()
    if not (isinstance(n_workers, int) and not isinstance(n_workers, bool) and n_workers >= 1):
        raise ValueError(f"n_workers must be an integer >= 1, got {n_workers!r}")
    env_config = load_config(env_config)
    rail = env_id in RAIL_ENV_IDS
    friction = [float(m) for m in friction]
    grid = grid or default_grid()
    if "grid-search" in policies:
        check_grid(grid, env_config)
    named = []
    for p in policies:
        named.append((p, make_policy(p, cma_es)) if isinstance(p, str) and p != "grid-search" else (p if isinstance(p, str) else p.name, p))
    out = Path(out_dir) if out_dir is not None else None
    record_mu = None if record is None else (friction if len(record) == 0 else [float(m) for m in record])

    jobs: list[Job] = []
    index: dict = {}  # (key, mu, episode) -> job index

    def add(policy, mu, k, rrd=None):
        key = _wave_key(policy, env_config)
        if key is not None and rrd is None and (key, mu, k) in index:
            return index[(key, mu, k)]
        jobs.append(Job(policy, env_id, env_config, mu, seed + k, max_episode_steps, rrd))
        if key is not None and rrd is None:
            index[(key, mu, k)] = len(jobs) - 1
        return len(jobs) - 1

    plan: dict = {}  # (name, mu) -> job indices
    grid_plan: dict = {}  # (wave, mu) -> job indices
    for p_i, (name, policy) in enumerate(named):
        for mu in friction:
            if policy == "grid-search":
                continue
            ids = []
            for k in range(episodes):
                rrd = None
                if p_i == 0 and k == 0 and out is not None and record_mu is not None and any(abs(mu - r) < 1e-12 for r in record_mu):
                    rrd = str(out / "recordings" / f"{_slug(name)}_mu{mu:g}.rrd")
                ids.append(add(policy.for_friction(mu) if hasattr(policy, "for_friction") else policy, mu, k, rrd))
            plan[(name, mu)] = ids
    if any(policy == "grid-search" for _, policy in named):
        for wave in grid_waves(grid):
            for mu in friction:
                grid_plan[(wave, mu)] = [add(TravelingWave(wave, name=f"grid {wave.label()}"), mu, k) for k in range(episodes)]

    results = run_jobs(jobs, n_workers, progress=progress, backend=backend)

    from agents.episodes import mean_metrics

    rows, grid_rows = [], []
    best: dict = {}
    for (wave, mu), ids in grid_plan.items():
        m = mean_metrics([results[i] for i in ids])
        grid_rows.append(_row(f"grid {wave.label()}", mu, m, wave.label(), rail) | wave.as_dict())
        if mu not in best or m["reward"] > best[mu][1]["reward"]:
            best[mu] = (wave, m)
    for name, policy in named:
        for mu in friction:
            if policy == "grid-search":
                wave, m = best[mu]
                rows.append(_row("grid-search", mu, m, wave.label(), rail))
            else:
                m = mean_metrics([results[i] for i in plan[(name, mu)]])
                at_mu = policy.for_friction(mu) if hasattr(policy, "for_friction") else policy
                rows.append(_row(name, mu, m, at_mu.describe(env_config), rail))
    result = EvaluationResult(rows, grid_rows, rail=rail, seconds=time.perf_counter() - start)
    result.cpu_seconds = sum(r["cpu_seconds"] for r in results)
    if out is not None:
        result.files = write_outputs(result, out, meta={
            "env_id": env_id,
            "friction": friction,
            "episodes": episodes,
            "seed": seed,
            "grid": grid.as_dict() if grid_plan else None,
            "env_config": env_config.to_dict(),
            "seconds": result.seconds,
            "episode_cpu_seconds": result.cpu_seconds,
        })
        result.files.update({f"recording mu={j.friction:g}": Path(j.rrd) for j in jobs if j.rrd})
    return result


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in name)


def _row(policy: str, mu: float, m: dict, gait: str, rail: bool) -> dict:
    row = {
        "policy": policy,
        "friction": mu,
        "episodes": m["episodes"],
        "thrust": m["thrust"],
        "thrust_std": m["thrust_std"],
        "thrust_ci95": m["thrust_ci95"],
    }
    if rail:
        row.update(speed=m["speed"], speed_std=m["speed_std"], speed_ci95=m["speed_ci95"])
    row.update(
        positive_work=m["positive_work"],
        mean_positive_power=m["mean_positive_power"],
        thrust_per_power=m["thrust_per_power"],
    )
    if rail:
        row["speed_per_power"] = m["speed_per_power"]
    row.update(reward=m["reward"], reward_std=m["reward_std"], reward_ci95=m["reward_ci95"])
    for term, value in m["reward_terms"].items():
        row[f"reward_{term}"] = value
    row.update(physics_errors=m["physics_errors"], gait=gait)
    return row


# ---- outputs ------------------------------------------------------------------------------------
COLUMN_HEADERS = {
    "policy": "policy",
    "friction": "mu",
    "episodes": "episodes",
    "thrust": "thrust [N]",
    "thrust_ci95": "+-95%",
    "speed": "speed [m/s]",
    "speed_ci95": "+-95%",
    "reward_ci95": "+-95%",
    "positive_work": "positive work [J]",
    "mean_positive_power": "power [W]",
    "thrust_per_power": "thrust/power [N/W]",
    "speed_per_power": "speed/power [m/s/W]",
    "reward": "reward",
    "physics_errors": "physics errors",
    "gait": "gait",
}


def table_columns(rows: list[dict], rail: bool) -> list[str]:
    """The columns of the printed and Markdown tables."""
    terms = [k for k in rows[0] if k.startswith("reward_") and k not in ("reward_std", "reward_ci95")] if rows else []
    head = ["policy", "friction", "episodes"]
    head += ["speed", "speed_ci95", "thrust", "positive_work", "speed_per_power"] if rail else ["thrust", "thrust_ci95", "positive_work", "thrust_per_power"]
    return head + ["reward", "reward_ci95"] + terms + ["physics_errors", "gait"]


def _cell(key: str, value) -> str:
    if isinstance(value, float):
        if not math.isfinite(value):
            return "n/a"
        if key == "friction":
            return f"{value:g}"
        if key.endswith("_ci95"):
            return f"{value:.4f}"
        return f"{value:+.4f}" if key.startswith("reward") or key in ("thrust", "speed") else f"{value:.4g}"
    return str(value)


def _header(key: str) -> str:
    if key in COLUMN_HEADERS:
        return COLUMN_HEADERS[key]
    if key.startswith("reward_"):
        return f"r.{key[7:]}"
    return key


def format_markdown(rows: list[dict], rail: bool) -> str:
    cols = table_columns(rows, rail)
    lines = ["| " + " | ".join(_header(c) for c in cols) + " |", "|" + "|".join("---" if c in ("policy", "gait") else "---:" for c in cols) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_cell(c, r.get(c, "")) for c in cols) + " |")
    return "\n".join(lines)


def format_text(rows: list[dict], rail: bool) -> str:
    cols = [c for c in table_columns(rows, rail) if c != "gait"]
    cells = [[_cell(c, r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(_header(c)), *(len(line[i]) for line in cells)) for i, c in enumerate(cols)]
    fmt = lambda vals: "  ".join(v.ljust(w) if c == "policy" else v.rjust(w) for c, v, w in zip(cols, vals, widths))  # noqa: E731
    return "\n".join([fmt([_header(c) for c in cols]), "  ".join("-" * w for w in widths)] + [fmt(c) for c in cells])


def _json_value(v):
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v


def write_outputs(result: EvaluationResult, out: Path, meta: dict) -> dict:
    """results.md, results.csv, results.json, the plot and grid.csv; returns {label: path}."""
    from agents.plots import plot_against_friction

    out.mkdir(parents=True, exist_ok=True)
    rows, rail = result.rows, result.rail
    files = {}
    md = out / "results.md"
    title = f"# Evaluation: {meta['env_id']}, {meta['episodes']} episode(s) per policy and mu\n\n"
    md.write_text(title + format_markdown(rows, rail) + "\n")
    files["markdown"] = md
    columns = list(dict.fromkeys(k for r in rows for k in r))
    for name, data in (("results.csv", rows), ("grid.csv", result.grid_rows)):
        if not data:
            continue
        cols = list(dict.fromkeys(k for r in data for k in r))
        with (out / name).open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            for r in data:
                w.writerow({k: ("" if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()})
        files["csv" if name == "results.csv" else "grid csv"] = out / name
    js = out / "results.json"
    js.write_text(json.dumps(_json_value({**meta, "columns": columns, "rows": rows, "grid_rows": result.grid_rows}), indent=2, allow_nan=False))
    files["json"] = js
    quantity, unit = ("speed", "m/s") if rail else ("thrust", "N")
    files["plot"] = plot_against_friction(rows, out / f"{quantity}_vs_mu.png", quantity, unit)
    return files
