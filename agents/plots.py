"""PNG plots: a run's training curve, and thrust (or speed) against mu per policy."""

from __future__ import annotations

import csv
import math
from pathlib import Path


def _matplotlib():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path) -> Path:
    """Lay the figure out, write it as a PNG to `path` and free it; returns the path."""
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _num(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def plot_training_curve(run_dir) -> Path:
    """RUN/training_curve.png: mean training-episode reward per rollout, and the held-out
    evaluation reward per friction coefficient (and their mean) against environment steps."""
    plt = _matplotlib()
    run = Path(run_dir)
    curve = _read_csv(run / "curve.csv")
    evals = _read_csv(run / "eval.csv")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    ax = axes[0]
    if curve:
        ax.plot([_num(r["timesteps"]) for r in curve], [_num(r["reward"]) for r in curve], "o-", ms=3, label="training episodes (stochastic)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode reward")
    ax.set_title("training")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1]
    groups: dict = {}
    for r in evals:
        groups.setdefault(r["friction"], []).append(r)
    for mu, rows in groups.items():
        style = dict(lw=2.5, color="k") if mu == "mean" else dict(lw=1, alpha=0.8)
        ax.plot([_num(r["timesteps"]) for r in rows], [_num(r["reward"]) for r in rows], "o-", ms=3, label=f"mu = {mu}" if mu != "mean" else "mean", **style)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode reward (deterministic)")
    ax.set_title("held-out friction coefficients")
    ax.grid(alpha=0.3)
    if groups:
        ax.legend(fontsize=8)
    return _save(plt, fig, run / "training_curve.png")


def plot_against_friction(rows: list[dict], path, quantity: str = "thrust", unit: str = "N") -> Path:
    """PNG of `quantity` (thrust [N], or speed [m/s] on the rail) and the reward against mu,
    one line per policy, with the 95 % confidence interval of the mean over episodes as error
    bars (none for single episodes)."""
    plt = _matplotlib()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    for name in policies:
        mine = sorted((r for r in rows if r["policy"] == name), key=lambda r: r["friction"])
        mu = [r["friction"] for r in mine]
        for ax, key in ((axes[0], quantity), (axes[1], "reward")):
            err = [r.get(f"{key}_ci95") for r in mine]
            err = [e if isinstance(e, float) and math.isfinite(e) else 0.0 for e in err]
            ax.errorbar(mu, [r[key] for r in mine], yerr=err, marker="o", ms=4, capsize=3, label=name)
    axes[0].set_ylabel(f"mean {quantity} [{unit}]")
    axes[1].set_ylabel("episode reward")
    for ax in axes:
        ax.set_xlabel("friction coefficient mu")
        ax.grid(alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.legend(fontsize=8)
    axes[0].set_title(f"{quantity} against friction")
    axes[1].set_title("reward against friction")
    return _save(plt, fig, path)


def plot_convergence(results: list[dict], path) -> Path:
    """PNG of CMA-ES convergence: the best objective so far (solid) and each generation's mean
    (thin) against the episodes spent, one colour per optimisation (agents.cmaes results)."""
    plt = _matplotlib()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for k, r in enumerate(results):
        color = f"C{k % 10}"
        episodes = [row["episodes"] for row in r["curve"]]
        ax.plot(episodes, [row["best_reward"] for row in r["curve"]], "-", color=color, lw=1.8, label=f"{r['name']} seed {r['seed']}")
        ax.plot(episodes, [row["generation_mean"] for row in r["curve"]], "-", color=color, lw=0.7, alpha=0.6)
    ax.set_xlabel("episodes")
    ax.set_ylabel("mean episode reward of the objective")
    ax.set_title("CMA-ES: best so far (thick), generation mean (thin)")
    ax.grid(alpha=0.3)
    if results:
        ax.legend(fontsize=7)
    return _save(plt, fig, path)


def plot_benchmark(rows: list[dict], path) -> Path:
    """PNG of the benchmark: the reward's interquartile mean against mu per policy, its bootstrap
    interval as a band (agents.benchmark rows)."""
    plt = _matplotlib()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for k, name in enumerate(dict.fromkeys(r["policy"] for r in rows)):
        mine = sorted((r for r in rows if r["policy"] == name), key=lambda r: r["friction"])
        mu = [r["friction"] for r in mine]
        color = f"C{k % 10}"
        ax.plot(mu, [r["reward_iqm"] for r in mine], "o-", ms=4, color=color, label=f"{name} ({mine[0]['runs']} run(s))")
        ax.fill_between(mu, [r["reward_ci_low"] for r in mine], [r["reward_ci_high"] for r in mine], color=color, alpha=0.18, lw=0)
    ax.set_xlabel("friction coefficient mu")
    ax.set_ylabel("episode reward (IQM, bootstrap interval)")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(plt, fig, path)


def plot_learning_curves(run_dirs, path) -> Path:
    """PNG of PPO runs side by side: the mean held-out reward (RUN/eval.csv), the policy's
    entropy and the value loss (RUN/sb3/progress.csv) against environment steps, one line per run."""
    plt = _matplotlib()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for k, run in enumerate(run_dirs):
        run = Path(run)
        color = f"C{k % 10}"
        evals = [r for r in _read_csv(run / "eval.csv") if r["friction"] == "mean"]
        axes[0].plot([_num(r["timesteps"]) for r in evals], [_num(r["reward"]) for r in evals], "o-", ms=3, color=color, label=f"{run.parent.name}/{run.name}")
        progress = [r for r in _read_csv(run / "sb3" / "progress.csv") if r.get("train/value_loss")]
        steps = [_num(r.get("time/total_timesteps")) for r in progress]
        axes[1].plot(steps, [-_num(r.get("train/entropy_loss")) for r in progress], "-", color=color)
        axes[2].plot(steps, [_num(r.get("train/value_loss")) for r in progress], "-", color=color)
    for ax, title in zip(axes, ("mean held-out reward (deterministic)", "policy entropy", "value loss")):
        ax.set_xlabel("environment steps")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[2].set_yscale("log")
    axes[0].legend(fontsize=7)
    return _save(plt, fig, path)
