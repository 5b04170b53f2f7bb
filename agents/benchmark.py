"""The gait-discovery benchmark: PPO over training seeds against CMA-ES and the fixed baselines,
with interquartile means and bootstrap confidence intervals per friction coefficient.

    fufgym benchmark --config configs/benchmarks/gait-discovery.yaml [--ray | --ray-address ADDR]

regenerates every table of docs/agents.md's benchmark from nothing but that file. Stages, each
cached in the benchmark folder OUT/NAME, so that a rerun does only what changed (a changed rig,
preset or budget recomputes what depends on it):

    cma-es/      agents.cmaes.optimize: the robust gait and one oracle gait per evaluated mu, for
                 each cma_es seed, in the training env (the agent config's env)
    ppo/seed_S/  agents.sweep: one PPO run per training seed, in the training env
    ppo-cma-es/seed_S/
                 when "ppo-cma-es" is evaluated: PPO residual around the robust CMA-ES gait
                 (config.ppo_cma_es), one run per training seed
    evaluation/episodes.jsonl
                 every (policy, run, mu, episode) of the evaluation env (the training env with
                 evaluation.env over it, e.g. the accurate preset), keyed by what the episode
                 depends on (the policy's parameters or model file, the env, mu, the seed, the
                 physics fingerprint); episodes already there are not run again
    results.md, results.json, results.csv, reward_vs_mu.png, learning_curves.png
                 the tables: per policy and mu the interquartile mean (IQM) of the episode reward
                 over runs x episodes with its 95 % stratified bootstrap interval
                 (agents.statistics), the targets (PPO above the robust CMA-ES gait, and at least
                 95 % of the per-mu oracle), and PPO's learning diagnostics per seed

Runs of a policy: PPO's are its training seeds, CMA-ES's its optimiser seeds; traveling-wave,
random and grid-search (the best wave of the grid per mu, chosen on the evaluation episodes) are
one run each. Every task is seeded and deterministic, so the tables do not depend on the backend.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import subprocess
import time
from pathlib import Path

import numpy as np

from agents.config import BenchmarkConfig, GRIDS, load_agent_config

# The targets of the learned gait (docs/agents.md): above the robust CMA-ES gait at every mu, and
# at least this share of the per-mu oracle's reward.
ORACLE_SHARE = 0.95


# ---- the environments -------------------------------------------------------------------------
def agent_config(config: BenchmarkConfig):
    """The PPO agent config of the benchmark (the agent file with agent_overrides over it)."""
    return load_agent_config(config.agent, config.agent_overrides or None)


def training_env(config: BenchmarkConfig):
    from agents.training import resolve_env_config

    return resolve_env_config(agent_config(config))


def evaluation_env(config: BenchmarkConfig):
    from fufgym.envs.config import load_config

    return load_config(training_env(config), **dict(config.evaluation.env))


def benchmark_dir(config: BenchmarkConfig) -> Path:
    return Path(config.out) / config.name


def cma_center(config: BenchmarkConfig, cma_results: list[dict]) -> dict:
    """The action overrides of PPO residual around the robust CMA-ES gait: {"action": {mode:
    residual, residual_center: the gait of the best robust result over the CMA-ES seeds, the
    residual scales of config.ppo_cma_es}, "label": the gait}."""
    from agents.baselines import absolute_gait

    robust = [r for r in cma_results if r["target"] == "robust"]
    if not robust:
        raise ValueError("ppo-cma-es needs the robust CMA-ES gait: the CMA-ES stage ran no robust optimisation")
    best = max(robust, key=lambda r: r["best"]["reward"])
    gait = absolute_gait(best["best"]["action"], training_env(config))
    scales = config.ppo_cma_es
    action = {
        "mode": "residual",
        "residual_center": {"amplitude_deg": [float(x) for x in gait["amplitude_deg"]], "phase_deg": [float(x) for x in gait["phase_deg"]], "frequency_hz": gait["frequency_hz"]},
        "residual_amplitude_deg": scales.residual_amplitude_deg,
        "residual_phase_deg": scales.residual_phase_deg,
        "residual_frequency_hz": scales.residual_frequency_hz,
    }
    return {"action": action, "label": f"{best['best']['label']}, seed {best['seed']}"}


# ---- the episode cache --------------------------------------------------------------------------
def _file_hash(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def policy_key(policy) -> list:
    """What a policy's episodes depend on, as JSON-able data."""
    from agents.baselines import AgentPolicy, FixedGait, RandomPolicy, TravelingWave

    if isinstance(policy, TravelingWave):
        return ["wave", None if policy.wave is None else policy.wave.as_dict()]
    if isinstance(policy, RandomPolicy):
        return ["random"]
    if isinstance(policy, FixedGait):
        return ["gait", list(policy.action)]
    if isinstance(policy, AgentPolicy):
        return ["ppo", _file_hash(policy.model_path), None if policy.vecnormalize_path is None else _file_hash(policy.vecnormalize_path)]
    raise TypeError(f"no cache key for {type(policy).__name__}")


