"""PPO training of fufgym agents (stable-baselines3), one run folder per run.

    from agents.config import load_agent_config
    from agents.training import train
    result = train(load_agent_config("configs/agents/quickstart.yaml"))
    print(result.run_dir)

The training envs are n_envs SubprocVecEnv workers (fufgym.envs.vector: the numba cache is
warmed in this process first, each worker runs one thread), wrapped in VecNormalize. Before
training and every eval.eval_freq steps the policy is evaluated deterministically on the held-out
friction coefficients eval.friction (one env each, in worker processes, with the training
observation statistics); the policy with the best mean held-out reward is kept in RUN/best/.

A run folder holds:

    config.yaml            the resolved AgentConfig and, under env_resolved, the full EnvConfig
    model.zip              the final model (stable-baselines3 format)
    vecnormalize.pkl       its VecNormalize statistics (pickled, as VecNormalize.save writes)
    best/model.zip, best/vecnormalize.pkl   the best model on the held-out coefficients
    checkpoints/ppo_<N>_steps.zip, checkpoints/ppo_vecnormalize_<N>_steps.pkl
    curve.csv              one row per rollout: mean episode reward, thrust, work, ...
    eval.csv               one row per held-out evaluation and mu (and the mean over mu)
    training_curve.png     both curves
    summary.json           timing, steps, best evaluation
    sb3/progress.csv       stable-baselines3's own log (losses, entropy, KL, ...)

Checkpoints are written every checkpoint.save_freq steps and every checkpoint.save_seconds of
wall time (between rollouts), at the end and on Ctrl-C. `train(..., resume=True)` continues a run
from its last checkpoint (model, statistics and step count), appending to the curves; rows that
a killed run wrote after that checkpoint are dropped first, so a kill loses the work since the
last checkpoint and nothing else.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from agents.config import RAIL_ENV_IDS, AgentConfig, AgentConfigError, load_agent_config

RUN_MARKER = "config.yaml"
CHECKPOINT_RE = re.compile(r"^ppo_(\d+)_steps\.zip$")
CURVE_COLUMNS = ("timesteps", "wall_s", "episodes", "reward", "thrust", "speed", "positive_work", "physics_errors")
EVAL_COLUMNS = ("timesteps", "wall_s", "friction", "reward", "thrust", "speed", "positive_work", "physics_errors")
THREAD_VARS = ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_thread_per_process() -> None:
    """Set the thread variables (for this process and every child started later) to 1 unless set."""
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")


# ---- environment construction -------------------------------------------------------------------
def resolve_env_config(config: AgentConfig):
    """The EnvConfig of a run: env_config (YAML) with the env overrides over it."""
    from fufgym.envs.config import load_config

    return load_config(config.env_config, **dict(config.env))


def env_kwargs(config: AgentConfig, env_config) -> dict:
    kwargs = {"config": env_config}
    if config.max_episode_steps is not None:
        kwargs["max_episode_steps"] = config.max_episode_steps
    return kwargs


def fixed_friction(env_config, mu: float):
    """The env config with its friction range fixed to [mu, mu]."""
    from fufgym.envs.config import load_config

    return load_config(env_config, randomization={"friction": [float(mu), float(mu)]})


def make_train_env(config: AgentConfig, env_config, n_envs: int, seed: int):
    from stable_baselines3.common.monitor import Monitor

    from agents.episodes import EpisodeMetrics
    from fufgym.envs.vector import make_vec_env

    return make_vec_env(config.env_id, n_envs=n_envs, kind="sb3", seed=seed, warm=True, wrappers=(Monitor, EpisodeMetrics), **env_kwargs(config, env_config))


def make_eval_env(config: AgentConfig, env_config):
    """One SubprocVecEnv worker per held-out friction coefficient (its range fixed to [mu, mu])."""
    import multiprocessing as mp

    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from agents.episodes import EpisodeMetrics
    from fufgym.envs.vector import EnvFactory, one_thread_environment

    fns = [EnvFactory(config.env_id, (Monitor, EpisodeMetrics), **env_kwargs(config, fixed_friction(env_config, mu))) for mu in config.eval.friction]
    method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    with one_thread_environment():
        venv = SubprocVecEnv(fns, start_method=method)
    return venv


# ---- loading ------------------------------------------------------------------------------------
def read_run_config(run_dir) -> tuple[AgentConfig, dict]:
    """(AgentConfig, resolved env dict) stored in a run folder."""
    from agents.config import read_config_file

    path = Path(run_dir) / RUN_MARKER
    if not path.exists():
        raise AgentConfigError(f"{run_dir} is not a training run (no {RUN_MARKER})")
    data = read_config_file(path)
    env_resolved = data.pop("env_resolved", None)
    return load_agent_config(data), env_resolved


def run_env_config(run_dir):
    """The EnvConfig a run trained with (from its config.yaml)."""
    from fufgym.envs.config import load_config

    config, env_resolved = read_run_config(run_dir)
    return load_config(env_resolved) if env_resolved is not None else resolve_env_config(config)


def run_model_paths(run_dir, which: str = "best") -> tuple[Path, Path | None]:
    """(model.zip, vecnormalize.pkl or None) of a run: which = "best" (falls back to the final
    model if no evaluation ran), "final", or "last-checkpoint"."""
    run = Path(run_dir)
    if which == "best" and (run / "best" / "model.zip").exists():
        folder = run / "best"
        model, norm = folder / "model.zip", folder / "vecnormalize.pkl"
    elif which in ("best", "final") and (run / "model.zip").exists():
        model, norm = run / "model.zip", run / "vecnormalize.pkl"
    else:
        ckpt = latest_checkpoint(run)
        if ckpt is None:
            raise FileNotFoundError(f"{run_dir} holds no model (model.zip, best/model.zip or checkpoints/)")
        model, norm = ckpt
    return model, (norm if norm is not None and Path(norm).exists() else None)


def latest_checkpoint(run_dir) -> tuple[Path, Path] | None:
    """(model, vecnormalize) of the checkpoint with the most steps, or None."""
    folder = Path(run_dir) / "checkpoints"
    if not folder.is_dir():
        return None
    found = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := CHECKPOINT_RE.match(p.name)))
    if not found:
        return None
    steps, path = found[-1]
    return path, folder / f"ppo_vecnormalize_{steps}_steps.pkl"


# ---- run folders --------------------------------------------------------------------------------
def new_run_dir(config: AgentConfig) -> Path:
    """OUT/NAME, or OUT/NAME_2, OUT/NAME_3, ... if it exists."""
    base = Path(config.out) / config.name
    if not base.exists():
        return base
    k = 2
    while (Path(config.out) / f"{config.name}_{k}").exists():
        k += 1
    return Path(config.out) / f"{config.name}_{k}"


def prepare_run_dir(run_dir: Path, overwrite: bool) -> None:
    if run_dir.exists() and any(run_dir.iterdir()):
        if not overwrite:
            raise FileExistsError(f"{run_dir} is not empty; use --resume to continue the run there or --overwrite to replace it")
        if not (run_dir / RUN_MARKER).exists():
            raise FileExistsError(f"{run_dir} is not empty and holds no training run ({RUN_MARKER}); refusing to overwrite it")
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)


def write_run_config(run_dir: Path, config: AgentConfig, env_config) -> None:
    import yaml

    data = config.to_dict()
    data["env_resolved"] = env_config.to_dict()
    header = "# Resolved configuration of this run (agents.config.AgentConfig); env_resolved: the full EnvConfig.\n"
    (run_dir / RUN_MARKER).write_text(header + yaml.safe_dump(data, sort_keys=False))


def _append_csv(path: Path, columns, rows) -> None:
    new = not path.exists()
    with path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        if new:
            writer.writeheader()
        for row in rows:
            writer.writerow({k: _fmt(row.get(k, "")) for k in columns})


def _drop_rows_after(path: Path, timesteps: int) -> None:
    """Remove the rows of a curve CSV whose timesteps exceed `timesteps` (no file: nothing)."""
    if not path.exists():
        return
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        columns, rows = reader.fieldnames, list(reader)
    kept = [r for r in rows if int(r["timesteps"]) <= timesteps]
    if len(kept) < len(rows):
        with path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=columns)
            writer.writeheader()
            writer.writerows(kept)


def _fmt(v):
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return v


# ---- logging ------------------------------------------------------------------------------------
class TensorBoardUnavailable(RuntimeError):
    """ppo.tensorboard_log is set but the tensorboard package is not installed."""


def check_tensorboard(config: AgentConfig) -> None:
    """Raise TensorBoardUnavailable, saying how to install it, if the config asks for TensorBoard
    logs and torch's SummaryWriter cannot be imported."""
    if not config.ppo.tensorboard_log:
        return
    try:
        from torch.utils.tensorboard import SummaryWriter  # noqa: F401  (needs the tensorboard package)
    except ImportError:
        raise TensorBoardUnavailable(
            f"ppo.tensorboard_log = {config.ppo.tensorboard_log!r} needs TensorBoard, which is not installed: "
            'pip install -e ".[tensorboard]" (or drop the option)'
        ) from None


