"""Shared fixtures of the agents tests: one tiny PPO run (trained once per test session).

The run is a smoke-sized budget on the fast preset: 2 SubprocVecEnv workers, 64 environment
steps in episodes of 8 control steps (0.8 s), one held-out friction coefficient.
"""

import pytest

TINY_RUN = {
    "total_timesteps": 64,
    "n_envs": 2,
    "max_episode_steps": 8,
    "zero_init_action_mean": False,  # a non-trivial policy, so that the round trip compares real actions
    "progress_bar": False,
    "env": {"fidelity": "fast", "action": {"mode": "residual"}},
    "ppo": {"n_steps": 16, "batch_size": 16, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16]}},
    "eval": {"friction": [0.6], "eval_freq": 32},
    "checkpoint": {"save_freq": 32, "keep": 0},
}


@pytest.fixture
def tiny_config():
    """A fresh copy of TINY_RUN (nested mappings copied too), for tests that change it."""
    import copy

    return copy.deepcopy(TINY_RUN)


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """(TrainResult, AgentConfig) of the tiny run."""
    from agents.config import load_agent_config
    from agents.training import train

    config = load_agent_config(TINY_RUN)
    run_dir = tmp_path_factory.mktemp("runs") / "tiny"
    result = train(config, run_dir=run_dir)
    return result, config
