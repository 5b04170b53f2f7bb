"""Sweeps (agents.sweep): the runs a sweep plans, and what it does with a run folder it finds."""

from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.config import load_agent_config
from agents.sweep import plan, run_state, variant_label


def test_a_sweep_plans_every_variant_with_every_seed(tiny_config, tmp_path):
    config = load_agent_config(tiny_config)
    tasks = plan(config, [3, 7], tmp_path, {"ppo.learning_rate": [1e-4, 3e-4], "ppo.n_epochs": [1, 2]})
    assert len(tasks) == 8  # 2 x 2 variants x 2 seeds, variants slowest
    assert [t.label for t in tasks[:2]] == ["learning_rate_0.0001-n_epochs_1 seed 3", "learning_rate_0.0001-n_epochs_1 seed 7"]
    assert tasks[-1].run_dir == str(tmp_path / "learning_rate_0.0003-n_epochs_2" / "seed_7")
    last = load_agent_config(tasks[-1].config)
    assert (last.seed, last.ppo.learning_rate, last.ppo.n_epochs) == (7, 3e-4, 2)
    assert last.ppo.n_steps == config.ppo.n_steps  # everything else is the base config
    plain = plan(config, [0], tmp_path)
    assert [Path(t.run_dir).name for t in plain] == ["seed_0"] and variant_label({}) == ""


@pytest.mark.slow  # the tiny run (trained once per session)
def test_a_finished_run_is_kept_a_longer_one_resumed_another_config_retrained(tiny_run, tmp_path):
    result, config = tiny_run
    assert run_state(result.run_dir, config) == "done"
    assert run_state(result.run_dir, load_agent_config(config, {"total_timesteps": 128})) == "resume"  # its checkpoints continue
    assert run_state(result.run_dir, load_agent_config(config, {"ppo.learning_rate": 1e-4})) == "fresh"
    assert run_state(tmp_path / "nothing", config) == "fresh"