def tensorboard_dir(config: AgentConfig, run_dir: Path) -> Path | None:
    """Where a run's TensorBoard events go: ppo.tensorboard_log/<run folder name>, so that the
    runs of one log folder are told apart in TensorBoard (None without tensorboard_log)."""
    if not config.ppo.tensorboard_log:
        return None
    return Path(config.ppo.tensorboard_log) / Path(run_dir).name


def make_logger(config: AgentConfig, run_dir: Path):
    """stable-baselines3's logger of a run: CSV in RUN/sb3/ (losses, entropy, KL, ...), stdout
    with ppo.verbose, TensorBoard events in tensorboard_dir()."""
    from stable_baselines3.common.logger import Logger, make_output_format

    folder = run_dir / "sb3"
    folder.mkdir(parents=True, exist_ok=True)
    formats = [make_output_format("csv", str(folder))]
    if config.ppo.verbose:
        formats.append(make_output_format("stdout", str(folder)))
    tb = tensorboard_dir(config, run_dir)
    if tb is not None:
        tb.mkdir(parents=True, exist_ok=True)
        formats.append(make_output_format("tensorboard", str(tb)))
    return Logger(folder=str(folder), output_formats=formats)


# ---- callbacks ----------------------------------------------------------------------------------
def _callbacks(config: AgentConfig, run_dir: Path, eval_env, clock: dict, start_steps: int, on_evaluation=None):
    import numpy as np
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import sync_envs_normalization

    from agents.episodes import mean_metrics

    rail = config.env_id in RAIL_ENV_IDS

    class Training(BaseCallback):
        """Rollout curve, held-out evaluations with the best model, checkpoints, progress bar."""

        def __init__(self):
            super().__init__()
            self.episodes: list[dict] = []
            self.best = -math.inf
            self.best_steps = None
            self.next_eval = None
            self.next_ckpt = None
            self.last_ckpt = (None, 0.0)  # (steps, perf_counter time) of the last checkpoint
            self.bar = None
            self.last_eval: dict = {}
            self.stop = False  # set when on_evaluation asks to stop (a pruned tuning trial)

        def say(self, message: str) -> None:
            if self.bar is not None:
                self.bar.write(message)
            elif config.progress_bar:
                print(message, file=sys.stderr, flush=True)

        # -- helpers
        def wall(self) -> float:
            return clock["offset"] + time.perf_counter() - clock["start"]

        def evaluate(self) -> None:
            vec_norm = self.model.get_vec_normalize_env()
            if eval_env.__class__.__name__ == "VecNormalize" and vec_norm is not None:
                sync_envs_normalization(vec_norm, eval_env)
            # Every evaluation meets the same episodes (the start states are drawn from the seed),
            # so that the best model is chosen by the policy, not by its episodes' starts.
            eval_env.seed(config.eval.seed)
            results = rollout_vec(self.model, eval_env, config.eval.n_eval_episodes)
            t, wall = self.num_timesteps, self.wall()
            rows, rewards = [], []
            for mu, episodes in zip(config.eval.friction, results):
                m = mean_metrics(episodes)
                rewards.append(m["reward"])
                rows.append(dict(timesteps=t, wall_s=wall, friction=mu, reward=m["reward"], thrust=m["thrust"], speed=m.get("speed", ""), positive_work=m["positive_work"], physics_errors=m["physics_errors"]))
            mean = float(np.mean(rewards))
            rows.append(dict(timesteps=t, wall_s=wall, friction="mean", reward=mean, thrust=float(np.mean([r["thrust"] for r in rows])), speed=float(np.mean([r["speed"] for r in rows])) if rail else "", positive_work=float(np.mean([r["positive_work"] for r in rows])), physics_errors=sum(r["physics_errors"] for r in rows)))
            _append_csv(run_dir / "eval.csv", EVAL_COLUMNS, rows)
            self.logger.record("eval/mean_reward", mean)
            self.last_eval = {"timesteps": t, "mean_reward": mean, "per_friction": {str(r["friction"]): r["reward"] for r in rows[:-1]}}
            if mean > self.best:
                self.best, self.best_steps = mean, t
                best = run_dir / "best"
                best.mkdir(exist_ok=True)
                self.model.save(best / "model.zip")
                if vec_norm is not None:
                    vec_norm.save(str(best / "vecnormalize.pkl"))
                (best / "best.json").write_text(json.dumps(self.last_eval, indent=2))
            if self.bar is not None:
                self.bar.set_postfix(f"eval {mean:+.3f} (best {self.best:+.3f} @ {self.best_steps})")
            if on_evaluation is not None and on_evaluation(t, mean) is False:
                self.stop = True

        def checkpoint_due(self) -> bool:
            """A step or wall-time interval has passed since the last checkpoint (or the start)."""
            steps, when = self.last_ckpt
            if steps == self.num_timesteps:
                return False
            by_steps = self.next_ckpt is not None and self.num_timesteps >= self.next_ckpt
            interval = config.checkpoint.save_seconds
            return by_steps or bool(interval) and time.perf_counter() - when >= interval

        def checkpoint(self) -> None:
            save_checkpoint(self.model, run_dir, config.checkpoint.keep)
            self.last_ckpt = (self.num_timesteps, time.perf_counter())
            if self.next_ckpt is not None:
                while self.next_ckpt <= self.num_timesteps:
                    self.next_ckpt += config.checkpoint.save_freq

        # -- SB3 hooks
        def _on_training_start(self) -> None:
            from fufgym.progress import Progress

            if config.progress_bar:  # a bar on a terminal, else a line every 30 s (fufgym.progress)
                self.bar = Progress(config.total_timesteps, "train", "step", initial=self.num_timesteps)
            previous = _read_best(run_dir)
            if previous is not None:
                self.best, self.best_steps = previous["mean_reward"], previous["timesteps"]
            ef, cf = config.eval.eval_freq, config.checkpoint.save_freq
            self.next_eval = (self.num_timesteps // ef + 1) * ef if ef else None
            self.next_ckpt = (self.num_timesteps // cf + 1) * cf if cf else None
            self.last_ckpt = (self.num_timesteps, time.perf_counter())  # the start (or the checkpoint resumed from)
            if self.num_timesteps == 0 or start_steps == self.num_timesteps and not (run_dir / "eval.csv").exists():
                mus = ", ".join(f"{m:g}" for m in config.eval.friction)
                self.say(f"train: evaluating the initial policy on the held-out friction coefficients {mus} ({config.eval.n_eval_episodes} episode(s) each)")
                before = time.perf_counter()
                self.evaluate()
                self.say(f"train: initial held-out reward {self.last_eval['mean_reward']:+.4f} ({time.perf_counter() - before:.0f} s); training from step {self.num_timesteps}")
            clock["first_step"] = time.perf_counter()  # steps/s is measured from here: no compilation, start-up or first evaluation
            clock["first_steps"] = self.num_timesteps

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                if "episode_metrics" in info:
                    self.episodes.append(info["episode_metrics"])
            if self.bar is not None:
                self.bar.update(self.model.n_envs)
            return not self.stop

        def _on_rollout_end(self) -> None:
            if self.episodes:
                m = mean_metrics(self.episodes)
                row = dict(timesteps=self.num_timesteps, wall_s=self.wall(), episodes=len(self.episodes), reward=m["reward"], thrust=m["thrust"], speed=m.get("speed", ""), positive_work=m["positive_work"], physics_errors=m["physics_errors"])
                _append_csv(run_dir / "curve.csv", CURVE_COLUMNS, [row])
                self.logger.record("rollout/ep_thrust_mean", m["thrust"])
                self.logger.record("rollout/ep_positive_work_mean", m["positive_work"])
                self.episodes = []

        def _on_rollout_start(self) -> None:
            # Evaluate here, after the update that followed the previous rollout, so that the
            # policy evaluated (and checkpointed) at step N is the one trained on the first N steps.
            if self.checkpoint_due():
                self.checkpoint()
            if self.next_eval is not None and self.num_timesteps >= self.next_eval:
                self.evaluate()
                while self.next_eval <= self.num_timesteps:
                    self.next_eval += config.eval.eval_freq

        def _on_training_end(self) -> None:
            self.evaluate()  # the policy after the last update
            if self.bar is not None:
                self.bar.close()

    return Training()


def _read_best(run_dir: Path):
    path = run_dir / "best" / "best.json"
    if path.exists():
        return json.loads(path.read_text())
    return None


def save_checkpoint(model, run_dir: Path, keep: int = 0) -> Path:
    """checkpoints/ppo_<N>_steps.zip and ppo_vecnormalize_<N>_steps.pkl (SB3's CheckpointCallback
    names); keeps the `keep` latest (0: all).

    Each file is written under a temporary name and then renamed, the statistics before the
    model, so a process killed while writing never leaves a partial checkpoint that
    latest_checkpoint would pick (it looks for the model file).
    """
    folder = run_dir / "checkpoints"
    folder.mkdir(exist_ok=True)
    steps = model.num_timesteps
    path = folder / f"ppo_{steps}_steps.zip"
    norm = model.get_vec_normalize_env()
    if norm is not None:
        final = folder / f"ppo_vecnormalize_{steps}_steps.pkl"
        partial = folder / f"partial_{final.name}"
        norm.save(str(partial))
        os.replace(partial, final)
    partial = folder / f"partial_{path.name}"
    model.save(partial)
    os.replace(partial, path)
    if keep:
        found = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := CHECKPOINT_RE.match(p.name)))
        for s, p in found[:-keep]:
            p.unlink(missing_ok=True)
            (folder / f"ppo_vecnormalize_{s}_steps.pkl").unlink(missing_ok=True)
    return path


