"""Training configuration: frozen sections, the one source of their defaults.

    AgentConfig
      env_id, env_config (YAML path of env overrides), env (env overrides, EnvConfig keys),
      max_episode_steps, total_timesteps, n_envs, seed, zero_init_action_mean, device,
      torch_num_threads, progress_bar, out, name,
      ppo (PPOConfig: stable-baselines3 PPO's keyword arguments, the same names and defaults),
        policy_kwargs (PolicyKwargs: ActorCriticPolicy's keyword arguments),
      vec_normalize (VecNormalizeConfig: VecNormalize's keyword arguments),
      eval (EvalConfig: periodic evaluation on held-out friction coefficients),
      checkpoint (CheckpointConfig)

YAML files (configs/agents/*.yaml) hold overrides only; `load_agent_config(path, overrides)`
applies them over the defaults with fufgym.configuration.load, the loader of every config of the
project. An unknown key or an invalid value raises AgentConfigError naming the key and the
allowed keys or values. Every leaf field is a command-line option with a dotted name
(`--ppo.learning_rate 1e-4`, `--eval.friction 0.2 0.5`) whose help is the field's description;
env overrides (`--env.reward.energy_weight 0.5`) are checked by fufgym.envs.config.load_config.

Learning-rate and clip-range schedules are typed: a number is a constant, a mapping
{start, end, end_fraction} a LinearSchedule; the RL Zoo's "lin_X" is read as
{start: X, end: 0}.

This module imports no numerics (numpy, torch), so that building the command line stays fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Mapping, Optional, Union

from pydantic import AfterValidator, BeforeValidator, Field

from fufgym.configuration import (
    Allowed,
    ConfigError,
    Integer,
    ListOf,
    Number,
    RelativeToFile,
    leaves,
    load,
    number,
    plain,
    read_config,
    read_value,
    section,
    unflatten as _unflatten,
)


class AgentConfigError(ConfigError):
    """An unknown key or an invalid value in an agent configuration."""


ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU", "gelu": "GELU", "silu": "SiLU"}
ENV_IDS = ("fufgym/FinCrawl-v0", "fufgym/FinCrawlRail-v0", "fufgym/FinTerrain-v0", "fufgym/FinSwim-v0", "fufgym/FinAmphibious-v0")
# The fin on the carriage: speed, not thrust (FinSwim-v0 unless its config sets swim.tethered).
RAIL_ENV_IDS = ("fufgym/FinCrawlRail-v0", "fufgym/FinTerrain-v0", "fufgym/FinSwim-v0", "fufgym/FinAmphibious-v0")


# ---- schedules ----------------------------------------------------------------------------------
@section("schedule", error=AgentConfigError)
class LinearSchedule:
    """A value that goes linearly from `start` to `end` over the first `end_fraction` of training
    and stays at `end` after it (stable-baselines3's get_linear_fn). Called with SB3's
    progress_remaining (1 at the start of training, 0 at its end), it returns the value."""

    start: Number = Field(gt=0, description="Value at the start of training.")
    end: Number = Field(0.0, ge=0, description="Value from end_fraction of training on.")
    end_fraction: Number = Field(1.0, gt=0, le=1, description="Fraction of training over which the value changes.")

    def __call__(self, progress_remaining: float) -> float:
        # Over the whole run the fraction still to go is progress_remaining itself (not
        # 1 - (1 - p), which differs in the last bit): the RL Zoo's lin_X gives start * p exactly.
        remaining = progress_remaining if self.end_fraction == 1.0 else max(1.0 - (1.0 - progress_remaining) / self.end_fraction, 0.0)
        return self.end + (self.start - self.end) * remaining


def _rl_zoo_schedule(value):
    """The RL Zoo's "lin_X" as {start: X, end: 0}; anything else unchanged."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            return {"start": float(value[4:]), "end": 0.0}
        except ValueError:
            return value
    return value


Schedule = Annotated[
    Union[number(gt=0), LinearSchedule],
    BeforeValidator(_rl_zoo_schedule),
    Allowed("a number > 0 (constant), a linear schedule {start: X > 0, end: Y >= 0, end_fraction: F > 0 and <= 1}, or 'lin_X' (linear from X to 0)"),
]


def sb3_schedule(value):
    """A schedule as stable-baselines3 takes it: a float, or the LinearSchedule (a callable of
    progress_remaining)."""
    return value if isinstance(value, LinearSchedule) else float(value)


# ---- PPO ----------------------------------------------------------------------------------------
Widths = list[Annotated[Integer, Field(gt=0)]]
NetArch = Annotated[
    Optional[Union[Widths, dict[Literal["pi", "vf"], Widths]]],
    Allowed("null, a list of positive layer widths, or {pi: [...], vf: [...]}"),
]


@section("ppo.policy_kwargs", error=AgentConfigError)
class PolicyKwargs:
    """stable-baselines3 ActorCriticPolicy keyword arguments (policy_kwargs), same names and defaults."""

    net_arch: NetArch = Field(None, description=(
        "Hidden layers: null is SB3's default (pi = vf = [64, 64]), a list of widths is shared by actor and critic, "
        "{pi: [...], vf: [...]} gives each its own."))
    activation_fn: Literal[tuple(ACTIVATIONS)] = Field("tanh", description="Activation function of the hidden layers (a torch.nn activation by its lower-case name).")
    ortho_init: bool = Field(True, description="Orthogonal initialisation of the weights (the action layer with gain 0.01).")
    log_std_init: Number = Field(0.0, description=(
        "Initial log standard deviation of the Gaussian policy, in action units; in the residual action mode, "
        "1 is the full residual scale."))
    full_std: bool = Field(True, description="With gSDE (ppo.use_sde): one standard deviation per feature and action, not per feature only.")
    use_expln: bool = Field(False, description="With gSDE: keep the standard deviation positive with expln instead of exp.")
    squash_output: bool = Field(False, description="With gSDE: squash the actions into [-1, 1] with tanh.")
    share_features_extractor: bool = Field(True, description="Actor and critic share the features extractor.")

    def to_sb3(self) -> dict:
        """The policy_kwargs dict for PPO (activation as a torch class, lists for net_arch)."""
        import torch.nn as nn

        out = plain(self)
        out["activation_fn"] = getattr(nn, ACTIVATIONS[self.activation_fn])
        if out["net_arch"] is None:
            del out["net_arch"]
        return out


@section("ppo", error=AgentConfigError)
class PPOConfig:
    """stable_baselines3.PPO keyword arguments: the same names and defaults, one to one.

    Not here: `env` (built from the env config), `seed` (AgentConfig.seed, also seeding the envs),
    `device` (AgentConfig.device), `rollout_buffer_class`/`rollout_buffer_kwargs` (classes, not
    configurable from YAML) and the private `_init_setup_model`.
    """

    policy: Literal["MlpPolicy"] = Field("MlpPolicy", description="The policy class: a multilayer perceptron for actor and critic.")
    learning_rate: Schedule = Field(3e-4, description="Learning rate of the Adam optimiser: a constant or a schedule over training.")
    n_steps: Integer = Field(2048, ge=2, description="Rollout steps per env per update; the buffer holds n_steps * n_envs steps.")
    batch_size: Integer = Field(64, gt=0, description="Minibatch size of the gradient steps.")
    n_epochs: Integer = Field(10, gt=0, description="Passes over the rollout buffer per update.")
    gamma: Number = Field(0.99, ge=0, le=1, description="Discount factor.")
    gae_lambda: Number = Field(0.95, ge=0, le=1, description="Bias-variance trade-off of the generalised advantage estimate.")
    clip_range: Schedule = Field(0.2, description="Clipping range of the policy ratio: a constant or a schedule over training.")
    clip_range_vf: Optional[Number] = Field(None, gt=0, description="Clipping range of the value function around its old prediction; null means no clipping.")
    normalize_advantage: bool = Field(True, description="Normalise the advantages of each minibatch.")
    ent_coef: Number = Field(0.0, ge=0, description="Weight of the entropy bonus in the loss.")
    vf_coef: Number = Field(0.5, ge=0, description="Weight of the value-function loss.")
    max_grad_norm: Number = Field(0.5, ge=0, description="Largest norm of the gradient (clipped above it).")
    use_sde: bool = Field(False, description="Explore with generalised state-dependent noise (gSDE) instead of independent Gaussian noise.")
    sde_sample_freq: Integer = Field(-1, ge=-1, description="With gSDE: draw new noise every this many steps; -1 draws it only at the start of a rollout.")
    target_kl: Optional[Number] = Field(None, gt=0, description="Stop an update's epochs early when the approximate KL divergence exceeds this; null means never.")
    stats_window_size: Integer = Field(100, gt=0, description="Episodes averaged in SB3's logged episode statistics.")
    tensorboard_log: Optional[str] = Field(None, description=(
        "Folder of TensorBoard logs: a run writes its events to DIR/<run folder name> (needs the tensorboard extra: "
        "pip install -e '.[tensorboard]'); null writes none."))
    policy_kwargs: PolicyKwargs = Field(default_factory=PolicyKwargs, description="Keyword arguments of the policy.")
    verbose: Literal[0, 1, 2] = Field(0, description="SB3's verbosity: 0 prints nothing, 1 training information, 2 debug output.")

    def to_sb3(self) -> dict:
        """Keyword arguments for stable_baselines3.PPO (schedules resolved, policy_kwargs as a dict)."""
        import dataclasses

        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["learning_rate"] = sb3_schedule(self.learning_rate)
        out["clip_range"] = sb3_schedule(self.clip_range)
        out["policy_kwargs"] = self.policy_kwargs.to_sb3()
        return out


@section("vec_normalize", error=AgentConfigError)
class VecNormalizeConfig:
    """stable_baselines3 VecNormalize keyword arguments (same names and defaults), plus `enabled`."""

    enabled: bool = Field(True, description="Wrap the training envs in VecNormalize.")
    norm_obs: bool = Field(True, description="Normalise the observations by their running mean and variance.")
    norm_reward: bool = Field(True, description="Scale the rewards by the running variance of the discounted return.")
    clip_obs: Number = Field(10.0, gt=0, description="Largest absolute value of a normalised observation.")
    clip_reward: Number = Field(10.0, gt=0, description="Largest absolute value of a normalised reward.")
    gamma: Optional[Number] = Field(None, ge=0, le=1, description="Discount of the reward normalisation; null means ppo.gamma (SB3's default 0.99 is PPO's).")
    epsilon: Number = Field(1e-8, gt=0, description="Added to the variances before dividing, to avoid a division by zero.")


@section("eval", error=AgentConfigError)
class EvalConfig:
    """Periodic deterministic evaluation on held-out friction coefficients (one env per mu).

    The defaults are not among `fufgym evaluate`'s default coefficients (0.1 0.3 0.5 0.7 1.0), so
    that choosing the best checkpoint never sees the coefficients it is finally judged on.
    """

    friction: ListOf(number(ge=0)) = Field((0.15, 0.45, 0.85), description="The held-out friction coefficients mu, one evaluation env each.")
    eval_freq: Integer = Field(2000, ge=0, description=(
        "Evaluate every this many environment steps (summed over the n_envs) and once before training; "
        "0 evaluates only before and after training."))
    n_eval_episodes: Integer = Field(1, gt=0, description="Deterministic episodes per mu.")
    seed: Integer = Field(10_000, description=(
        "Seed of the held-out evaluation: every evaluation starts the env of the j-th mu with seed + j, so that "
        "all of them meet the same episodes."))


@section("checkpoint", error=AgentConfigError)
class CheckpointConfig:
    """Checkpoints (model + VecNormalize statistics) in RUN/checkpoints/, for resuming.

    A checkpoint is written between rollouts when either interval has passed since the last one,
    at the end and on Ctrl-C. A run killed outright (SIGKILL, power loss) resumes from its last
    checkpoint, so it loses at most save_seconds of wall time plus the rollout and update in
    progress.
    """

    save_freq: Integer = Field(2000, ge=0, description="Write a checkpoint every this many environment steps (summed over the n_envs); 0 means not by steps.")
    save_seconds: Number = Field(180.0, ge=0, description="Also write one every this many wall-clock seconds [s]; 0 means not by time.")
    keep: Integer = Field(3, ge=0, description="How many of the latest checkpoints to keep; 0 keeps all.")


def _folder_name(name: str) -> str:
    if not name or "/" in name:
        raise ValueError("not a folder name")
    return name


@section("", error=AgentConfigError)
class AgentConfig:
    """One training run."""

    env_id: Literal[ENV_IDS] = Field("fufgym/FinCrawl-v0", description="The env: 'fufgym/FinCrawl-v0' rewards thrust, 'fufgym/FinCrawlRail-v0', 'fufgym/FinTerrain-v0' (a course of friction strips), 'fufgym/FinSwim-v0' (in water) and 'fufgym/FinAmphibious-v0' (from water up a beach) speed.")
    env_config: Annotated[Optional[str], RelativeToFile()] = Field(None, description=(
        "YAML file of env overrides (configs/env/*.yaml); null means the env's defaults. A relative path in a config "
        "file is relative to that file's folder, on the command line to the working directory."))
    env: Annotated[dict, Allowed("a mapping of env overrides (EnvConfig keys)")] = Field(default_factory=dict, description=(
        "Env overrides applied over env_config (EnvConfig keys, sections as mappings), e.g. "
        "{action: {mode: residual}, fidelity: fast}."))
    max_episode_steps: Optional[Integer] = Field(None, gt=0, description="Episode length in control steps; null means the registered limit (50 steps, 5 s).")
    total_timesteps: Integer = Field(100_000, gt=0, description="Environment steps to train for, summed over the n_envs.")
    n_envs: Optional[Integer] = Field(None, gt=0, description="Number of SubprocVecEnv workers; null means one per CPU.")
    seed: Integer = Field(0, description="Seed of PPO, of the training envs (worker k: seed + k) and of the action sampling.")
    zero_init_action_mean: bool = Field(False, description=(
        "Set the policy's last action layer to zero at the start, so that the initial mean action is exactly 0 "
        "(the nominal travelling wave in the residual action mode)."))
    device: Literal["cpu", "cuda", "auto"] = Field("cpu", description="The torch device; 'auto' picks CUDA when it is available.")
    torch_num_threads: Integer = Field(1, gt=0, description="Torch threads of the training process; 1 leaves the cores to the envs.")
    progress_bar: bool = Field(True, description="Show a progress bar on stderr.")
    out: str = Field("runs", description="Folder of the run folders.")
    name: Annotated[str, AfterValidator(_folder_name), Allowed("a non-empty folder name without '/'")] = Field("ppo", description=(
        "Name of the run: its folder is OUT/NAME (OUT/NAME_2, ... if that exists) unless --run-dir gives one."))
    ppo: PPOConfig = Field(default_factory=PPOConfig, description="PPO's keyword arguments.")
    vec_normalize: VecNormalizeConfig = Field(default_factory=VecNormalizeConfig, description="VecNormalize's keyword arguments.")
    eval: EvalConfig = Field(default_factory=EvalConfig, description="The held-out evaluation.")
    checkpoint: CheckpointConfig = Field(default_factory=CheckpointConfig, description="The checkpoints.")

    def resolved_n_envs(self) -> int:
        return self.n_envs if self.n_envs is not None else cpu_count()

    def to_dict(self) -> dict:
        """Plain nested dict (YAML-serialisable: tuples become lists, schedules mappings)."""
        return plain(self)


def cpu_count() -> int:
    """CPUs this process may run on."""
    import os

    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# ---- building from mappings ---------------------------------------------------------------------
def unflatten(pairs: Mapping) -> dict:
    """{"ppo.learning_rate": 1e-4} -> {"ppo": {"learning_rate": 1e-4}}."""
    return _unflatten(pairs, AgentConfigError)


def read_config_file(path: str | Path) -> dict:
    """The overrides in an agent config file, its relative env_config resolved against the file;
    AgentConfigError names the file, line and column of a YAML syntax error."""
    return read_config(AgentConfig, path)


def config_from_dict(data: Mapping | None = None, base: AgentConfig | None = None) -> AgentConfig:
    """An AgentConfig from nested overrides over `base` (default AgentConfig())."""
    return load(AgentConfig, data, base)


def load_agent_config(config=None, overrides: Mapping | None = None) -> AgentConfig:
    """Resolve an agent config: `config` is None, an AgentConfig, a mapping or a YAML path;
    `overrides` (nested, or dotted keys) are applied over it. A relative env_config path in a
    YAML file is taken relative to that file (read_config_file), so a config works from any
    working directory; one in `overrides` or a mapping relative to the working directory."""
    if isinstance(config, AgentConfig):
        cfg = config
    elif config is None:
        cfg = AgentConfig()
    elif isinstance(config, Mapping):
        cfg = load(AgentConfig, config)
    elif isinstance(config, (str, Path)):
        cfg = load(AgentConfig, read_config_file(config), source=config)
    else:
        raise AgentConfigError(f"config must be None, an AgentConfig, a mapping or a YAML path, got {type(config).__name__}")
    if overrides:
        nested = unflatten(overrides) if any("." in k for k in overrides) else dict(overrides)
        cfg = load(AgentConfig, nested, cfg)
    return cfg


# ---- evaluation ---------------------------------------------------------------------------------
DEFAULT_FRICTION = (0.1, 0.3, 0.5, 0.7, 1.0)


@section("grid", error=AgentConfigError)
class Grid:
    """The grid of fixed travelling waves for grid-search.

    The default (60 waves) contains the paper's gait (30 deg, 90 deg lag, 1 Hz), so grid-search
    is never below traveling-wave, and reaches towards smaller lags and lower frequencies, where
    the quickstart's coarse grid found the best fixed waves of the fast preset (30 deg, 60 deg
    lag, 0.5 Hz at every mu; docs/agents.md). The ranges an env accepts for a nominal wave are
    checked per env config (agents.evaluation.check_grid); here only what no env could accept.
    """

    amplitude_deg: ListOf(Number) = Field((20.0, 25.0, 30.0, 35.0, 40.0), description="Amplitudes of the grid [deg].")
    phase_lag_deg: ListOf(Number) = Field((30.0, 45.0, 60.0, 90.0), description="Phase lags of the grid [deg].")
    frequency_hz: ListOf(Number) = Field((0.25, 0.5, 1.0), description="Frequencies of the grid [Hz].")

    def as_dict(self) -> dict:
        return plain(self)


GRIDS = {
    "default": Grid(),
    # 8 waves around the paper's gait (the quickstart's: a few minutes on 2 cores).
    "coarse": Grid(amplitude_deg=(25.0, 30.0), phase_lag_deg=(60.0, 90.0), frequency_hz=(0.5, 1.0)),
}


# ---- the command line ---------------------------------------------------------------------------
def flat_fields():
    """Every leaf of AgentConfig as a command-line option (fufgym.configuration.Leaf), depth first;
    the `env` mapping is not a leaf (see --env.KEY)."""
    return leaves(AgentConfig)


def parse_cli_value(text: str, leaf=None):
    """A command-line value read as YAML ("1e-4", "[64, 64]", "null", "{start: 3e-4}"), or as the
    text given for a text leaf (fufgym.configuration.read_value)."""
    return read_value(text, leaf)


# ---- CMA-ES -------------------------------------------------------------------------------------
# The robust gait is optimised over the training distribution of mu (randomization.friction,
# [0.1, 1.0] by default) by its midpoint rule on five equal bins: none of them is a coefficient
# `fufgym evaluate` reports, so the robust gait, like PPO, is judged on coefficients it never saw.
ROBUST_FRICTION = (0.19, 0.37, 0.55, 0.73, 0.91)


@section("cma_es", error=AgentConfigError)
class CMAESConfig:
    """CMA-ES over the open-loop gait: the absolute action (2N + 1 values in [-1, 1]: per-ray
    amplitude and phase, the common frequency) held fixed for the whole episode.

    Two forms: `robust`, one gait maximising the mean episode reward over robust_friction (no
    knowledge of mu), and `oracle`, one gait per coefficient of `friction` (knows mu). Every
    candidate meets the same episodes (seeds episode_seed + k, none of them an evaluation seed),
    so the optimiser compares gaits, not starts.
    """

    targets: ListOf(Literal["robust", "oracle"]) = Field(("robust", "oracle"), description="Which optimisations to run: 'robust' (one gait for all mu) and/or 'oracle' (one gait per mu of friction).")
    friction: ListOf(number(ge=0)) = Field(DEFAULT_FRICTION, description="The coefficients mu of the oracle gaits (the evaluation's).")
    robust_friction: ListOf(number(ge=0)) = Field(ROBUST_FRICTION, description="The coefficients the robust gait's objective averages over (midpoints of five bins of the training range).")
    seeds: ListOf(Integer) = Field((0,), description="Optimiser seeds: each target is optimised once per seed.")
    generations: Integer = Field(30, gt=0, description="CMA-ES generations (iterations) per optimisation.")
    popsize: Optional[Integer] = Field(None, ge=2, description="Candidates per generation; null means CMA-ES's default 4 + floor(3 ln(2N + 1)) (11 for 5 rays).")
    sigma0: Number = Field(0.3, gt=0, le=2, description="Initial step size in action units (the action box is [-1, 1]).")
    episodes: Integer = Field(1, gt=0, description="Episodes per candidate and mu in the objective.")
    episode_seed: Integer = Field(50_000, description="Episode k of the objective starts with reset(seed=episode_seed + k).")
    start: Literal["nominal", "center"] = Field("nominal", description="The initial mean: 'nominal' is the env's nominal travelling wave (the traveling-wave baseline), 'center' the middle of the action box.")


# ---- the benchmark ------------------------------------------------------------------------------
# "ppo-cma-es" is PPO residual around the robust CMA-ES gait (BenchmarkConfig.ppo_cma_es): not in
# the default list, it trains a second set of runs.
BENCHMARK_POLICIES = ("traveling-wave", "random", "grid-search", "cma-es-robust", "cma-es-oracle", "ppo", "ppo-cma-es")
DEFAULT_BENCHMARK_POLICIES = BENCHMARK_POLICIES[:-1]


@section("evaluation", error=AgentConfigError)
class BenchmarkEvaluation:
    """How the benchmark's policies are evaluated: every policy at every mu, on the same episodes."""

    friction: ListOf(number(ge=0)) = Field(DEFAULT_FRICTION, description="The evaluated friction coefficients mu (the CMA-ES oracle is optimised at each).")
    episodes: Integer = Field(5, gt=0, description="Episodes per run and mu: episode k starts with reset(seed=seed + k), a randomised start.")
    seed: Integer = Field(0, description="Seed of the first evaluation episode.")
    env: Annotated[dict, Allowed("a mapping of env overrides (EnvConfig keys)")] = Field(default_factory=lambda: {"fidelity": "accurate"}, description=(
        "Env overrides of the evaluation over the training env (EnvConfig keys), e.g. {fidelity: accurate}: agents and "
        "gaits are trained and optimised in the training env and judged in this one."))
    policies: ListOf(Literal[BENCHMARK_POLICIES]) = Field(DEFAULT_BENCHMARK_POLICIES, description=(
        "The policies of the tables, in order ('ppo-cma-es', PPO residual around the robust CMA-ES gait, only when listed)."))
    grid: Literal["default", "coarse"] = Field("default", description="grid-search's grid (agents.config.GRIDS).")
    model: Literal["best", "final"] = Field("best", description="Which model of each PPO run: best on the held-out coefficients during training, or final.")


@section("ppo_cma_es", error=AgentConfigError)
class ResidualAroundGait:
    """PPO residual around the robust CMA-ES gait (policy "ppo-cma-es"): the agent config's PPO
    trained with action.mode residual centred on the best robust gait of the CMA-ES stage (its
    seeds' best objective), so a = 0 is that gait and the policy learns to adapt it. The episode
    starts on the env's nominal gait like every other policy's."""

    residual_amplitude_deg: Number = Field(10.0, ge=0, description="Amplitude deviation of a residual action of 1 [deg].")
    residual_phase_deg: Number = Field(45.0, ge=0, description="Phase deviation of a residual action of 1 [deg].")
    residual_frequency_hz: Number = Field(0.25, ge=0, description="Frequency deviation of a residual action of 1 [Hz].")
    total_timesteps: Optional[Integer] = Field(None, gt=0, description="Training steps per run; null means the agent config's total_timesteps.")


@section("statistics", error=AgentConfigError)
class BootstrapConfig:
    """The interval estimates of the tables (agents.statistics)."""

    confidence: Number = Field(0.95, gt=0, lt=1, description="Confidence level of the bootstrap intervals.")
    resamples: Integer = Field(2000, ge=100, description="Bootstrap resamples per interval.")
    seed: Integer = Field(0, description="Seed of the bootstrap resampling.")


@section("", error=AgentConfigError)
class BenchmarkConfig:
    """A gait-discovery benchmark: PPO over training seeds against CMA-ES and the fixed baselines.

    Stages (each cached, so a rerun does only what changed): CMA-ES optimisations (robust and per
    mu, over cma_es.seeds) in the training env, PPO runs (one per seed) in the training env, the
    evaluation of every policy at every mu in the evaluation env, the tables.
    """

    name: Annotated[str, AfterValidator(_folder_name), Allowed("a non-empty folder name without '/'")] = Field("gait-discovery", description="Name of the benchmark: its folder is OUT/NAME.")
    out: str = Field("results/benchmarks", description="Folder of the benchmark folders.")
    agent: Annotated[Optional[str], RelativeToFile()] = Field(None, description=(
        "The PPO agent config YAML (configs/agents/*.yaml); its env is the training env. A relative path in a config file "
        "is relative to that file's folder. null means the AgentConfig defaults."))
    agent_overrides: Annotated[dict, Allowed("a mapping of AgentConfig overrides")] = Field(default_factory=dict, description=(
        "AgentConfig overrides over the agent config (nested or dotted keys), e.g. {total_timesteps: 2000}."))
    seeds: ListOf(Integer) = Field((0, 1, 2, 3, 4), description="PPO training seeds: one run each.")
    cma_es: CMAESConfig = Field(default_factory=CMAESConfig, description="The CMA-ES baselines (their oracle coefficients are the evaluation's).")
    evaluation: BenchmarkEvaluation = Field(default_factory=BenchmarkEvaluation, description="The evaluation.")
    ppo_cma_es: ResidualAroundGait = Field(default_factory=ResidualAroundGait, description="PPO residual around the robust CMA-ES gait (policy 'ppo-cma-es').")
    statistics: BootstrapConfig = Field(default_factory=BootstrapConfig, description="The interval estimates.")


def load_benchmark_config(config=None, overrides: Mapping | None = None) -> BenchmarkConfig:
    """A BenchmarkConfig from None, a mapping or a YAML path, with (nested or dotted) overrides."""
    if config is None:
        cfg = BenchmarkConfig()
    elif isinstance(config, Mapping):
        cfg = load(BenchmarkConfig, config)
    else:
        cfg = load(BenchmarkConfig, read_config(BenchmarkConfig, config), source=config)
    if overrides:
        nested = unflatten(overrides) if any("." in k for k in overrides) else dict(overrides)
        cfg = load(BenchmarkConfig, nested, cfg)
    return cfg
