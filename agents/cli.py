"""The `fufgym` console script: fufgym.cli's subcommands plus `train` and `evaluate`.

fufgym's own subcommands (validate, experiment, simulate, bench, ...) are imported from
fufgym.cli.SUBCOMMANDS, not copied; `python -m fufgym.cli` keeps working without the agents
layer. This module only adds the two learning subcommands on top (the layers: agents imports
fufgym, never the reverse).

    fufgym train --config configs/agents/quickstart.yaml [--ppo.learning_rate 1e-4 ...] [--env.KEY VALUE ...]
    fufgym train --resume runs/quickstart [--total_timesteps 20000]
    fufgym evaluate --run runs/quickstart --policy traveling-wave random grid-search --friction 0.1 0.3 0.5 0.7 1.0 --episodes 1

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

POLICY_CHOICES = ("traveling-wave", "random", "grid-search")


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
    for leaf in flat_fields():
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
    group.add_argument("--env.KEY", dest="_env_doc", metavar="VALUE", default=argparse.SUPPRESS, help=(
        "An env override, e.g. --env.fidelity balanced or --env.reward.energy_weight 0.5 (EnvConfig keys, checked by "
        "fufgym.envs.config)."))


def _yaml_text(value) -> str:
    """A default as it is written in YAML or on the command line (null, true, 0.0003, [1, 2])."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_text(v) for v in value) + "]"
    return str(value)


def _overrides(args: argparse.Namespace) -> dict:
    from agents.config import flat_fields, parse_cli_value

    leaves = {leaf.name: leaf for leaf in flat_fields()}
    out = {}
    for key, value in vars(args).items():
        if key.startswith("override:"):
            name = key.split(":", 1)[1]
            leaf = leaves[name]
            out[name] = [parse_cli_value(v) for v in value] if isinstance(value, list) else parse_cli_value(value, leaf)
    for name, value in getattr(args, "_env_overrides", {}).items():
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
        # Check the env config before any process starts.
        from agents.training import resolve_env_config

        resolve_env_config(config)
    except (AgentConfigError, UsageError, ValueError) as exc:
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
    print(f"trained {result.timesteps} steps in {result.seconds:.0f} s ({result.timesteps / max(result.seconds, 1e-9):.1f} steps/s)")
    print(f"best mean held-out reward {best} (friction {', '.join(f'{m:g}' for m in config.eval.friction)})")
    print(f"run: {result.run_dir}")
    for name in ("model.zip", "vecnormalize.pkl", "best/model.zip", "config.yaml", "curve.csv", "eval.csv", "training_curve.png"):
        path = result.run_dir / name
        if path.exists():
            print(f"  {path}")
    print(f"evaluate it with: fufgym evaluate --run {result.run_dir} --policy traveling-wave random grid-search")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# fufgym evaluate
# --------------------------------------------------------------------------------------------


def configure_evaluate(parser: argparse.ArgumentParser) -> None:
    from agents.config import DEFAULT_FRICTION, GRIDS

    g = GRIDS["default"]
    parser.add_argument("--run", metavar="RUN_DIR", help="a training run to evaluate (its model and VecNormalize statistics; its env config)")
    parser.add_argument("--model", choices=("best", "final", "last-checkpoint"), default="best", help="which model of the run: best on the held-out friction coefficients during training (default), final, or the last checkpoint")
    parser.add_argument("--policy", nargs="+", choices=POLICY_CHOICES, default=[], metavar="POLICY", help="baselines to evaluate (traveling-wave, random, grid-search), after the run's agent if --run is given")
    parser.add_argument("--friction", nargs="+", type=float, default=list(DEFAULT_FRICTION), metavar="MU", help=f"friction coefficients (default {' '.join(map(str, DEFAULT_FRICTION))})")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, metavar="K", help=(
        f"episodes per policy and mu (default {DEFAULT_EPISODES}); episode k uses seed SEED + k, which draws the start's "
        "randomisation (the formed fin displaced by up to randomization.start_perturbation, 1 um): tables show the mean "
        "and its 95 %% confidence interval"))
    parser.add_argument("--seed", type=int, default=0, help="episode k starts with reset(seed=SEED + k) (default 0)")
    parser.add_argument("--max-episode-steps", type=int, metavar="N", help="episode length in control steps (default: the run's, else the registered 50)")
    parser.add_argument("--config", metavar="FILE", help="without --run: take the env (env_id, env_config, env) from this agent config YAML")
    parser.add_argument("--env-config", metavar="FILE", help="without --run: env config YAML (configs/env/*.yaml)")
    parser.add_argument("--env-id", choices=("fufgym/FinCrawl-v0", "fufgym/FinCrawlRail-v0"), help="without --run: the env (default fufgym/FinCrawl-v0)")
    grids = "; ".join(f"{name}: A {' '.join(f'{x:g}' for x in v.amplitude_deg)} deg x lag {' '.join(f'{x:g}' for x in v.phase_lag_deg)} deg x f {' '.join(f'{x:g}' for x in v.frequency_hz)} Hz" for name, v in GRIDS.items())
    parser.add_argument("--grid", choices=tuple(GRIDS), default="default", help=f"grid-search's grid of fixed travelling waves ({grids}); the --grid-* options replace one axis")
    parser.add_argument("--grid-amplitude", nargs="+", type=float, metavar="DEG", help=f"grid-search amplitudes [deg] (default {' '.join(f'{x:g}' for x in g.amplitude_deg)})")
    parser.add_argument("--grid-lag", nargs="+", type=float, metavar="DEG", help=f"grid-search phase lags [deg] (default {' '.join(f'{x:g}' for x in g.phase_lag_deg)})")
    parser.add_argument("--grid-frequency", nargs="+", type=float, metavar="HZ", help=f"grid-search frequencies [Hz] (default {' '.join(f'{x:g}' for x in g.frequency_hz)})")
    parser.add_argument("--n-workers", type=int, metavar="N", help="worker processes (default: the number of CPUs)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default: RUN_DIR/evaluation with --run, else results/evaluate)")
    parser.add_argument("--rrd", nargs="*", type=float, metavar="MU", help="write a rerun recording of the first policy's first episode at these mu (no value: every mu) to OUT/recordings/")
    parser.add_argument("--env.KEY", dest="_env_doc", metavar="VALUE", default=argparse.SUPPRESS, help="env override over the env config (EnvConfig keys, e.g. --env.fidelity balanced)")