def rollout_vec(model, venv, n_episodes: int) -> list[list[dict]]:
    """Deterministic rollouts until every env of `venv` finished n_episodes; per env the list of
    its first n_episodes episode metrics (info["episode_metrics"] from agents.episodes.EpisodeMetrics)."""
    import numpy as np

    results: list[list[dict]] = [[] for _ in range(venv.num_envs)]
    obs = venv.reset()
    while any(len(r) < n_episodes for r in results):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = venv.step(np.asarray(action))
        for k, (done, info) in enumerate(zip(dones, infos)):
            if done and "episode_metrics" in info and len(results[k]) < n_episodes:
                results[k].append(info["episode_metrics"])
    return results


# ---- training -----------------------------------------------------------------------------------
@dataclass
class TrainResult:
    """Where a run is and how it went. seconds: wall time of the whole run (resumed parts
    summed); steps_per_second: the steps of this call over its time from the first training
    step (after compilation, the workers' start-up and the first evaluation), which
    warmup_seconds measures; stopped: on_evaluation asked to stop before total_timesteps."""

    run_dir: Path
    timesteps: int
    seconds: float
    best_mean_reward: float
    best_timesteps: int | None
    steps_per_second: float | None = None
    warmup_seconds: float | None = None
    stopped: bool = False