def episode_key(job, physics: str) -> str:
    data = {"policy": policy_key(job.policy), "env_id": job.env_id, "env": job.env_config.to_dict(), "friction": job.friction, "seed": job.seed, "max_episode_steps": job.max_episode_steps, "physics": physics}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:20]


class EpisodeCache:
    """Episode results in a JSON-lines file, one {key, result} per line, appended as they finish."""

    def __init__(self, path: Path):
        self.path = path
        self.results: dict = {}
        if path.exists():
            for line in path.read_text().splitlines():
                if line.strip():
                    item = json.loads(line)
                    self.results[item["key"]] = item["result"]

    def put(self, key: str, result: dict) -> None:
        self.results[key] = result
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as fh:
            fh.write(json.dumps({"key": key, "result": _jsonable(result)}) + "\n")


def _jsonable(v):
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.generic):
        return _jsonable(v.item())
    return v


# ---- the stages ---------------------------------------------------------------------------------
def run_benchmark(config: BenchmarkConfig, backend=None, log=None) -> dict:
    """Every stage; returns the tables' data (also written to the benchmark folder)."""
    from dataclasses import replace

    from agents.cmaes import optimize
    from agents.parallel import log as default_log, make_backend
    from agents.sweep import sweep

    log = log or default_log
    start = time.perf_counter()
    out = benchmark_dir(config)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(_config_yaml(config))
    agent = agent_config(config)
    train_env = training_env(config)
    own = backend is None
    backend = backend or make_backend()
    try:
        log(f"benchmark {config.name}: in {out} on {backend.describe()}")
        cma_results = []
        policies = set(config.evaluation.policies)
        if {"cma-es-robust", "cma-es-oracle", "ppo-cma-es"} & policies:
            wanted = {"robust": bool({"cma-es-robust", "ppo-cma-es"} & policies), "oracle": "cma-es-oracle" in policies}
            targets = tuple(t for t in ("robust", "oracle") if wanted[t])
            cma = replace(config.cma_es, targets=targets, friction=config.evaluation.friction)
            log(f"benchmark: CMA-ES ({', '.join(targets)}; seeds {', '.join(map(str, cma.seeds))}; {cma.generations} generations)")
            cma_results = optimize(cma, env_id=agent.env_id, env_config=train_env, max_episode_steps=agent.max_episode_steps, out_dir=out / "cma-es", backend=backend)
        runs = []
        if "ppo" in config.evaluation.policies:
            log(f"benchmark: PPO, {len(config.seeds)} training seed(s) of {agent.total_timesteps} steps")
            runs = sweep(agent, config.seeds, out / "ppo", backend=backend)
        if "ppo-cma-es" in config.evaluation.policies:
            center = cma_center(config, cma_results)
            steps = config.ppo_cma_es.total_timesteps or agent.total_timesteps
            log(f"benchmark: PPO residual around the robust CMA-ES gait ({center['label']}), {len(config.seeds)} training seed(s) of {steps} steps")
            residual = load_agent_config(agent, {"env": {"action": center["action"]}, "total_timesteps": steps})
            for run in sweep(residual, config.seeds, out / "ppo-cma-es", backend=backend):
                runs.append(dict(run, policy="ppo-cma-es", env={"action": center["action"]}))
        log("benchmark: evaluation")
        episodes = evaluate_all(config, cma_results, runs, backend, out)
    finally:
        if own:
            backend.close()
    tables = make_tables(config, episodes, runs, cma_results)
    tables["seconds"] = time.perf_counter() - start
    write_report(config, tables, out)
    return tables


