"""The RL Zoo hyperparameters file: it is the project's tuned config, and rl_zoo3 trains with it."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.config import load_agent_config
from agents.zoo import ZeroActionMean, zoo_hyperparams

REPO = Path(__file__).resolve().parents[2]
ZOO_FILE = REPO / "configs" / "rl_zoo" / "ppo.yml"


def test_the_zoo_file_is_the_long_config():
    shipped = yaml.safe_load(ZOO_FILE.read_text())
    assert shipped == zoo_hyperparams(load_agent_config(REPO / "configs" / "agents" / "long.yaml"))
    ppo = shipped["fufgym/FinCrawl-v0"]
    assert ppo["normalize"] is True and ppo["env_kwargs"]["action"]["mode"] == "residual"
    assert ppo["callback"] == ["agents.zoo.ZeroActionMean"]


def test_zero_action_mean_starts_at_the_nominal_wave():
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=16, batch_size=16, seed=0, device="cpu")
    assert model.policy.action_net.weight.abs().sum() > 0  # SB3's initialisation
    callback = ZeroActionMean()
    callback.init_callback(model)
    callback.on_training_start({}, {})
    assert model.policy.action_net.weight.abs().sum() == 0 and model.policy.action_net.bias.abs().sum() == 0


@pytest.mark.slow
def test_rl_zoo3_trains_with_the_file(tmp_path):
    """rl_zoo3.train with the shipped hyperparameters, the budget cut to 128 steps in 8-step
    episodes (n_timesteps, n_steps, batch_size, n_epochs and max_episode_steps changed, every other
    key as shipped): it exits 0 and saves a model, its VecNormalize statistics and the env kwargs
    of the file."""
    pytest.importorskip("rl_zoo3")
    hyper = yaml.safe_load(ZOO_FILE.read_text())
    ppo = hyper["fufgym/FinCrawl-v0"]
    ppo.update(n_timesteps=128, n_steps=32, batch_size=32, n_epochs=2)
    ppo["env_kwargs"]["max_episode_steps"] = 8
    conf = tmp_path / "ppo.yml"
    conf.write_text(yaml.safe_dump(hyper))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    logs = tmp_path / "logs"
    proc = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "fufgym/FinCrawl-v0", "--gym-packages", "fufgym", "-conf", str(conf), "-f", str(logs), "--seed", "0", "--eval-freq", "-1", "--device", "cpu"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = logs / "ppo" / "fufgym-FinCrawl-v0_1"  # the Zoo's folder: the env id with '/' replaced
    from stable_baselines3 import PPO

    model = PPO.load(run / "fufgym-FinCrawl-v0.zip", device="cpu")
    assert model.num_timesteps == 128 and model.action_space.shape == (11,)
    assert (run / "fufgym-FinCrawl-v0" / "vecnormalize.pkl").is_file()
    saved = (run / "fufgym-FinCrawl-v0" / "config.yml").read_text()  # the hyperparameters the Zoo used
    assert "residual" in saved and "agents.zoo.ZeroActionMean" in saved