def zero_action_mean(model) -> None:
    """Zero the policy's last action layer: the mean action is then 0 for every observation."""
    import torch

    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()


def train(config: AgentConfig, run_dir: str | Path | None = None, resume: bool = False, overwrite: bool = False, on_evaluation=None) -> TrainResult:
    """Train (or, with resume=True, continue) a run; returns where it is and how it went.

    on_evaluation(timesteps, mean_held_out_reward) is called after every held-out evaluation;
    returning False stops training after the current step (a pruned tuning trial).

    Raises KeyboardInterrupt after saving a checkpoint when interrupted; TensorBoardUnavailable
    before any process starts when ppo.tensorboard_log is set and tensorboard is not installed.
    """
    one_thread_per_process()
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(config.torch_num_threads)
    check_tensorboard(config)
    if resume:
        if run_dir is None:
            raise AgentConfigError("resume needs the run folder")
        run_dir = Path(run_dir)
        stored, env_resolved = read_run_config(run_dir)
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"{run_dir} holds no checkpoint to resume from")
        from fufgym.envs.config import load_config

        env_config = load_config(env_resolved) if env_resolved is not None else resolve_env_config(stored)
    else:
        run_dir = Path(run_dir) if run_dir is not None else new_run_dir(config)
        prepare_run_dir(run_dir, overwrite)
        env_config = resolve_env_config(config)
    write_run_config(run_dir, config, env_config)
    summary_path = run_dir / "summary.json"
    previous = json.loads(summary_path.read_text()) if resume and summary_path.exists() else {}
    clock = {"start": time.perf_counter(), "offset": float(previous.get("seconds", 0.0))}

    n_envs = config.resolved_n_envs()
    seed = config.seed
    venv = eval_env = None
    model = None
    if config.progress_bar:
        print(f"train: starting {n_envs} env worker(s) and {len(config.eval.friction)} evaluation worker(s) ({env_config.fidelity.name} fidelity); {run_dir}", file=sys.stderr, flush=True)
    try:
        if resume:
            model_path, norm_path = ckpt
            steps_done = int(CHECKPOINT_RE.match(model_path.name).group(1))
            for name in ("curve.csv", "eval.csv"):  # rows a killed run wrote after its last checkpoint
                _drop_rows_after(run_dir / name, steps_done)
            venv = make_train_env(config, env_config, n_envs, seed + 7919 * steps_done)
            if config.vec_normalize.enabled and norm_path.exists():
                venv = VecNormalize.load(str(norm_path), venv)
                venv.training, venv.norm_reward = True, config.vec_normalize.norm_reward
            model = PPO.load(str(model_path), env=venv, device=config.device, **_resumable_overrides(config))
        else:
            venv = make_train_env(config, env_config, n_envs, seed)
            if config.vec_normalize.enabled:
                vn = config.vec_normalize
                venv = VecNormalize(venv, training=True, norm_obs=vn.norm_obs, norm_reward=vn.norm_reward, clip_obs=vn.clip_obs, clip_reward=vn.clip_reward, gamma=config.ppo.gamma if vn.gamma is None else vn.gamma, epsilon=vn.epsilon)
            model = PPO(env=venv, seed=seed, device=config.device, **config.ppo.to_sb3())
            if config.zero_init_action_mean:
                zero_action_mean(model)
        model.set_logger(make_logger(config, run_dir))
        eval_env = make_eval_env(config, env_config)
        if config.vec_normalize.enabled:
            eval_env = VecNormalize(eval_env, training=False, norm_obs=config.vec_normalize.norm_obs, norm_reward=False, clip_obs=config.vec_normalize.clip_obs, epsilon=config.vec_normalize.epsilon)
        start_steps = model.num_timesteps
        callback = _callbacks(config, run_dir, eval_env, clock, start_steps, on_evaluation)
        remaining = max(0, config.total_timesteps - model.num_timesteps)
        try:
            if remaining > 0:
                model.learn(remaining, callback=callback, reset_num_timesteps=not resume, progress_bar=False)
        except KeyboardInterrupt:
            save_checkpoint(model, run_dir, config.checkpoint.keep)
            _write_summary(run_dir, config, model, clock, callback, interrupted=True)
            raise
        model.save(run_dir / "model.zip")
        norm = model.get_vec_normalize_env()
        if norm is not None:
            norm.save(str(run_dir / "vecnormalize.pkl"))
        save_checkpoint(model, run_dir, config.checkpoint.keep)
        summary = _write_summary(run_dir, config, model, clock, callback, interrupted=False)
    finally:
        for env in (venv, eval_env):
            if env is not None:
                try:
                    env.close()
                except Exception:  # noqa: BLE001 - a worker that died must not hide the real error
                    pass
    from agents.plots import plot_training_curve

    plot_training_curve(run_dir)
    return TrainResult(run_dir, summary["timesteps"], summary["seconds"], summary["best_mean_reward"], summary["best_timesteps"], summary["steps_per_second"], summary["warmup_seconds"], callback.stop)


def _resumable_overrides(config: AgentConfig) -> dict:
    """PPO attributes a resumed run takes from the (possibly changed) config instead of the checkpoint."""
    from agents.config import sb3_schedule

    return {"learning_rate": sb3_schedule(config.ppo.learning_rate), "ent_coef": config.ppo.ent_coef, "n_epochs": config.ppo.n_epochs, "target_kl": config.ppo.target_kl}


def _write_summary(run_dir: Path, config: AgentConfig, model, clock: dict, callback, interrupted: bool) -> dict:
    now = time.perf_counter()
    seconds = clock["offset"] + now - clock["start"]
    first = clock.get("first_step")
    trained = model.num_timesteps - clock.get("first_steps", 0)
    summary = {
        "timesteps": int(model.num_timesteps),
        "seconds": seconds,
        # This call's steps over its time from the first training step (the warm-up excluded).
        "steps_per_second": trained / (now - first) if first is not None and now > first and trained > 0 else None,
        "warmup_seconds": first - clock["start"] if first is not None else None,
        "n_envs": model.n_envs,
        "best_mean_reward": callback.best if math.isfinite(callback.best) else None,
        "best_timesteps": callback.best_steps,
        "last_eval": callback.last_eval,
        "interrupted": interrupted,
    }
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