def evaluate_all(config: BenchmarkConfig, cma_results: list[dict], runs: list[dict], backend, out: Path) -> dict:
    """{(policy, run label, mu): [episode results]} for every policy of the evaluation, and for
    grid-search every wave ({("grid wave", label, mu): [...]})."""
    from agents.baselines import AgentPolicy, FixedGait, RandomPolicy, TravelingWave, grid_waves
    from agents.evaluation import Job, run_jobs
    from agents.training import run_model_paths
    from fufgym.calibration.evaluate import physics_hash

    ev = config.evaluation
    env = evaluation_env(config)
    agent = agent_config(config)
    env_id, max_steps = agent.env_id, agent.max_episode_steps
    # (policy, run label, mu) -> the policy object of that run at that mu
    plan: list[tuple[str, str, float, object]] = []
    for name in ev.policies:
        for mu in ev.friction:
            if name == "traveling-wave":
                plan.append((name, "-", mu, TravelingWave()))
            elif name == "random":
                plan.append((name, "-", mu, RandomPolicy()))
            elif name == "grid-search":
                plan += [("grid wave", w.label(), mu, TravelingWave(w, name=f"grid {w.label()}")) for w in grid_waves(GRIDS[ev.grid])]
            elif name in ("cma-es-robust", "cma-es-oracle"):
                target = name.split("-")[-1]
                for r in cma_results:
                    if r["target"] == target and (target == "robust" or abs(r["friction"][0] - mu) < 1e-9):
                        plan.append((name, f"seed {r['seed']}", mu, FixedGait(r["best"]["action"], name=name)))
            elif name in ("ppo", "ppo-cma-es"):
                for run in runs:
                    if run.get("policy", "ppo") == name:
                        model, norm = run_model_paths(run["run_dir"], ev.model)
                        plan.append((name, f"seed {run['seed']}", mu, AgentPolicy(model, norm, name=name, env=run.get("env"))))
    physics = physics_hash()
    cache = EpisodeCache(out / "evaluation" / "episodes.jsonl")
    from fufgym.envs.config import load_config

    jobs, keys, owners, queued = [], [], [], set()
    for name, label, mu, policy in plan:
        policy_env = load_config(env, **policy.env_overrides(env))  # the env its episodes run in
        for k in range(ev.episodes):
            key = episode_key(Job(policy, env_id, policy_env, mu, ev.seed + k, max_steps), physics)
            owners.append((name, label, mu))
            keys.append(key)
            if key not in cache.results and key not in queued:
                queued.add(key)
                jobs.append((key, Job(policy, env_id, env, mu, ev.seed + k, max_steps)))
    cached = sum(1 for key in set(keys) if key in cache.results)
    from agents.parallel import log

    log(f"benchmark: {len(keys)} evaluation episodes, {len(set(keys))} distinct (identical gaits run once): {cached} read from {cache.path}, {len(jobs)} to run")
    if jobs:
        run_jobs([j for _, j in jobs], progress=True, desc="benchmark evaluation", backend=backend, on_result=lambda i, r: cache.put(jobs[i][0], r))
    episodes: dict = {}
    for owner, key in zip(owners, keys):
        episodes.setdefault(owner, []).append(cache.results[key])
    return episodes


