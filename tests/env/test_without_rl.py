"""The physics and the envs need no torch and no stable-baselines3 (they are the `rl` extra):
in a process where importing either fails, the envs run and the fufgym commands work."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

WITHOUT_RL = r"""
import sys

class BlockRL:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "stable_baselines3"):
            raise ImportError(f"{name} is not installed here (the rl extra)")

sys.meta_path.insert(0, BlockRL())

import gymnasium as gym
import fufgym
from fufgym.cli import main
from fufgym.envs.vector import make_vec_env

env = gym.make("fufgym/FinCrawl-v0")
env.reset(seed=0)
env.step(env.unwrapped.action_mapping.nominal_action())
env.close()
venv = make_vec_env("fufgym/FinCrawl-v0", n_envs=1, kind="sync", warm=False)
venv.reset(seed=0)
venv.close()
assert main(["validate", "--list"]) == 0
assert main(["simulate", "--seconds", "0.2"]) == 0
print("rl modules loaded:", sorted({m.split(".")[0] for m in sys.modules} & {"torch", "stable_baselines3"}))
"""


@pytest.mark.slow
def test_envs_and_commands_run_without_torch_and_stable_baselines3(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-c", WITHOUT_RL], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    assert "rl modules loaded: []" in proc.stdout
