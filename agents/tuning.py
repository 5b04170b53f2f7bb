"""Hyperparameter tuning of PPO with Optuna, in the RL Zoo's manner: a TPE sampler over PPO's
keywords and the policy's exploration noise, each trial a training run whose held-out
evaluations are reported to Optuna, and a median pruner that stops trials falling behind.

    from agents.tuning import tune
    study = tune(load_agent_config("configs/agents/quickstart.yaml"), trials=20, out_dir="runs/tune")

Differences from rl_zoo3's optimisation: the trial's score is fufgym's held-out evaluation (the
deterministic mean reward over eval.friction, which training never sees), training keeps the
project's pipeline (VecNormalize, residual actions, zero_init_action_mean, SubprocVecEnv), and
the study lives in OUT/study.db (SQLite), so an interrupted tuning continues where it stopped and
several `fufgym tune` processes on one machine can share it.

Outputs in OUT: trial_<k>/ (each trial's run folder), trials.csv (one row per trial: its values,
state and score) and best.yaml (the best trial's overrides, usable as `--config` overrides).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from agents.config import AgentConfig, load_agent_config

# The search space: AgentConfig dotted keys -> ("log", low, high) | ("float", low, high) | ("choice", [values]).
SEARCH_SPACE: dict = {
    "ppo.learning_rate": ("log", 3e-5, 1e-3),
    "ppo.n_steps": ("choice", [64, 128, 256]),
    "ppo.batch_size": ("choice", [32, 64, 128]),
    "ppo.n_epochs": ("choice", [5, 10, 20]),
    "ppo.gamma": ("choice", [0.9, 0.95, 0.98, 0.99]),
    "ppo.gae_lambda": ("choice", [0.8, 0.9, 0.95]),
    "ppo.clip_range": ("choice", [0.1, 0.2, 0.3]),
    "ppo.ent_coef": ("log", 1e-8, 1e-2),
    "ppo.policy_kwargs.log_std_init": ("float", -2.5, -0.5),
}


def sample(trial, space: dict) -> dict:
    """The trial's overrides: one value per key of the search space."""
    out = {}
    for key, (kind, *bounds) in space.items():
        if kind == "log":
            out[key] = trial.suggest_float(key, bounds[0], bounds[1], log=True)
        elif kind == "float":
            out[key] = trial.suggest_float(key, bounds[0], bounds[1])
        elif kind == "choice":
            out[key] = trial.suggest_categorical(key, bounds[0])
        else:
            raise ValueError(f"unknown kind {kind!r} of search-space key {key}")
    return out


def tune(config: AgentConfig, trials: int, out_dir, space: dict | None = None, seed: int = 0, pruner: str = "median", startup_trials: int = 3, study_name: str = "ppo"):
    """Run `trials` more trials of the study in OUT/study.db; returns the optuna Study.

    Args:
        config: the base agent config; each trial overrides the keys of `space`.
        pruner: "median" (stop a trial whose held-out reward is below the median of the earlier
            trials at the same step, after `startup_trials` complete trials and the first
            evaluation after step 0) or "none".
        seed: the sampler's seed (the trials' training seed is config.seed).
    """
    import optuna

    from agents.parallel import log
    from agents.training import train

    space = space or SEARCH_SPACE
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    pruners = {"median": lambda: optuna.pruners.MedianPruner(n_startup_trials=startup_trials, n_warmup_steps=1), "none": optuna.pruners.NopPruner}
    study = optuna.create_study(
        study_name=study_name,
        storage=f"sqlite:///{out / 'study.db'}",
        load_if_exists=True,
        direction="maximize",
        sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup_trials),
        pruner=pruners[pruner](),
    )

    def objective(trial) -> float:
        overrides = sample(trial, space)
        n_envs = config.resolved_n_envs()
        if overrides.get("ppo.batch_size", config.ppo.batch_size) > overrides.get("ppo.n_steps", config.ppo.n_steps) * n_envs:
            raise optuna.TrialPruned("batch_size larger than the rollout buffer")
        trial_config = load_agent_config(config, overrides)
        log(f"tune: trial {trial.number}: " + ", ".join(f"{k.split('.')[-1]}={v:.3g}" if isinstance(v, float) else f"{k.split('.')[-1]}={v}" for k, v in overrides.items()))
        evaluations = []

        def report(timesteps: int, mean_reward: float) -> bool:
            evaluations.append(mean_reward)
            trial.report(mean_reward, step=len(evaluations) - 1)
            return not trial.should_prune()

        result = train(trial_config, run_dir=out / f"trial_{trial.number}", overwrite=True, on_evaluation=report)
        if result.stopped:
            log(f"tune: trial {trial.number} pruned at step {result.timesteps} (held-out reward {evaluations[-1]:+.4f})")
            raise optuna.TrialPruned()
        score = result.best_mean_reward if result.best_mean_reward is not None else -math.inf
        log(f"tune: trial {trial.number} best held-out reward {score:+.4f}")
        return score

    study.optimize(objective, n_trials=trials, catch=())
    write_outputs(study, out, config)
    return study


def write_outputs(study, out: Path, config: AgentConfig) -> None:
    """trials.csv and best.yaml of a study."""
    import yaml

    keys = sorted({k for t in study.trials for k in t.params})
    with (out / "trials.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["trial", "state", "score", "last_step", *keys])
        for t in study.trials:
            last = max(t.intermediate_values) if t.intermediate_values else ""
            writer.writerow([t.number, t.state.name, "" if t.value is None else repr(t.value), last, *[t.params.get(k, "") for k in keys]])
    complete = [t for t in study.trials if t.value is not None and t.state.name == "COMPLETE"]
    if complete:
        best = max(complete, key=lambda t: t.value)
        from agents.config import unflatten

        header = f"# Best trial {best.number} of the study in {out / 'study.db'}: best held-out reward {best.value:+.4f}.\n# Overrides over the base config; train with: fufgym train --config BASE --ppo.KEY VALUE ... or merge into BASE.\n"
        (out / "best.yaml").write_text(header + yaml.safe_dump(unflatten(dict(best.params)), sort_keys=True))