# ---- the tables ---------------------------------------------------------------------------------
def make_tables(config: BenchmarkConfig, episodes: dict, runs: list[dict], cma_results: list[dict]) -> dict:
    """Per policy and mu: the IQM of the episode reward with its bootstrap interval, the mean
    thrust and positive work; grid-search's best wave per mu; the targets; PPO's diagnostics."""
    from agents.statistics import paired_difference, summarize

    ev, st = config.evaluation, config.statistics
    rows = []
    for name in ev.policies:
        for mu in ev.friction:
            if name == "grid-search":
                waves = {label: eps for (n, label, m), eps in episodes.items() if n == "grid wave" and m == mu}
                label = max(waves, key=lambda w: np.mean([e["reward"] for e in waves[w]]))
                by_run = {label: waves[label]}
            else:
                by_run = {label: eps for (n, label, m), eps in episodes.items() if n == name and m == mu}
            if not by_run:
                continue
            scores = [[e["reward"] for e in eps] for eps in by_run.values()]
            stats = summarize(scores, confidence=st.confidence, resamples=st.resamples, seed=st.seed)
            flat = [e for eps in by_run.values() for e in eps]
            rows.append({
                "policy": name,
                "friction": mu,
                "runs": stats["runs"],
                "episodes": stats["episodes"],
                "reward_iqm": stats["iqm"],
                "reward_ci_low": stats["ci_low"],
                "reward_ci_high": stats["ci_high"],
                "reward_mean": stats["mean"],
                "thrust_mean": float(np.mean([e["thrust"] for e in flat])),
                "positive_work_mean": float(np.mean([e["positive_work"] for e in flat])),
                "physics_errors": sum(1 for e in flat if e.get("physics_error")),
                "gait": next(iter(by_run)) if name == "grid-search" else "",
                "run_means": {label: float(np.mean(s)) for label, s in zip(by_run, scores)},
            })
    goals = targets(rows, ev.friction)
    for t in goals:  # the learned policy against the robust gait on the same episodes
        mine = [[e["reward"] for e in eps] for (n, _, m), eps in episodes.items() if n == t["policy"] and m == t["friction"]]
        robust = [[e["reward"] for e in eps] for (n, _, m), eps in episodes.items() if n == "cma-es-robust" and m == t["friction"]]
        if robust and mine:
            paired = paired_difference(mine, np.mean(robust, axis=0), confidence=st.confidence, resamples=st.resamples, seed=st.seed)
            t.update(paired_mean=paired["mean"], paired_low=paired["ci_low"], paired_high=paired["ci_high"], paired_better=paired["better"], above_robust_paired=paired["ci_low"] > 0.0)
    return {"rows": rows, "targets": goals, "learning": learning_rows(runs), "cma_es": [_cma_row(r) for r in cma_results]}


LEARNED_POLICIES = ("ppo", "ppo-cma-es")


def targets(rows: list[dict], friction) -> list[dict]:
    """Per learned policy (PPO, PPO around the CMA-ES gait) and mu: its IQM against the robust
    CMA-ES gait's and the oracle's, and whether the targets are met (above robust; at least
    oracle - (1 - ORACLE_SHARE) |oracle|, which is 95 % of the oracle's reward when that is
    positive)."""
    at = {(r["policy"], r["friction"]): r for r in rows}
    out = []
    for name, mu in ((n, m) for n in LEARNED_POLICIES for m in friction):
        ppo, robust, oracle = at.get((name, mu)), at.get(("cma-es-robust", mu)), at.get(("cma-es-oracle", mu))
        if ppo is None or (robust is None and oracle is None):
            continue
        row = {"policy": name, "friction": mu, "ppo": ppo["reward_iqm"]}
        if robust is not None:
            row.update(robust=robust["reward_iqm"], above_robust=ppo["reward_iqm"] > robust["reward_iqm"], above_robust_ci=ppo["reward_ci_low"] > robust["reward_ci_high"])
        if oracle is not None:
            o = oracle["reward_iqm"]
            row.update(oracle=o, share_of_oracle=ppo["reward_iqm"] / o if o > 0 else float("nan"), oracle_target=ppo["reward_iqm"] >= o - (1 - ORACLE_SHARE) * abs(o))
        row["met"] = row.get("above_robust", True) and row.get("oracle_target", True)
        out.append(row)
    return out


def learning_rows(runs: list[dict]) -> list[dict]:
    """Per PPO run: steps, best held-out reward, and the last logged entropy, value loss,
    approximate KL and explained variance (RUN/sb3/progress.csv)."""
    out = []
    for run in runs:
        s = run["summary"]
        row = {"policy": run.get("policy", "ppo"), "seed": run["seed"], "run_dir": run["run_dir"], "timesteps": s["timesteps"], "best_mean_reward": s.get("best_mean_reward"), "best_timesteps": s.get("best_timesteps"), "steps_per_second": s.get("steps_per_second")}
        progress = Path(run["run_dir"]) / "sb3" / "progress.csv"
        last = _last_row(progress)
        for key, column in (("entropy", "train/entropy_loss"), ("value_loss", "train/value_loss"), ("approx_kl", "train/approx_kl"), ("explained_variance", "train/explained_variance"), ("std", "train/std")):
            value = last.get(column, "")
            row[key] = float(value) if value not in ("", None) else float("nan")
        if math.isfinite(row["entropy"]):
            row["entropy"] = -row["entropy"]  # SB3 logs the entropy loss, minus the entropy
        out.append(row)
    return out


