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
    fig.tight_layout()
    path = run / "training_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
