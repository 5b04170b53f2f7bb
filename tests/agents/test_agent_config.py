"""Agent configs: defaults mirror stable-baselines3 one to one, YAML and command-line overrides."""

import dataclasses
import inspect
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.config import (
    AgentConfig,
    AgentConfigError,
    PolicyKwargs,
    PPOConfig,
    VecNormalizeConfig,
    flat_fields,
    load_agent_config,
    parse_cli_value,
)

REPO = Path(__file__).resolve().parents[2]


def _defaults(fn, skip=()):
    return {k: p.default for k, p in inspect.signature(fn).parameters.items() if k not in skip and p.default is not inspect.Parameter.empty}


def test_ppo_fields_are_sb3_ppo_keywords_with_the_same_defaults():
    # Reference: stable_baselines3.PPO.__init__'s signature (exact equality).
    from stable_baselines3 import PPO

    sb3 = _defaults(PPO.__init__)
    ours = {f.name: getattr(PPOConfig(), f.name) for f in dataclasses.fields(PPOConfig)}
    missing = [k for k in ours if k not in inspect.signature(PPO.__init__).parameters]
    assert not missing, f"PPOConfig fields that are not PPO keywords: {missing}"
    for name, value in ours.items():
        if name in ("policy", "policy_kwargs"):
            continue  # positional in SB3 / a dataclass here (checked below)
        assert value == sb3[name], name
    assert ours["policy"] == "MlpPolicy"


def test_policy_kwargs_mirror_actor_critic_policy_defaults():
    # Reference: ActorCriticPolicy.__init__'s signature; activation by torch class.
    import torch.nn as nn
    from stable_baselines3.common.policies import ActorCriticPolicy

    sb3 = _defaults(ActorCriticPolicy.__init__)
    kwargs = PolicyKwargs().to_sb3()
    assert "net_arch" not in kwargs  # None: SB3 picks its default architecture
    assert kwargs.pop("activation_fn") is nn.Tanh is sb3["activation_fn"]
    for name, value in kwargs.items():
        assert value == sb3[name], name


def test_vec_normalize_fields_mirror_sb3():
    from stable_baselines3.common.vec_env import VecNormalize

    sb3 = _defaults(VecNormalize.__init__, skip=("training", "norm_obs_keys"))
    ours = VecNormalizeConfig()
    for name, value in sb3.items():
        if name == "gamma":
            assert ours.gamma is None and PPOConfig().gamma == value  # None: ppo.gamma, SB3's 0.99 by default
        else:
            assert getattr(ours, name) == value, name


def test_unknown_key_names_the_key_and_the_allowed_keys():
    with pytest.raises(AgentConfigError, match=r"unknown key ppo\.learnin_rate; allowed keys of ppo: policy, learning_rate"):
        load_agent_config({"ppo": {"learnin_rate": 1e-3}})
    with pytest.raises(AgentConfigError, match="unknown key totl_timesteps"):
        load_agent_config({"totl_timesteps": 10})


@pytest.mark.parametrize("bad, match", [({"ppo": {"n_steps": 0}}, "ppo.n_steps"), ({"ppo": {"learning_rate": "cos_1"}}, "lin_X"), ({"eval": {"friction": []}}, "eval.friction"), ({"env_id": "CartPole-v1"}, "FinCrawl-v0")])
def test_invalid_values_name_the_field(bad, match):
    with pytest.raises(AgentConfigError, match=match):
        load_agent_config(bad)


def test_dotted_overrides_and_yaml_values():
    cfg = load_agent_config(None, {"ppo.learning_rate": parse_cli_value("1e-4"), "eval.friction": [0.2, 0.4], "env.reward.energy_weight": 0.5, "ppo.policy_kwargs.net_arch": parse_cli_value("[32, 32]")})
    assert cfg.ppo.learning_rate == 1e-4
    assert cfg.eval.friction == (0.2, 0.4)
    assert cfg.env == {"reward": {"energy_weight": 0.5}}
    assert cfg.ppo.policy_kwargs.net_arch == [32, 32]


def test_linear_schedule():
    lr = PPOConfig(learning_rate="lin_0.001").to_sb3()["learning_rate"]
    assert lr(1.0) == pytest.approx(1e-3, rel=1e-12) and lr(0.25) == pytest.approx(2.5e-4, rel=1e-12)


