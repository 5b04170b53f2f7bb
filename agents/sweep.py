"""Sweeps: one PPO run per (hyperparameter variant, training seed), each a task of a backend.

    from agents.sweep import sweep
    runs = sweep(load_agent_config("configs/agents/quickstart.yaml"), seeds=[0, 1, 2, 3, 4],
                 out_dir="runs/sweep", variants={"ppo.learning_rate": [1e-4, 3e-4]})

Each run is agents.training.train in a folder of its own, OUT/<variant>/seed_<S> (OUT/seed_<S>
without variants), with the config's seed replaced by S; training itself stays stable-baselines3
on SubprocVecEnv workers inside the task, so a task takes n_envs CPUs (the backend schedules it
so: agents.parallel). A run that finished with the same config is not trained again; one
that was interrupted resumes from its last checkpoint. Runs are seeded (PPO, the envs, the
held-out evaluation), so a sweep gives the same runs on any backend.

How many machines: a run occupies n_envs cores for its whole length, so a sweep of V variants x S
seeds needs V x S x n_envs cores to run at once; on 2-core machines with n_envs 2 that is one
machine per run (`fufgym sweep --ray-address ADDR` on a cluster of V x S such nodes).
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

from agents.config import AgentConfig, load_agent_config


@dataclass(frozen=True)
class RunTask:
    """One training run of a sweep: its resolved config (as a plain mapping) and its folder."""

    config: dict
    run_dir: str
    label: str


def variant_label(overrides: dict) -> str:
    """A folder name for a variant: 'ppo.learning_rate=0.0001,ppo.n_steps=256' -> 'learning_rate_0.0001-n_steps_256'."""
    if not overrides:
        return ""
    parts = [f"{key.split('.')[-1]}_{value}" for key, value in overrides.items()]
    return "-".join("".join(c if c.isalnum() or c in "._" else "_" for c in p) for p in parts)


def plan(config: AgentConfig, seeds, out_dir, variants: dict | None = None, progress_bar: bool | None = None) -> list[RunTask]:
    """The runs of a sweep, variants slowest and seeds fastest."""
    variants = variants or {}
    keys = list(variants)
    combos = [dict(zip(keys, values)) for values in itertools.product(*(variants[k] for k in keys))] if keys else [{}]
    tasks = []
    for overrides in combos:
        label = variant_label(overrides)
        for seed in seeds:
            extra = dict(overrides, seed=int(seed))
            if progress_bar is not None:
                extra["progress_bar"] = progress_bar
            cfg = load_agent_config(config, extra)
            run_dir = Path(out_dir) / label / f"seed_{seed}" if label else Path(out_dir) / f"seed_{seed}"
            tasks.append(RunTask(cfg.to_dict(), str(run_dir), f"{label + ' ' if label else ''}seed {seed}"))
    return tasks


def run_state(run_dir, config: AgentConfig) -> str:
    """What a sweep does with a run folder: "done" (it finished with this config), "resume" (it
    holds a checkpoint of this config, which may differ in total_timesteps and progress_bar only)
    or "fresh" (nothing there, or another config: trained from scratch)."""
    from agents.training import RUN_MARKER, latest_checkpoint, read_run_config

    run = Path(run_dir)
    if not (run / RUN_MARKER).exists():
        return "fresh"
    stored, _ = read_run_config(run)
    if load_agent_config(stored, {"progress_bar": config.progress_bar, "total_timesteps": config.total_timesteps}) != config:
        return "fresh"
    summary = run / "summary.json"
    if summary.exists() and (run / "model.zip").exists():
        data = json.loads(summary.read_text())
        if not data.get("interrupted") and data["timesteps"] >= config.total_timesteps:
            return "done"
    return "resume" if latest_checkpoint(run) is not None else "fresh"


def train_task(task: RunTask) -> dict:
    """Train one run of a sweep (in a worker): skipped if done, resumed from its checkpoint, or
    trained from scratch (run_state). Returns {run_dir, label, seed, state, summary}."""
    from agents.training import train

    config = load_agent_config(task.config)
    run = Path(task.run_dir)
    state = run_state(run, config)
    if state != "done":
        train(config, run_dir=run, resume=state == "resume", overwrite=state == "fresh")
    summary = json.loads((run / "summary.json").read_text())
    return {"run_dir": str(run), "label": task.label, "seed": config.seed, "state": state, "summary": summary}


def _steps_status(tasks: list[RunTask]):
    """A status callable: the training steps the runs' curves have reached, summed."""
    import csv

    total = sum(int(t.config["total_timesteps"]) for t in tasks)

    def status() -> str:
        done = 0
        for t in tasks:
            curve = Path(t.run_dir) / "curve.csv"
            if curve.exists():
                with curve.open() as fh:
                    rows = list(csv.DictReader(fh))
                done += int(rows[-1]["timesteps"]) if rows else 0
        return f"{done}/{total} training steps"

    return status


def sweep(config: AgentConfig, seeds, out_dir, variants: dict | None = None, backend=None, progress: bool = True) -> list[dict]:
    """Train every run of the sweep (see plan) on `backend` (default: local processes); returns
    train_task's result per run, in plan order."""
    from agents.parallel import LocalBackend, make_backend

    own = backend is None
    backend = backend or make_backend()
    n_envs = config.resolved_n_envs()
    # Runs one after the other in this process keep their own progress bar; concurrent ones are
    # shown by the sweep's line (their bars would interleave).
    serial = isinstance(backend, LocalBackend) and backend.n_workers // n_envs <= 1
    tasks = plan(config, seeds, out_dir, variants, progress_bar=None if serial else False)
    try:
        if serial:
            from agents.parallel import log

            results = []
            for k, task in enumerate(tasks):
                log(f"sweep: run {k + 1}/{len(tasks)}: {task.label} in {task.run_dir}")
                results.append(train_task(task))
            return results
        return backend.map(train_task, tasks, desc="sweep", unit="run", progress=progress, cpus_per_task=n_envs, status=_steps_status(tasks))
    finally:
        if own:
            backend.close()


def seed_table(results: list[dict]) -> str:
    """Markdown: one row per run (label, seed, steps, best held-out reward and its step, steps/s)."""
    lines = ["| run | seed | steps | best held-out reward | at step | steps/s |", "|---|---:|---:|---:|---:|---:|"]
    for r in results:
        s = r["summary"]
        best = "n/a" if s.get("best_mean_reward") is None else f"{s['best_mean_reward']:+.4f}"
        rate = "n/a" if s.get("steps_per_second") is None else f"{s['steps_per_second']:.1f}"
        lines.append(f"| {r['run_dir']} | {r['seed']} | {s['timesteps']} | {best} | {s.get('best_timesteps')} | {rate} |")
    return "\n".join(lines)
