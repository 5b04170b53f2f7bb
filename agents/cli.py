"""The `fufgym` console script: fufgym.cli's subcommands plus the learning ones.

fufgym's own subcommands (validate, experiment, simulate, bench, ...) are imported from
fufgym.cli.SUBCOMMANDS, not copied; `python -m fufgym.cli` keeps working without the agents
layer. This module only adds the learning subcommands on top (the layers: agents imports
fufgym, never the reverse).

    fufgym train --config configs/agents/quickstart.yaml [--ppo.learning_rate 1e-4 ...] [--env.KEY VALUE ...]
    fufgym train --resume runs/quickstart [--total_timesteps 20000]
    fufgym optimize --config configs/agents/quickstart.yaml --out results/cma-es [--generations 30 ...] [--ray]
    fufgym evaluate --run runs/quickstart --policy traveling-wave random grid-search cma-es-robust cma-es-oracle --cma-es results/cma-es
    fufgym sweep --config configs/agents/quickstart.yaml --seeds 0 1 2 3 4 --sweep-dir runs/sweep [--ray | --ray-address ADDR]
    fufgym tune --config configs/agents/quickstart.yaml --trials 20 --study-dir runs/tune
    fufgym benchmark --config configs/benchmarks/gait-discovery.yaml [--ray]

Every AgentConfig field is an option with a dotted name (generated from agents.config);
env overrides are `--env.SECTION.KEY VALUE` (checked by fufgym.envs.config, which names the
allowed keys). Values are read as YAML (1e-4, [64, 64], null, true).
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

# Episodes per (policy, mu) of `fufgym evaluate`: several, because a crawl's stick-slip contact
# can make an episode's result depend on micrometres of its start (docs/calibration.md measures
# how much); three give a mean and a confidence interval at three times one episode's cost.
DEFAULT_EPISODES = 3

from fufgym.cli import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, SUBCOMMANDS as FUFGYM_SUBCOMMANDS, Subcommand

POLICY_CHOICES = ("traveling-wave", "random", "grid-search", "cma-es-robust", "cma-es-oracle")


class UsageError(Exception):
    """A bad command line (exit code 2)."""


# --------------------------------------------------------------------------------------------
# overrides
# --------------------------------------------------------------------------------------------


def _config_options(parser: argparse.ArgumentParser) -> None:
    """One --dotted.name option per AgentConfig leaf (default: not given); its help is the field's
    description, its allowed values and its default."""
    from agents.config import flat_fields

    group = parser.add_argument_group("config overrides (over --config; dotted AgentConfig names)")
    _leaf_options(group, flat_fields())
    group.add_argument("--env.KEY", dest="_env_doc", metavar="VALUE", default=argparse.SUPPRESS, help=(
        "An env override, e.g. --env.fidelity balanced or --env.reward.energy_weight 0.5 (EnvConfig keys, checked by "
        "fufgym.envs.config)."))


def _leaf_options(group, leaves) -> None:
    """One --NAME option per configuration leaf (fufgym.configuration.Leaf), stored as override:NAME."""
    for leaf in leaves:
        default = list(leaf.default) if isinstance(leaf.default, tuple) else leaf.default
        text = f"{leaf.help} Allowed values: {leaf.allowed}. Default: {_yaml_text(default)}."
        group.add_argument(
            f"--{leaf.name}",
            dest=f"override:{leaf.name}",
            metavar="V" if leaf.is_list else "VALUE",
            nargs="+" if leaf.is_list else None,
            default=argparse.SUPPRESS,
            help=text.replace("%", "%%"),
        )


def _yaml_text(value) -> str:
    """A default as it is written in YAML or on the command line (null, true, 0.0003, [1, 2])."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_text(v) for v in value) + "]"
    return str(value)


def _overrides(args: argparse.Namespace, leaves=None, env: bool = True) -> dict:
    """The --dotted.name options given (over the leaves of `leaves`, default AgentConfig's) and
    the --env.KEY overrides (as env.KEY), as a dotted mapping."""
    from agents.config import flat_fields, parse_cli_value

    leaves = {leaf.name: leaf for leaf in (leaves if leaves is not None else flat_fields())}
    out = {}
    for key, value in vars(args).items():
        if key.startswith("override:"):
            name = key.split(":", 1)[1]
            leaf = leaves[name]
            out[name] = [parse_cli_value(v) for v in value] if isinstance(value, list) else parse_cli_value(value, leaf)
    for name, value in getattr(args, "_env_overrides", {}).items() if env else ():
        out[f"env.{name}"] = parse_cli_value(value)
    return out


