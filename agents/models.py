"""Loading trained models: a saved PPO model and its VecNormalize statistics.

Its own module, importing no other agents module, so that whatever rolls out a trained policy
(agents.baselines.AgentPolicy, in evaluation workers) loads it without importing the training
code or the configs.
"""

from __future__ import annotations


def load_model(path, env=None, device: str = "cpu"):
    """A saved PPO model (stable-baselines3 .zip)."""
    from stable_baselines3 import PPO

    return PPO.load(str(path), env=env, device=device)


def load_vecnormalize(path, venv=None):
    """VecNormalize statistics saved with VecNormalize.save, for evaluation (training=False,
    norm_reward=False); attached to `venv` if given."""
    import pickle

    with open(path, "rb") as fh:
        norm = pickle.load(fh)
    norm.training = False
    norm.norm_reward = False
    if venv is not None:
        norm.set_venv(venv)
    return norm