def run_evaluate(args: argparse.Namespace) -> int:
    from agents.training import one_thread_per_process

    one_thread_per_process()
    from fufgym.compilation import announce_compilation

    import math
    from pathlib import Path

    from agents.config import AgentConfigError, cpu_count, load_agent_config

    if not args.run and not args.policy:
        print("fufgym evaluate: error: give --run RUN_DIR and/or --policy traveling-wave|random|grid-search", file=sys.stderr)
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
    from agents.evaluation import check_grid, evaluate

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
        else:
            if args.config:
                from agents.training import resolve_env_config

                agent_cfg = load_agent_config(args.config)
                env_id = args.env_id or agent_cfg.env_id
                env_config = load_config(resolve_env_config(agent_cfg), **env_over)
                max_steps = agent_cfg.max_episode_steps
            else:
                env_id = args.env_id or "fufgym/FinCrawl-v0"
                base = load_config(args.env_config)
                if env_id.endswith("Rail-v0") and base.rail is None:
                    base = load_config(base, rail={})
                env_config = load_config(base, **env_over)
                max_steps = None
            out = Path(args.out) if args.out else Path("results") / "evaluate"
    except (AgentConfigError, ConfigError, UsageError, FileNotFoundError) as exc:
        print(f"fufgym evaluate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if args.max_episode_steps is not None:
        if args.max_episode_steps < 1:
            print(f"fufgym evaluate: error: --max-episode-steps must be >= 1, got {args.max_episode_steps}", file=sys.stderr)
            return EXIT_USAGE
        max_steps = args.max_episode_steps
    policies += list(dict.fromkeys(args.policy))
    if args.n_workers is not None and args.n_workers < 1:
        print(f"fufgym evaluate: error: --n-workers must be >= 1, got {args.n_workers}", file=sys.stderr)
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
        return EXIT_USAGE
    n_workers = args.n_workers or cpu_count()
    announce_compilation("evaluate")
    result = evaluate(policies, friction=args.friction, episodes=args.episodes, env_id=env_id, env_config=env_config, seed=args.seed, grid=grid, n_workers=n_workers, out_dir=out, record=args.rrd, max_episode_steps=max_steps)
    from agents.evaluation import format_text

    print(format_text(result.rows, result.rail))
    print(f"evaluated in {result.seconds:.0f} s ({result.cpu_seconds:.0f} CPU s in the episodes); wrote:")
    for label, path in result.files.items():
        print(f"  {label:18s} {path}")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# registration
# --------------------------------------------------------------------------------------------

AGENT_SUBCOMMANDS: tuple[Subcommand, ...] = (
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

SUBCOMMANDS: tuple[Subcommand, ...] = tuple(FUFGYM_SUBCOMMANDS) + AGENT_SUBCOMMANDS
_ENV_OVERRIDE_COMMANDS = ("train", "evaluate")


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