def parse_env_tokens(tokens: list[str]) -> dict:
    """['--env.reward.energy_weight', '0.5', '--env.fidelity=fast'] -> {'reward.energy_weight': '0.5', 'fidelity': 'fast'}."""
    out: dict = {}
    k = 0
    while k < len(tokens):
        tok = tokens[k]
        if not tok.startswith("--env.") or tok == "--env.":
            raise UsageError(f"unrecognized argument {tok!r}")
        if "=" in tok:
            key, value = tok[len("--env."):].split("=", 1)
            k += 1
        else:
            if k + 1 >= len(tokens) or tokens[k + 1].startswith("--"):
                raise UsageError(f"argument {tok}: expected one value")
            key, value = tok[len("--env."):], tokens[k + 1]
            k += 2
        out[key] = value
    return out


def _env_mapping(dotted: dict) -> dict:
    from agents.config import parse_cli_value, unflatten

    return unflatten({k: parse_cli_value(v) if isinstance(v, str) else v for k, v in dotted.items()})


# --------------------------------------------------------------------------------------------
# fufgym train
# --------------------------------------------------------------------------------------------


def configure_train(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE", help="The agent config YAML (configs/agents/*.yaml). Default: the AgentConfig defaults.")
    parser.add_argument("--run-dir", metavar="DIR", help="The run folder. Default: OUT/NAME, or OUT/NAME_2, ... if that exists.")
    parser.add_argument("--resume", metavar="RUN_DIR", help=(
        "Continue the run in RUN_DIR from its last checkpoint, with its stored config and the overrides given here "
        "(e.g. a larger --total_timesteps)."))
    parser.add_argument("--overwrite", action="store_true", help="Replace an existing run in --run-dir.")
    _config_options(parser)


def run_train(args: argparse.Namespace) -> int:
    from agents.training import one_thread_per_process

    one_thread_per_process()
    from agents.config import AgentConfigError, load_agent_config
    from agents.training import TensorBoardUnavailable, check_tensorboard, resolve_env_config

    try:
        overrides = _overrides(args)
        if args.resume:
            if args.config:
                raise UsageError("--resume takes the config stored in the run; do not pass --config")
            from agents.training import read_run_config

            stored, _ = read_run_config(args.resume)
            config = load_agent_config(stored, overrides)
            run_dir = args.resume
        else:
            config = load_agent_config(args.config, overrides)
            run_dir = args.run_dir
        # Check the env config and the logging before any process starts.
        resolve_env_config(config)
        check_tensorboard(config)
    except (AgentConfigError, UsageError, ValueError, TensorBoardUnavailable) as exc:
        print(f"fufgym train: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from agents.training import train
    from fufgym.compilation import announce_compilation

    announce_compilation("train")
    try:
        result = train(config, run_dir=run_dir, resume=bool(args.resume), overwrite=args.overwrite)
    except (FileExistsError, FileNotFoundError) as exc:
        print(f"fufgym train: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"fufgym train: interrupted; a checkpoint was saved, continue with: fufgym train --resume {run_dir or '<run dir>'}", file=sys.stderr)
        return EXIT_INTERRUPTED
    best = "n/a" if result.best_mean_reward is None else f"{result.best_mean_reward:+.4f} at step {result.best_timesteps}"
    rate = "n/a" if result.steps_per_second is None else f"{result.steps_per_second:.1f}"
    warmup = "" if result.warmup_seconds is None else f" after {result.warmup_seconds:.0f} s of start-up and first evaluation"
    print(f"trained {result.timesteps} steps in {result.seconds:.0f} s ({rate} steps/s{warmup})")
    print(f"best mean held-out reward {best} (friction {', '.join(f'{m:g}' for m in config.eval.friction)})")
    print(f"run: {result.run_dir}")
    for name in ("model.zip", "vecnormalize.pkl", "best/model.zip", "config.yaml", "curve.csv", "eval.csv", "training_curve.png"):
        path = result.run_dir / name
        if path.exists():
            print(f"  {path}")
    from agents.training import tensorboard_dir

    tb = tensorboard_dir(config, result.run_dir)
    if tb is not None:
        print(f"TensorBoard events: {tb} (tensorboard --logdir {config.ppo.tensorboard_log})")
    print(f"evaluate it with: fufgym evaluate --run {result.run_dir} --policy traveling-wave random grid-search")
    return EXIT_OK



# --------------------------------------------------------------------------------------------
# options shared by the commands that roll out episodes
# --------------------------------------------------------------------------------------------


def _env_source_options(parser: argparse.ArgumentParser, without: str = "") -> None:
    parser.add_argument("--config", metavar="FILE", help=f"{without}take the env (env_id, env_config, env, max_episode_steps) from this agent config YAML")
    parser.add_argument("--env-config", metavar="FILE", help=f"{without}env config YAML (configs/env/*.yaml)")
    from agents.config import ENV_IDS

    parser.add_argument("--env-id", choices=ENV_IDS, help=f"{without}the env (default fufgym/FinCrawl-v0)")
    parser.add_argument("--max-episode-steps", type=int, metavar="N", help="episode length in control steps (default: the run's or config's, else the registered 50)")


def _env_from_args(args: argparse.Namespace, env_over: dict):
    """(env_id, EnvConfig, max_episode_steps) from --config / --env-config / --env-id and the
    --env.KEY overrides; ConfigError/AgentConfigError for a bad file or value."""
    from fufgym.envs.config import load_config

    from agents.config import load_agent_config

    if args.config:
        from agents.training import resolve_env_config

        agent_cfg = load_agent_config(args.config)
        env_id = args.env_id or agent_cfg.env_id
        env_config = load_config(resolve_env_config(agent_cfg), **env_over)
        max_steps = agent_cfg.max_episode_steps
    else:
        env_id = args.env_id or "fufgym/FinCrawl-v0"
        base = load_config(args.env_config)
        from agents.config import RAIL_ENV_IDS

        if env_id in RAIL_ENV_IDS and base.rail is None:
            base = load_config(base, rail={})
        env_config = load_config(base, **env_over)
        max_steps = None
    if args.max_episode_steps is not None:
        if args.max_episode_steps < 1:
            raise UsageError(f"--max-episode-steps must be >= 1, got {args.max_episode_steps}")
        max_steps = args.max_episode_steps
    return env_id, env_config, max_steps


def _backend_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("where the tasks run")
    group.add_argument("--n-workers", type=int, metavar="N", help="local worker processes (default: the number of CPUs); with --ray, the CPUs of the local Ray instance")
    group.add_argument("--ray", action="store_true", help='run the tasks on a local Ray instance (the ray extra: pip install -e ".[ray]")')
    group.add_argument("--ray-address", metavar="ADDR", help="run the tasks on the existing Ray cluster at ADDR (HOST:PORT, or 'auto'); every node needs this package installed")


def _backend_from_args(args: argparse.Namespace):
    """The agents.parallel backend the options ask for; UsageError for a bad --n-workers or a
    missing ray."""
    from agents.parallel import RayUnavailable, make_backend

    if args.n_workers is not None and args.n_workers < 1:
        raise UsageError(f"--n-workers must be >= 1, got {args.n_workers}")
    try:
        return make_backend(n_workers=args.n_workers, ray=args.ray, ray_address=args.ray_address)
    except RayUnavailable as exc:
        raise UsageError(str(exc)) from None


# --------------------------------------------------------------------------------------------
# fufgym optimize
# --------------------------------------------------------------------------------------------


def configure_optimize(parser: argparse.ArgumentParser) -> None:
    from fufgym.configuration import leaves

    from agents.config import CMAESConfig

    _env_source_options(parser)
    parser.add_argument("--out", metavar="DIR", default="results/cma-es", help="results folder (default results/cma-es); results already there with the same settings, env and physics are reused")
    parser.add_argument("--force", action="store_true", help="optimise again even where the folder holds a result with the same settings")
    group = parser.add_argument_group("CMA-ES settings (agents.config.CMAESConfig)")
    _leaf_options(group, leaves(CMAESConfig))
    _backend_options(parser)
    parser.add_argument("--env.KEY", dest="_env_doc", metavar="VALUE", default=argparse.SUPPRESS, help="env override over the env config (EnvConfig keys, e.g. --env.fidelity balanced)")


def run_optimize(args: argparse.Namespace) -> int:
    from agents.training import one_thread_per_process

    one_thread_per_process()
    from fufgym.configuration import leaves, load
    from fufgym.envs.config import ConfigError

    from agents.config import AgentConfigError, CMAESConfig, unflatten

    try:
        env_id, env_config, max_steps = _env_from_args(args, _env_mapping(getattr(args, "_env_overrides", {})))
        config = load(CMAESConfig, unflatten(_overrides(args, leaves(CMAESConfig), env=False)))
        backend = _backend_from_args(args)
    except (AgentConfigError, ConfigError, UsageError, FileNotFoundError) as exc:
        print(f"fufgym optimize: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from agents.cmaes import optimize
    from fufgym.compilation import announce_compilation

    announce_compilation("optimize")
    with backend:
        results = optimize(config, env_id=env_id, env_config=env_config, max_episode_steps=max_steps, out_dir=args.out, backend=backend, force=args.force)
    from pathlib import Path

    print(Path(args.out, "summary.md").read_text().split("\n", 2)[2].rstrip())
    print(f"wrote {args.out}/runs/*.json, curve.csv, convergence.png, summary.md")
    print(f"evaluate them with: fufgym evaluate --cma-es {args.out} --policy traveling-wave cma-es-robust cma-es-oracle --friction {' '.join(f'{m:g}' for m in config.friction)}")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# fufgym evaluate
# --------------------------------------------------------------------------------------------


def configure_evaluate(parser: argparse.ArgumentParser) -> None:
    from agents.config import DEFAULT_FRICTION, GRIDS

    g = GRIDS["default"]
    parser.add_argument("--run", metavar="RUN_DIR", help="a training run to evaluate (its model and VecNormalize statistics; its env config)")
    parser.add_argument("--model", choices=("best", "final", "last-checkpoint"), default="best", help="which model of the run: best on the held-out friction coefficients during training (default), final, or the last checkpoint")
    parser.add_argument("--policy", nargs="+", choices=POLICY_CHOICES, default=[], metavar="POLICY", help=(
        "baselines to evaluate (traveling-wave, random, grid-search, cma-es-robust, cma-es-oracle), after the run's agent "
        "if --run is given; the CMA-ES gaits are read from --cma-es"))
    parser.add_argument("--cma-es", metavar="DIR", default="results/cma-es", help="the CMA-ES results folder of cma-es-robust and cma-es-oracle (made by fufgym optimize; default results/cma-es)")
    parser.add_argument("--friction", nargs="+", type=float, default=list(DEFAULT_FRICTION), metavar="MU", help=f"friction coefficients (default {' '.join(map(str, DEFAULT_FRICTION))})")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, metavar="K", help=(
        f"episodes per policy and mu (default {DEFAULT_EPISODES}); episode k uses seed SEED + k, which draws the start's "
        "randomisation (the formed fin displaced by up to randomization.start_perturbation, 1 um): tables show the mean "
        "and its 95 %% confidence interval"))
    parser.add_argument("--seed", type=int, default=0, help="episode k starts with reset(seed=SEED + k) (default 0)")
    _env_source_options(parser, without="without --run: ")
    grids = "; ".join(f"{name}: A {' '.join(f'{x:g}' for x in v.amplitude_deg)} deg x lag {' '.join(f'{x:g}' for x in v.phase_lag_deg)} deg x f {' '.join(f'{x:g}' for x in v.frequency_hz)} Hz" for name, v in GRIDS.items())
    parser.add_argument("--grid", choices=tuple(GRIDS), default="default", help=f"grid-search's grid of fixed travelling waves ({grids}); the --grid-* options replace one axis")
    parser.add_argument("--grid-amplitude", nargs="+", type=float, metavar="DEG", help=f"grid-search amplitudes [deg] (default {' '.join(f'{x:g}' for x in g.amplitude_deg)})")
    parser.add_argument("--grid-lag", nargs="+", type=float, metavar="DEG", help=f"grid-search phase lags [deg] (default {' '.join(f'{x:g}' for x in g.phase_lag_deg)})")
    parser.add_argument("--grid-frequency", nargs="+", type=float, metavar="HZ", help=f"grid-search frequencies [Hz] (default {' '.join(f'{x:g}' for x in g.frequency_hz)})")
    parser.add_argument("--out", metavar="DIR", help="output folder (default: RUN_DIR/evaluation with --run, else results/evaluate)")
    parser.add_argument("--rrd", nargs="*", type=float, metavar="MU", help="write a rerun recording of the first policy's first episode at these mu (no value: every mu) to OUT/recordings/")
    _backend_options(parser)
    parser.add_argument("--env.KEY", dest="_env_doc", metavar="VALUE", default=argparse.SUPPRESS, help="env override over the env config (EnvConfig keys, e.g. --env.fidelity balanced)")


def run_evaluate(args: argparse.Namespace) -> int:
    from agents.training import one_thread_per_process

    one_thread_per_process()
    from fufgym.compilation import announce_compilation

    import math
    from pathlib import Path

    from agents.config import AgentConfigError

    if not args.run and not args.policy:
        print("fufgym evaluate: error: give --run RUN_DIR and/or --policy traveling-wave|random|grid-search|cma-es-robust|cma-es-oracle", file=sys.stderr)
        return EXIT_USAGE
    if args.episodes < 1:
        print(f"fufgym evaluate: error: --episodes must be >= 1, got {args.episodes}", file=sys.stderr)
        return EXIT_USAGE
    bad = [m for m in args.friction if not (math.isfinite(m) and m >= 0)]
    if bad:
        print(f"fufgym evaluate: error: --friction values must be finite numbers >= 0, got {bad}", file=sys.stderr)
        return EXIT_USAGE
    from fufgym.envs.config import ConfigError, load_config

    from agents.baselines import AgentPolicy
    from agents.config import GRIDS, Grid
    from agents.evaluation import check_grid, evaluate, make_policy

    env_over = _env_mapping(getattr(args, "_env_overrides", {}))
    policies: list = []
    try:
        if args.run:
            from agents.training import read_run_config, run_env_config, run_model_paths

            if args.config or args.env_config or args.env_id:
                raise UsageError("--run takes the env from the run; do not pass --config, --env-config or --env-id")
            run_config, _ = read_run_config(args.run)
            model, norm = run_model_paths(args.run, args.model)  # before the env: a run without a model says so
            env_id = run_config.env_id
            env_config = load_config(run_env_config(args.run), **env_over)
            policies.append(AgentPolicy(model, norm, name="ppo"))
            out = Path(args.out) if args.out else Path(args.run) / "evaluation"
            max_steps = run_config.max_episode_steps
            if args.max_episode_steps is not None:
                if args.max_episode_steps < 1:
                    raise UsageError(f"--max-episode-steps must be >= 1, got {args.max_episode_steps}")
                max_steps = args.max_episode_steps
        else:
            env_id, env_config, max_steps = _env_from_args(args, env_over)
            out = Path(args.out) if args.out else Path("results") / "evaluate"
        for name in dict.fromkeys(args.policy):
            policy = name if name == "grid-search" else make_policy(name, args.cma_es)
            for mu in args.friction if hasattr(policy, "for_friction") else ():
                policy.for_friction(mu)  # before any episode: every mu has its gait
            policies.append(policy)
        backend = _backend_from_args(args)
    except (AgentConfigError, ConfigError, UsageError, FileNotFoundError, ValueError) as exc:
        print(f"fufgym evaluate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    base_grid = GRIDS[args.grid]
    try:
        grid = Grid(
            tuple(args.grid_amplitude or base_grid.amplitude_deg),
            tuple(args.grid_lag or base_grid.phase_lag_deg),
            tuple(args.grid_frequency or base_grid.frequency_hz),
        )
        if "grid-search" in policies:
            check_grid(grid, env_config)
    except (AgentConfigError, ConfigError) as exc:
        print(f"fufgym evaluate: error: --grid-amplitude/--grid-lag/--grid-frequency: {exc}", file=sys.stderr)
        backend.close()
        return EXIT_USAGE
    announce_compilation("evaluate")
    with backend:
        result = evaluate(policies, friction=args.friction, episodes=args.episodes, env_id=env_id, env_config=env_config, seed=args.seed, grid=grid, out_dir=out, record=args.rrd, max_episode_steps=max_steps, backend=backend)
    from agents.evaluation import format_text

    print(format_text(result.rows, result.rail))
    print(f"evaluated in {result.seconds:.0f} s ({result.cpu_seconds:.0f} CPU s in the episodes); wrote:")
    for label, path in result.files.items():
        print(f"  {label:18s} {path}")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# fufgym sweep
# --------------------------------------------------------------------------------------------


def configure_sweep(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE", help="The agent config YAML of every run (configs/agents/*.yaml). Default: the AgentConfig defaults.")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4], metavar="S", help="Training seeds, one run each (default 0 1 2 3 4).")
    parser.add_argument("--vary", nargs="+", action="append", default=[], metavar=("KEY", "V"), help=(
        "A hyperparameter and its values, e.g. --vary ppo.learning_rate 1e-4 3e-4 (repeatable: every combination is "
        "trained, with every seed)."))
    parser.add_argument("--sweep-dir", metavar="DIR", help="The sweep folder: runs go to DIR/<variant>/seed_<S>. Default: OUT/NAME_sweep of the config.")
    _backend_options(parser)
    _config_options(parser)


def run_sweep(args: argparse.Namespace) -> int:
    from agents.training import one_thread_per_process

    one_thread_per_process()
    from agents.config import AgentConfigError, flat_fields, load_agent_config, parse_cli_value
    from agents.training import TensorBoardUnavailable, check_tensorboard, resolve_env_config

    try:
        config = load_agent_config(args.config, _overrides(args))
        leaves = {leaf.name: leaf for leaf in flat_fields()}
        variants = {}
        for key, *values in args.vary:
            if key not in leaves:
                raise UsageError(f"--vary {key}: not an AgentConfig option")
            if not values:
                raise UsageError(f"--vary {key}: give at least one value")
            variants[key] = [parse_cli_value(v, leaves[key]) for v in values]
            for value in variants[key]:
                load_agent_config(config, {key: value})  # every value valid before any run starts
        resolve_env_config(config)
        check_tensorboard(config)
        backend = _backend_from_args(args)
    except (AgentConfigError, UsageError, ValueError, TensorBoardUnavailable) as exc:
        print(f"fufgym sweep: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from pathlib import Path

    from agents.statistics import summarize
    from agents.sweep import seed_table, sweep
    from fufgym.compilation import announce_compilation

    out = Path(args.sweep_dir) if args.sweep_dir else Path(config.out) / f"{config.name}_sweep"
    announce_compilation("sweep")
    with backend:
        results = sweep(config, args.seeds, out, variants=variants, backend=backend)
    print(seed_table(results))
    groups: dict = {}
    for r in results:
        if r["summary"].get("best_mean_reward") is not None:
            groups.setdefault(r["label"].rsplit("seed", 1)[0].strip() or "all", []).append(r["summary"]["best_mean_reward"])
    for label, values in groups.items():
        s = summarize([[v] for v in values])
        print(f"{label}: best held-out reward over {s['runs']} seed(s): IQM {s['iqm']:+.4f} [95 % bootstrap interval {s['ci_low']:+.4f}, {s['ci_high']:+.4f}]")
    print(f"runs in {out}; evaluate one with: fufgym evaluate --run {results[0]['run_dir']} --policy traveling-wave")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# fufgym tune
# --------------------------------------------------------------------------------------------


def configure_tune(parser: argparse.ArgumentParser) -> None:
    from agents.tuning import SEARCH_SPACE

    space = "; ".join(f"{k} {v[0]} {v[1:]}" for k, v in SEARCH_SPACE.items())
    parser.add_argument("--config", metavar="FILE", help="The base agent config YAML; every trial overrides the searched keys. Default: the AgentConfig defaults.")
    parser.add_argument("--trials", type=int, default=20, metavar="N", help="Trials to run in this call (added to the study's earlier ones). Default: 20.")
    parser.add_argument("--study-dir", metavar="DIR", help="The study folder (study.db, trial_<k>/, trials.csv, best.yaml). Default: OUT/NAME_tune of the config.")
    parser.add_argument("--pruner", choices=("median", "none"), default="median", help="Stop trials whose held-out reward falls below the median of the earlier trials at the same evaluation (default), or never.")
    parser.add_argument("--startup-trials", type=int, default=3, metavar="N", help="Random trials before TPE samples, and complete trials before the pruner acts (default 3).")
    parser.add_argument("--sampler-seed", type=int, default=0, metavar="S", help="Seed of the TPE sampler (default 0).")
    parser.epilog = f"Search space: {space}."
    _config_options(parser)


def run_tune(args: argparse.Namespace) -> int:
    from agents.training import one_thread_per_process

    one_thread_per_process()
    from agents.config import AgentConfigError, load_agent_config
    from agents.training import TensorBoardUnavailable, check_tensorboard, resolve_env_config

    try:
        config = load_agent_config(args.config, _overrides(args))
        if args.trials < 1:
            raise UsageError(f"--trials must be >= 1, got {args.trials}")
        resolve_env_config(config)
        check_tensorboard(config)
        import optuna  # noqa: F401
    except ImportError:
        print('fufgym tune: error: Optuna is not installed; it comes with the rl extra: pip install -e ".[rl]"', file=sys.stderr)
        return EXIT_USAGE
    except (AgentConfigError, UsageError, ValueError, TensorBoardUnavailable) as exc:
        print(f"fufgym tune: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from pathlib import Path

    from agents.tuning import tune
    from fufgym.compilation import announce_compilation

    out = Path(args.study_dir) if args.study_dir else Path(config.out) / f"{config.name}_tune"
    announce_compilation("tune")
    study = tune(config, args.trials, out, seed=args.sampler_seed, pruner=args.pruner, startup_trials=args.startup_trials)
    states: dict = {}
    for t in study.trials:
        states[t.state.name] = states.get(t.state.name, 0) + 1
    print(f"study {out / 'study.db'}: {len(study.trials)} trial(s) ({', '.join(f'{n} {k.lower()}' for k, n in states.items())})")
    if (out / "best.yaml").exists():
        print(f"best trial {study.best_trial.number}: held-out reward {study.best_value:+.4f}; its overrides: {out / 'best.yaml'}")
    print(f"every trial: {out / 'trials.csv'}")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# fufgym benchmark
# --------------------------------------------------------------------------------------------


def configure_benchmark(parser: argparse.ArgumentParser) -> None:
    from fufgym.configuration import leaves

    from agents.config import BenchmarkConfig

    parser.add_argument("--config", metavar="FILE", help="The benchmark config YAML (configs/benchmarks/*.yaml). Default: the BenchmarkConfig defaults.")
    _backend_options(parser)
    group = parser.add_argument_group("config overrides (over --config; dotted BenchmarkConfig names)")
    _leaf_options(group, leaves(BenchmarkConfig))


def run_benchmark_command(args: argparse.Namespace) -> int:
    from agents.training import one_thread_per_process

    one_thread_per_process()
    from fufgym.configuration import leaves
    from fufgym.envs.config import ConfigError

    from agents.config import AgentConfigError, BenchmarkConfig, load_benchmark_config

    try:
        config = load_benchmark_config(args.config, _overrides(args, leaves(BenchmarkConfig), env=False))
        from agents.benchmark import evaluation_env

        evaluation_env(config)  # the agent config, the training and the evaluation env are valid
        backend = _backend_from_args(args)
    except (AgentConfigError, ConfigError, UsageError, FileNotFoundError) as exc:
        print(f"fufgym benchmark: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from agents.benchmark import run_benchmark
    from fufgym.compilation import announce_compilation

    announce_compilation("benchmark")
    with backend:
        tables = run_benchmark(config, backend=backend)
    from agents.benchmark import benchmark_dir

    report = (benchmark_dir(config) / "results.md").read_text()
    print(report)
    print(f"benchmark finished in {tables['seconds']:.0f} s; wrote:")
    for label, path in tables["files"].items():
        print(f"  {label:16s} {path}")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# registration
# --------------------------------------------------------------------------------------------

AGENT_SUBCOMMANDS: tuple[Subcommand, ...] = (
    Subcommand(
        name="optimize",
        help="optimise open-loop gaits with CMA-ES (robust over mu, and one per mu) and cache them",
        description=(
            "CMA-ES (the cma package) over the absolute action held fixed for the episode (per-ray amplitude and phase, "
            "the common frequency): one robust gait over the training distribution of mu and one oracle gait per mu. "
            "Writes one JSON per optimisation (the best gait, its budget, the convergence curve), curve.csv, "
            "convergence.png and summary.md; results with the same settings, env and physics are reused. "
            "fufgym evaluate --policy cma-es-robust cma-es-oracle rolls them out."
        ),
        configure=configure_optimize,
        run=run_optimize,
    ),
    Subcommand(
        name="train",
        help="train a PPO agent (stable-baselines3) and write a run folder",
        description=(
            "Train PPO on SubprocVecEnv workers with VecNormalize, periodic deterministic evaluation on held-out friction "
            "coefficients (the best model is kept), checkpoints and a progress bar. The run folder holds the model, the "
            "normalisation statistics, the resolved config and the training curve (CSV and PNG); --resume continues it."
        ),
        configure=configure_train,
        run=run_train,
    ),
    Subcommand(
        name="evaluate",
        help="evaluate a trained agent and/or baselines across friction coefficients",
        description=(
            "Deterministic rollouts per policy and friction coefficient; prints a table and writes it as Markdown, CSV and "
            "JSON (mean thrust [N] or speed [m/s], positive actuator work [J], thrust per unit power, reward and its "
            "terms), a PNG of thrust against mu, and optionally rerun recordings."
        ),
        configure=configure_evaluate,
        run=run_evaluate,
    ),
)

AGENT_SUBCOMMANDS += (
    Subcommand(
        name="sweep",
        help="train PPO over several seeds (and hyperparameter values), locally or on Ray",
        description=(
            "One PPO run per training seed and per combination of --vary values, each a task (stable-baselines3 on "
            "SubprocVecEnv workers inside it) on local processes, a local Ray instance (--ray) or a Ray cluster "
            "(--ray-address). Finished runs with the same config are kept, interrupted ones resume; prints each run's "
            "best held-out reward and their interquartile mean with a bootstrap interval."
        ),
        configure=configure_sweep,
        run=run_sweep,
    ),
    Subcommand(
        name="tune",
        help="tune PPO's hyperparameters with Optuna (TPE sampler, median pruning on held-out evaluations)",
        description=(
            "Optuna over PPO's keywords and the exploration noise, in the RL Zoo's manner: each trial trains a run "
            "whose held-out evaluations are reported to Optuna; trials below the median of the earlier ones are pruned. "
            "The study lives in OUT/study.db, so a later call adds trials to it; best.yaml holds the best overrides."
        ),
        configure=configure_tune,
        run=run_tune,
    ),
    Subcommand(
        name="benchmark",
        help="PPO over seeds against CMA-ES and the baselines: every table, with bootstrap intervals",
        description=(
            "Runs the benchmark of a config (configs/benchmarks/*.yaml): CMA-ES gaits (robust and per mu), PPO runs over "
            "training seeds, the evaluation of every policy at every mu in the evaluation env (e.g. the accurate preset), "
            "and the tables: interquartile mean of the episode reward with a stratified bootstrap interval per policy "
            "and mu, the targets, the CMA-ES budgets and PPO's diagnostics. Every stage is cached in the benchmark "
            "folder: rerunning the same command does only what changed."
        ),
        configure=configure_benchmark,
        run=run_benchmark_command,
    ),
)

SUBCOMMANDS: tuple[Subcommand, ...] = tuple(FUFGYM_SUBCOMMANDS) + AGENT_SUBCOMMANDS
_ENV_OVERRIDE_COMMANDS = ("train", "evaluate", "optimize", "sweep", "tune")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The `fufgym` parser. Every subcommand is listed; when `command` is given only its options
    are added ("": none; None: every subcommand's), so that a command line does not import what
    the other subcommands' options are built from. `parser.subcommand_parsers` maps names to
    parsers."""
    from fufgym import __version__

    parser = argparse.ArgumentParser(prog="fufgym", description="fufgym: flexible undulatory fin robot physics, validation and learning.", add_help=False)
    parser.add_argument("-h", "--help", action="help", help="Show this help message and exit.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}", help="Show the version and exit.")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    parser.subcommand_parsers = {}
    for sub in SUBCOMMANDS:
        sub_parser = subparsers.add_parser(sub.name, help=sub.help, description=sub.description, add_help=False)
        sub_parser.add_argument("-h", "--help", action="help", help="Show this help message and exit.")
        if command is None or command == sub.name:
            sub.configure(sub_parser)
        sub_parser.set_defaults(_run=sub.run)
        parser.subcommand_parsers[sub.name] = sub_parser
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The subcommand named on a command line (its first word that is not an option), if any."""
    names = {sub.name for sub in SUBCOMMANDS}
    for token in argv:
        if not token.startswith("-"):
            return token if token in names else None
    return None


def _unrecognized(sub_parser: argparse.ArgumentParser, tokens: list[str], message: str) -> None:
    """Exit with `sub_parser`'s usage and `message`, naming the closest option of an unknown one."""
    import difflib

    options = [o for o in sub_parser._option_string_actions if o.startswith("--")]
    unknown = [t.split("=", 1)[0] for t in tokens if t.startswith("--") and t.split("=", 1)[0] not in options]
    close = difflib.get_close_matches(unknown[0], options, n=1, cutoff=0.8) if unknown else []
    sub_parser.error(message + (f" (did you mean {close[0]}?)" if close else ""))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `fufgym` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_command_of(argv) or "")
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:
            sub_parser = parser.subcommand_parsers[args.command]
            if args.command not in _ENV_OVERRIDE_COMMANDS:
                _unrecognized(sub_parser, extra, f"unrecognized arguments: {' '.join(extra)}")
            try:
                args._env_overrides = parse_env_tokens(extra)
            except UsageError as exc:
                _unrecognized(sub_parser, extra, str(exc))
    except SystemExit as exc:  # --help, --version and usage errors
        return exc.code if isinstance(exc.code, int) else (EXIT_OK if exc.code is None else EXIT_USAGE)
    try:
        return int(args._run(args))
    except KeyboardInterrupt:
        print("fufgym: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `fufgym validate --list | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