def test_schedules_are_typed_and_the_rl_zoo_form_is_read_as_one():
    from agents.config import LinearSchedule

    typed = load_agent_config({"ppo": {"learning_rate": {"start": 3e-4}, "clip_range": {"start": 0.3, "end": 0.1, "end_fraction": 0.5}}})
    assert typed.ppo.learning_rate == LinearSchedule(start=3e-4, end=0.0, end_fraction=1.0)
    zoo = load_agent_config({"ppo": {"learning_rate": "lin_3e-4"}}).ppo.learning_rate
    assert zoo == typed.ppo.learning_rate
    assert all(zoo(p) == 3e-4 * p for p in [k / 64 for k in range(65)])  # exactly the RL Zoo's start * progress_remaining
    clip = typed.ppo.clip_range
    # Linear from 0.3 to 0.1 over the first half of training (progress_remaining 1 -> 0.5), then 0.1.
    assert [clip(p) for p in (1.0, 0.75, 0.5, 0.0)] == pytest.approx([0.3, 0.2, 0.1, 0.1], rel=1e-12)
    assert load_agent_config(typed.to_dict()) == typed  # a run's config.yaml holds the mapping
    assert typed.to_dict()["ppo"]["clip_range"] == {"start": 0.3, "end": 0.1, "end_fraction": 0.5}
    assert load_agent_config({"ppo": {"learning_rate": 1e-4}}).ppo.to_sb3()["learning_rate"] == 1e-4
    with pytest.raises(AgentConfigError, match=r"ppo\.clip_range = \{'start': 0\.3, 'end_fraction': 0\} is invalid; allowed values: a number > 0 \(constant\), a linear schedule"):
        load_agent_config({"ppo": {"clip_range": {"start": 0.3, "end_fraction": 0}}})


def test_sb3_takes_and_saves_the_typed_schedule():
    # stable-baselines3 wraps a callable schedule and pickles it with the model (cloudpickle).
    import cloudpickle
    from stable_baselines3.common.utils import FloatSchedule

    lr = FloatSchedule(PPOConfig(learning_rate={"start": 1e-3, "end": 1e-4}).to_sb3()["learning_rate"])
    assert lr(0.5) == pytest.approx(5.5e-4, rel=1e-12)
    assert cloudpickle.loads(cloudpickle.dumps(lr))(0.5) == lr(0.5)


def test_command_line_values_follow_the_field_type():
    leaves = {leaf.name: leaf for leaf in flat_fields()}
    assert parse_cli_value("1e5", leaves["name"]) == "1e5"  # a text field keeps the text
    assert parse_cli_value("None", leaves["n_envs"]) is None
    assert parse_cli_value("{start: 3e-4}", leaves["ppo.learning_rate"]) == {"start": "3e-4"}  # YAML; the config reads the number
    cfg = load_agent_config(None, {"name": parse_cli_value("1e5", leaves["name"]), "ppo.learning_rate": parse_cli_value("{start: 3e-4}", leaves["ppo.learning_rate"])})
    assert cfg.name == "1e5" and cfg.ppo.learning_rate.start == 3e-4


def test_every_leaf_is_a_command_line_option():
    names = {f.name for f in flat_fields()}
    assert {"total_timesteps", "ppo.learning_rate", "ppo.policy_kwargs.log_std_init", "vec_normalize.norm_reward", "eval.friction", "checkpoint.save_freq"} <= names


@pytest.mark.parametrize("path", sorted((REPO / "configs" / "agents").glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_agent_configs_load_with_their_env(path, monkeypatch, tmp_path):
    from agents.training import resolve_env_config

    monkeypatch.chdir(tmp_path)  # outside the repository: env_config is relative to the config file
    cfg = load_agent_config(path)
    env = resolve_env_config(cfg)
    assert env.action.mode == "residual" and cfg.zero_init_action_mean  # training starts at the nominal wave
    assert set(cfg.eval.friction).isdisjoint({0.1, 0.3, 0.5, 0.6, 0.7, 1.0})  # held out from the reported coefficients


def test_relative_env_config_is_relative_to_the_file_that_names_it(tmp_path, monkeypatch):
    from agents.training import resolve_env_config

    (tmp_path / "env").mkdir()
    (tmp_path / "agents").mkdir()
    (tmp_path / "env" / "slow.yaml").write_text("control_frequency: 5.0\n")
    config = tmp_path / "agents" / "run.yaml"
    config.write_text("env_config: ../env/slow.yaml\n")
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")  # the working directory does not matter
    cfg = load_agent_config(str(config))
    assert Path(cfg.env_config) == tmp_path / "env" / "slow.yaml"
    assert resolve_env_config(cfg).control_frequency == 5.0
    # On the command line (an override) a relative path is the working directory's.
    assert load_agent_config(str(config), {"env_config": "here.yaml"}).env_config == "here.yaml"


def test_to_dict_round_trip():
    cfg = load_agent_config({"ppo": {"n_steps": 32}, "env": {"fidelity": "fast"}})
    assert load_agent_config(cfg.to_dict()) == cfg
    assert isinstance(AgentConfig().resolved_n_envs(), int)
