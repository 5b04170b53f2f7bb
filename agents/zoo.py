"""The RL Zoo's view of an agent config: a hyperparameters file for `rl_zoo3.train`.

    python -m rl_zoo3.train --algo ppo --env fufgym/FinCrawl-v0 --gym-packages fufgym \
        -conf configs/rl_zoo/ppo.yml

configs/rl_zoo/ppo.yml is zoo_hyperparams() of configs/agents/long.yaml, the project's PPO
hyperparameters, chosen by hand (its header says why; `fufgym tune` searches for better ones)
(tests/agents/test_zoo.py checks they agree and trains 128 steps through rl_zoo3 with it): the
same env (residual actions around the nominal wave, fast preset), VecNormalize of observations
and rewards, the same PPO keywords, and ZeroActionMean, the callback that starts
the policy at the nominal travelling wave as `zero_init_action_mean` does. What the Zoo does its
own way: its evaluation (EvalCallback on randomly drawn mu, not fufgym's held-out coefficients),
its vector env (DummyVecEnv unless --vec-env subproc) and its run folders (logs/ppo/...).
"""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

from agents.config import ACTIVATIONS, AgentConfig, LinearSchedule


class ZeroActionMean(BaseCallback):
    """Zero the policy's last action layer when training starts: the initial mean action is then
    0 for every observation (the nominal travelling wave in the residual action mode)."""

    def _on_training_start(self) -> None:
        from agents.training import zero_action_mean

        if self.model.num_timesteps == 0:
            zero_action_mean(self.model)

    def _on_step(self) -> bool:
        return True


def _schedule(value):
    if isinstance(value, LinearSchedule):
        if value.end != 0.0 or value.end_fraction != 1.0:
            raise ValueError(f"the RL Zoo writes only linear schedules to 0 over the whole run (lin_X), not {value}")
        return f"lin_{value.start!r}"
    return float(value)


class _Code(str):
    """Python source written as it is (a torch class: nn.ReLU)."""


def _python(value) -> str:
    """A value as the Python literal the Zoo evaluates (policy_kwargs is a string of Python)."""
    if isinstance(value, _Code):
        return str(value)
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{k}={_python(v)}" for k, v in value.items()) + ")"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_python(v) for v in value) + "]"
    return repr(value)


def _difference(value: dict, default: dict) -> dict:
    """The entries of a nested mapping that differ from `default` (sections recursively)."""
    out = {}
    for key, v in value.items():
        d = default.get(key)
        if isinstance(v, dict) and isinstance(d, dict):
            sub = _difference(v, d)
            if sub:
                out[key] = sub
        elif v != d:
            out[key] = v
    return out


def zoo_hyperparams(config: AgentConfig) -> dict:
    """{env_id: hyperparameters} in the RL Zoo's format for an agent config."""
    from agents.training import resolve_env_config

    if not config.vec_normalize.enabled or config.vec_normalize.norm_obs != config.vec_normalize.norm_reward:
        raise ValueError("the Zoo file is written for VecNormalize of observations and rewards")
    ppo = config.ppo
    defaults = AgentConfig().ppo
    out: dict = {
        "n_timesteps": float(config.total_timesteps),
        "policy": ppo.policy,
        "n_envs": config.resolved_n_envs() if config.n_envs is not None else 2,
        "normalize": True,
    }
    from fufgym.envs.config import EnvConfig

    resolved = resolve_env_config(config)
    env = _difference(resolved.to_dict(), EnvConfig().to_dict())
    if "fidelity" in env and resolved.fidelity.name in ("fast", "balanced", "accurate"):
        env["fidelity"] = resolved.fidelity.name  # a preset by its name
    if config.max_episode_steps is not None:
        env["max_episode_steps"] = config.max_episode_steps
    out["env_kwargs"] = env
    for name in ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef", "vf_coef", "max_grad_norm"):
        out[name] = getattr(ppo, name)
    out["learning_rate"] = _schedule(ppo.learning_rate)
    out["clip_range"] = _schedule(ppo.clip_range)
    if ppo.use_sde != defaults.use_sde:
        out["use_sde"] = ppo.use_sde
    kwargs = {}
    pk = ppo.policy_kwargs
    if pk.net_arch is not None:
        kwargs["net_arch"] = pk.net_arch
    if pk.activation_fn != "tanh":
        kwargs["activation_fn"] = _Code(f"nn.{ACTIVATIONS[pk.activation_fn]}")
    if pk.log_std_init != 0.0:
        kwargs["log_std_init"] = pk.log_std_init
    if kwargs:
        out["policy_kwargs"] = _python(kwargs)
    if config.zero_init_action_mean:
        out["callback"] = ["agents.zoo.ZeroActionMean"]
    return {config.env_id: out}