def _last_row(path: Path) -> dict:
    if not path.exists():
        return {}
    with path.open() as fh:
        rows = [r for r in csv.DictReader(fh) if r.get("train/value_loss")]
    return rows[-1] if rows else {}


def _cma_row(r: dict) -> dict:
    return {"name": r["name"], "seed": r["seed"], "friction": r["friction"], "best_reward": r["best"]["reward"], "generations": r["generations"], "evaluations": r["evaluations"], "episodes": r["episodes"], "gait": r["best"]["label"]}


# ---- the report ---------------------------------------------------------------------------------
def _config_yaml(config: BenchmarkConfig) -> str:
    import yaml

    from fufgym.configuration import plain

    return "# The resolved benchmark configuration (agents.config.BenchmarkConfig).\n" + yaml.safe_dump(plain(config), sort_keys=False)


def machine() -> dict:
    """The CPU model, its count, the load average and the commit the tables were made at."""
    from fufgym.machine import cpu_model

    cpu = cpu_model()
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).resolve().parent, check=False).stdout.strip() or "unknown"
    except OSError:
        commit = "unknown"
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {"cpu": cpu, "cpus": os.cpu_count(), "load_average": [round(x, 2) for x in load], "commit": commit}


def _f(x, fmt="+.3f") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def format_report(config: BenchmarkConfig, tables: dict) -> str:
    ev = config.evaluation
    agent = agent_config(config)
    m = tables.get("machine") or machine()
    pct = f"{100 * config.statistics.confidence:g} %"
    r = config.ppo_cma_es
    ppo_cma = (f", and as ppo-cma-es residual around the robust CMA-ES gait (+-{r.residual_amplitude_deg:g} deg amplitude, +-{r.residual_phase_deg:g} deg phase, "
               f"+-{r.residual_frequency_hz:g} Hz; {r.total_timesteps or agent.total_timesteps} steps)") if "ppo-cma-es" in ev.policies else ""
    lines = [
        f"# Benchmark {config.name}",
        "",
        f"Training env: {agent.env_id}, {training_env(config).fidelity.name} fidelity; evaluation env: {evaluation_env(config).fidelity.name} fidelity, "
        f"{ev.episodes} episode(s) per run and mu (seeds {ev.seed}..{ev.seed + ev.episodes - 1}). PPO: {len(config.seeds)} seed(s) x {agent.total_timesteps} steps "
        f"({config.agent or 'AgentConfig defaults'}){ppo_cma}; CMA-ES: {len(config.cma_es.seeds)} seed(s) x {config.cma_es.generations} generations. "
        f"Reward: interquartile mean over runs x episodes [{pct} stratified bootstrap interval].",
        "",
        f"Machine: {m['cpu']} ({m['cpus']} CPUs), load average {m['load_average'][0]:g} at the end; commit {m['commit']}; {tables.get('seconds', float('nan')):.0f} s.",
        "",
        "## Reward per friction coefficient",
        "",
    ]
    policies = list(dict.fromkeys(r["policy"] for r in tables["rows"]))
    at = {(r["policy"], r["friction"]): r for r in tables["rows"]}
    lines.append("| mu | " + " | ".join(policies) + " |")
    lines.append("|---:|" + "---:|" * len(policies))
    for mu in ev.friction:
        cells = []
        for p in policies:
            r = at.get((p, mu))
            cells.append("n/a" if r is None else f"{_f(r['reward_iqm'], '+.2f')} [{_f(r['reward_ci_low'], '+.2f')}, {_f(r['reward_ci_high'], '+.2f')}]")
        lines.append(f"| {mu:g} | " + " | ".join(cells) + " |")
    lines += ["", "## Every policy and mu", "", "| policy | mu | runs | episodes | reward IQM | 95 % interval | mean reward | mean thrust [N] | positive work [J] | physics errors | gait |", "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---|"]
    for r in tables["rows"]:
        lines.append(f"| {r['policy']} | {r['friction']:g} | {r['runs']} | {r['episodes']} | {_f(r['reward_iqm'])} | [{_f(r['reward_ci_low'])}, {_f(r['reward_ci_high'])}] | {_f(r['reward_mean'])} | {_f(r['thrust_mean'], '.4f')} | {_f(r['positive_work_mean'], '.3f')} | {r['physics_errors']} | {r['gait']} |")
    if tables["targets"]:
        lines += ["", "## Targets", "", f"PPO above the robust CMA-ES gait, and at least {100 * ORACLE_SHARE:g} % of the per-mu oracle (IQM against IQM); "
                  "the paired difference is the mean of the per-episode reward differences to the robust gait on the same episodes, with its bootstrap interval.", "",
                  "| policy | mu | reward | CMA-ES robust | above robust | intervals apart | paired difference [95 %] | pairs better | CMA-ES oracle | share of oracle | oracle target | met |", "|---|---:|---:|---:|---|---|---|---:|---:|---:|---|---|"]
        for t in tables["targets"]:
            yes = lambda b: "n/a" if b is None else ("yes" if b else "no")  # noqa: E731
            lines.append(f"| {t.get('policy', 'ppo')} | {t['friction']:g} | {_f(t['ppo'])} | {_f(t.get('robust'))} | {yes(t.get('above_robust'))} | {yes(t.get('above_robust_ci'))} | {_paired(t)} | {_f(t.get('paired_better'), '.0%')} | {_f(t.get('oracle'))} | {_f(t.get('share_of_oracle'), '.1%')} | {yes(t.get('oracle_target'))} | {yes(t['met'])} |")
    if tables["cma_es"]:
        lines += ["", "## CMA-ES optimisations (objective on the optimisation episodes, training env)", "", "| optimisation | seed | best objective | generations | evaluations | episodes | gait |", "|---|---:|---:|---:|---:|---:|---|"]
        for c in tables["cma_es"]:
            lines.append(f"| {c['name']} | {c['seed']} | {_f(c['best_reward'])} | {c['generations']} | {c['evaluations']} | {c['episodes']} | {c['gait']} |")
    if tables["learning"]:
        lines += ["", "## PPO runs (training env; last logged update)", "", "| policy | seed | steps | best held-out reward | at step | steps/s | entropy | policy std | value loss | approx. KL | explained variance |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in tables["learning"]:
            lines.append(f"| {r.get('policy', 'ppo')} | {r['seed']} | {r['timesteps']} | {_f(r['best_mean_reward'])} | {r['best_timesteps']} | {_f(r['steps_per_second'], '.1f')} | {_f(r['entropy'], '.3f')} | {_f(r['std'], '.3f')} | {_f(r['value_loss'], '.3g')} | {_f(r['approx_kl'], '.3g')} | {_f(r['explained_variance'], '.3f')} |")
    return "\n".join(lines) + "\n"


def _paired(t: dict) -> str:
    if t.get("paired_mean") is None:
        return "n/a"
    return f"{_f(t['paired_mean'], '+.2f')} [{_f(t['paired_low'], '+.2f')}, {_f(t['paired_high'], '+.2f')}]"


def write_report(config: BenchmarkConfig, tables: dict, out: Path) -> dict:
    """results.md, results.json, results.csv, reward_vs_mu.png, learning_curves.png."""
    from agents.plots import plot_benchmark, plot_learning_curves

    tables["machine"] = machine()
    (out / "results.md").write_text(format_report(config, tables))
    (out / "results.json").write_text(json.dumps(_jsonable(tables), indent=2, allow_nan=False))
    columns = [k for k in tables["rows"][0] if k != "run_means"] if tables["rows"] else []
    with (out / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(tables["rows"])
    files = {"markdown": out / "results.md", "json": out / "results.json", "csv": out / "results.csv"}
    if tables["rows"]:
        files["plot"] = plot_benchmark(tables["rows"], out / "reward_vs_mu.png")
    if tables["learning"]:
        files["learning curves"] = plot_learning_curves([r["run_dir"] for r in tables["learning"]], out / "learning_curves.png")
    tables["files"] = {k: str(v) for k, v in files.items()}
    return files
